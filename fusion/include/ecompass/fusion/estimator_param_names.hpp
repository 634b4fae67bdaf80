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
// Sets `name` to `value`. Returns an empty string, or the error (unknown name, with the list;
// a negative value: none of them has a meaning below 0).
std::string set_estimator_param(AttitudeEstimatorParams& params, std::string_view name,
                                double value);

}  // namespace ecompass::fusion
