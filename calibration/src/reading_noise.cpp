#include "ecompass/calibration/reading_noise.hpp"

#include <algorithm>
#include <cmath>

namespace ecompass::calibration {

void ReadingNoise::update(std::int64_t time_ns, const Eigen::Vector3d& mag_uT) {
  if (!mag_uT.allFinite()) {
    last_ns_.reset();
    return;
  }
  const double max_gap_ns = params_.max_pair_gap_s * 1e9;
  if (last_ns_ && time_ns > *last_ns_ && static_cast<double>(time_ns - *last_ns_) <= max_gap_ns) {
    const double d = (mag_uT - last_uT_).cwiseAbs().mean();
    ++pairs_;
    // A plain mean until the estimate is given, then a running one.
    const double weight =
        1.0 / std::min(static_cast<double>(pairs_), std::max(1.0, params_.averaging_pairs));
    mean_abs_diff_uT_ += weight * (d - mean_abs_diff_uT_);
  }
  last_ns_ = time_ns;
  last_uT_ = mag_uT;
}

double ReadingNoise::sigma_uT() const {
  if (pairs_ < std::max<std::size_t>(params_.min_pairs, 1))
    return std::numeric_limits<double>::quiet_NaN();
  // d = e1 - e2 ~ N(0, 2 s^2): E|d| = 2 s / sqrt(pi).
  return mean_abs_diff_uT_ * std::sqrt(M_PI) / 2.0;
}

}  // namespace ecompass::calibration
