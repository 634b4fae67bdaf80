// The numeric members of AttitudeEstimatorParams by name, for tools that set them from text
// (`ecompass fuse --param NAME=VALUE`, tests/bench/broad_table.py's leave-one-out grid). Each
// name is the member's own name, prefixed where two structs share one (accel_*, mag_*, kf_*);
// its meaning, unit and default are documented at the member.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "ecompass/fusion/attitude_estimator.hpp"

namespace ecompass::fusion {

// Every settable name, in a fixed order.
std::vector<std::string_view> estimator_param_names();

// A settable parameter: its default (AttitudeEstimatorParams{}) and the values it takes.
struct EstimatorParamInfo {
  std::string_view name;
  double default_value = 0.0;
  double lo = 0.0;  // inclusive, unless lo_exclusive (then lo is 0)
  bool lo_exclusive = false;
  double hi = 0.0;      // inclusive; infinity: no upper bound
  std::string filters;  // the filters that read it: "kf", "ekf,ukf" or "kf,ekf,ukf"
};
std::vector<EstimatorParamInfo> estimator_param_table();
// The table as text, a line per parameter (`--list-params` of `ecompass fuse` and `fusion`).
std::string estimator_param_table_text();

// Applies `--param` assignments "NAME=NUMBER" in order. Returns an empty string, or the error
// (prefixed "--param: "): not NAME=NUMBER, an unknown name, a value out of range, a parameter
// that params.filter does not read (so set it first), a name given twice (which was meant is
// not known).
std::string apply_estimator_params(AttitudeEstimatorParams& params,
                                   const std::vector<std::string>& assignments);
// Sets `name` to `value`. Returns an empty string, or the error: an unknown name (with the
// list), a parameter params.filter does not read, or a value outside the parameter's range
// (none has a meaning below 0; noise densities and time constants must be above 0; angles are at
// most 180 deg, times 1e6 s).
std::string set_estimator_param(AttitudeEstimatorParams& params, std::string_view name,
                                double value);

}  // namespace ecompass::fusion
