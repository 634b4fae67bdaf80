// The median of a set of numbers, as the robust centre the input checks compare against (a spike
// in |B|, a gap in t_s, an accelerometer at rest): one outlier cannot move it.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace ecompass {

// The median of `values` (of an even count, the upper of the middle two), found by a partial sort
// of the copy it takes: O(n). NaN for no values.
inline double median_of(std::vector<double> values) {
  if (values.empty()) return std::nan("");
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace ecompass
