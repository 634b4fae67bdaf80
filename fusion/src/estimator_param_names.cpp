#include "ecompass/fusion/estimator_param_names.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

#include "ecompass/decimal_number.hpp"

namespace ecompass::fusion {

namespace {

using Member = double* (*)(AttitudeEstimatorParams&);

// The smallest value of a parameter that must be above 0 (a noise density squared into a
// variance, a time constant divided by): 0 itself is refused.
constexpr double kPositive = std::numeric_limits<double>::denorm_min();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLongTime = 1e6;  // s: 11 days, beyond any time constant or budget
constexpr double kHighRate = 1e3;  // rad/s: ten times what the live fusion accepts
constexpr double kManySigmas = 1e3;

// The filters that read a parameter, as bits of 1 << FilterKind. The EKF and UKF share their
// models (orientation, accelerometer low-pass and gates, heading gate, gyro scale); the KF has
// its own noise terms and shares only the linear-acceleration test and the magnetic disturbance
// detector. A parameter set for a filter that does not read it would change nothing, so it is
// refused rather than accepted as if it had been applied.
using FilterMask = unsigned;
constexpr FilterMask bit(FilterKind k) {
  return 1u << static_cast<unsigned>(k);
}
constexpr FilterMask kKfOnly = bit(FilterKind::kKf);
constexpr FilterMask kQuaternion = bit(FilterKind::kEkf) | bit(FilterKind::kUkf);
constexpr FilterMask kAllFilters = kKfOnly | kQuaternion;

// A parameter, its member, the values it has a meaning for and the filters that read it. A
// density has no upper bound: a filter driven out of its working range is caught by its
// divergence check, naming the row.
struct NamedParam {
  std::string_view name;
  Member member;
  double lo;  // inclusive; kPositive: above 0
  double hi;  // inclusive
  FilterMask filters;
};

std::string filter_names(FilterMask mask) {
  std::string names;
  for (FilterKind k : {FilterKind::kKf, FilterKind::kEkf, FilterKind::kUkf})
    if ((mask & bit(k)) != 0) names += (names.empty() ? "" : ",") + std::string(to_string(k));
  return names;
}

// clang-format off
const std::array<NamedParam, 37> kParams = {{
  {"gyro_noise_density", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_noise_density; }, kPositive, kInf, kQuaternion},
  {"gyro_relative_error", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_relative_error; }, 0, 1, kQuaternion},
  {"gyro_bias_random_walk", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_bias_random_walk; }, 0, kInf, kQuaternion},
  {"accel_direction_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.accel_direction_noise_density; }, kPositive, kInf, kQuaternion},
  {"mag_heading_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.mag_heading_noise_density; }, kPositive, kInf, kQuaternion},
  {"mag_alignment_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.mag_alignment_noise_density; }, kPositive, kInf, kQuaternion},
  {"mag_alignment_time_s", [](AttitudeEstimatorParams& p) { return &p.noise.mag_alignment_time_s; }, 0, kLongTime, kQuaternion},
  {"mag_motion_rate_radps", [](AttitudeEstimatorParams& p) { return &p.noise.mag_motion_rate_radps; }, 0, kHighRate, kQuaternion},
  {"gyro_scale_initial_sigma", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.initial_sigma; }, 0, 1, kQuaternion},
  {"gyro_scale_update_max_rate_radps", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.update_max_rate_radps; }, 0, kHighRate, kQuaternion},
  {"gyro_scale_random_walk", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.random_walk; }, 0, 1, kQuaternion},
  {"rest_bias_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.rest_bias_noise_density; }, kPositive, kInf, kQuaternion},
  {"heading_sigma_floor_deg", [](AttitudeEstimatorParams& p) { return &p.heading_sigma_floor_deg; }, 0, 180, kQuaternion},
  {"accel_lowpass_tau_s", [](AttitudeEstimatorParams& p) { return &p.accel_lowpass.tau_s; }, kPositive, kLongTime, kQuaternion},
  {"accel_rejection_angle_deg", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.rejection_angle_deg; }, kPositive, 180, kQuaternion},
  {"accel_reference_tau_s", [](AttitudeEstimatorParams& p) { return &p.accel_lowpass.reference_tau_s; }, kPositive, kLongTime, kQuaternion},
  {"accel_release_angle_deg", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.release_angle_deg; }, 0, 180, kQuaternion},
  {"accel_residual_sigmas", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.residual_sigmas; }, 0, kManySigmas, kQuaternion},
  {"accel_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.max_rejection_time_s; }, 0, kLongTime, kQuaternion},
  {"accel_tolerance_mps2", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.tolerance_mps2; }, 0, 2000, kAllFilters},
  {"mag_norm_threshold", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.norm_threshold; }, 0, 10, kAllFilters},
  {"mag_dip_threshold_deg", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.dip_threshold_deg; }, 0, 180, kAllFilters},
  {"mag_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.max_rejection_time_s; }, 0, kLongTime, kAllFilters},
  {"mag_new_reference_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.new_reference_time_s; }, 0, kLongTime, kAllFilters},
  {"mag_new_reference_min_gyro_dps", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.new_reference_min_gyro_dps; }, 0, 1e5, kAllFilters},
  {"mag_reference_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.reference_tau_s; }, kPositive, kLongTime, kAllFilters},
  {"mag_gate_innovation_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.innovation_tau_s; }, kPositive, kLongTime, kQuaternion},
  {"mag_gate_base_deg", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.base_deg; }, 0, 180, kQuaternion},
  {"mag_gate_rotation_memory_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.rotation_memory_s; }, 0, kLongTime, kQuaternion},
  {"mag_gate_rate_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.rate_tau_s; }, kPositive, kLongTime, kQuaternion},
  {"mag_gate_settled_variance_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.settled_variance_tau_s; }, kPositive, kLongTime, kQuaternion},
  {"mag_gate_drift_per_rad", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.drift_per_rad; }, 0, 10, kQuaternion},
  {"mag_gate_sigmas", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.sigmas; }, 0, kManySigmas, kQuaternion},
  {"mag_gate_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.max_rejection_time_s; }, 0, kLongTime, kQuaternion},
  {"kf_tilt_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.tilt_noise_density; }, kPositive, kInf, kKfOnly},
  {"kf_heading_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.heading_noise_density; }, kPositive, kInf, kKfOnly},
  {"kf_angular_acceleration_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.angular_acceleration_noise_density; }, kPositive, kInf, kKfOnly},
}};
// clang-format on

}  // namespace

std::vector<std::string_view> estimator_param_names() {
  std::vector<std::string_view> names;
  for (const NamedParam& p : kParams) names.push_back(p.name);
  return names;
}

std::vector<EstimatorParamInfo> estimator_param_table() {
  AttitudeEstimatorParams defaults;
  std::vector<EstimatorParamInfo> table;
  for (const NamedParam& p : kParams) {
    const bool above_zero = p.lo == kPositive;
    table.push_back({p.name, *p.member(defaults), above_zero ? 0.0 : p.lo, above_zero, p.hi,
                     filter_names(p.filters)});
  }
  return table;
}

std::string set_estimator_param(AttitudeEstimatorParams& params, std::string_view name,
                                double value) {
  for (const NamedParam& p : kParams) {
    if (p.name == name) {
      // Zero process or measurement noise made the KF confident and wrong (heading 109 deg off
      // with a 0.6 deg sigma); a sigma floor of 1e300 deg wrote inf as the sigma.
      if (!(value >= p.lo && value <= p.hi)) {
        std::ostringstream err;
        err << "fusion parameter '" << name << "' must be ";
        if (p.lo == kPositive)
          err << "> 0";
        else
          err << ">= " << p.lo;
        if (p.hi != kInf) err << " and <= " << p.hi;
        err << ", not " << value;
        return err.str();
      }
      if ((p.filters & bit(params.filter)) == 0)
        return fmt::format(
            "fusion parameter '{}' is read by the {} filter only, not by {} (--filter)", name,
            filter_names(p.filters), to_string(params.filter));
      *p.member(params) = value;
      return {};
    }
  }
  std::string known;
  for (const NamedParam& p : kParams) known += (known.empty() ? "" : ", ") + std::string(p.name);
  return "unknown fusion parameter '" + std::string(name) + "' (known: " + known + ")";
}

std::string estimator_param_table_text() {
  std::string out =
      fmt::format("{:<40} {:>12}  {:<10} {}\n", "NAME", "DEFAULT", "FILTERS", "RANGE");
  for (const auto& p : estimator_param_table()) {
    const std::string hi = std::isinf(p.hi) ? "inf)" : fmt::format("{:g}]", p.hi);
    out += fmt::format("{:<40} {:>12g}  {:<10} {}{:g}, {}\n", p.name, p.default_value, p.filters,
                       p.lo_exclusive ? "(" : "[", p.lo, hi);
  }
  return out;
}

std::string apply_estimator_params(AttitudeEstimatorParams& params,
                                   const std::vector<std::string>& assignments) {
  // The form of every assignment first, then their meaning: a name given twice is that, whatever
  // else is wrong with its first value.
  std::vector<std::pair<std::string, double>> parsed;
  std::set<std::string> named;
  for (const std::string& assignment : assignments) {
    const std::size_t eq = assignment.find('=');
    const auto value = eq == std::string::npos
                           ? Expected<double>(Unexpected("no '='"))
                           : parse_decimal(std::string_view(assignment).substr(eq + 1));
    if (!value)
      return "--param must be NAME=NUMBER (a decimal number), not '" + excerpt(assignment) + "'";
    const std::string name = assignment.substr(0, eq);
    if (!named.insert(name).second) return "--param: " + excerpt(name) + " is given twice";
    parsed.emplace_back(name, *value);
  }
  for (const auto& [name, value] : parsed)
    if (const std::string err = set_estimator_param(params, name, value); !err.empty())
      return "--param: " + err;
  return {};
}

}  // namespace ecompass::fusion
