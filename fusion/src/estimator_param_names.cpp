#include "ecompass/fusion/estimator_param_names.hpp"

#include <array>
#include <sstream>
#include <utility>

namespace ecompass::fusion {

namespace {

using Member = double* (*)(AttitudeEstimatorParams&);

struct NamedParam {
  std::string_view name;
  Member member;
};

// clang-format off
const std::array<NamedParam, 37> kParams = {{
  {"gyro_noise_density", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_noise_density; }},
  {"gyro_relative_error", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_relative_error; }},
  {"gyro_bias_random_walk", [](AttitudeEstimatorParams& p) { return &p.orientation.gyro_bias_random_walk; }},
  {"accel_direction_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.accel_direction_noise_density; }},
  {"mag_heading_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.mag_heading_noise_density; }},
  {"mag_alignment_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.mag_alignment_noise_density; }},
  {"mag_alignment_time_s", [](AttitudeEstimatorParams& p) { return &p.noise.mag_alignment_time_s; }},
  {"mag_motion_rate_radps", [](AttitudeEstimatorParams& p) { return &p.noise.mag_motion_rate_radps; }},
  {"gyro_scale_initial_sigma", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.initial_sigma; }},
  {"gyro_scale_update_max_rate_radps", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.update_max_rate_radps; }},
  {"gyro_scale_random_walk", [](AttitudeEstimatorParams& p) { return &p.gyro_scale.random_walk; }},
  {"rest_bias_noise_density", [](AttitudeEstimatorParams& p) { return &p.noise.rest_bias_noise_density; }},
  {"heading_sigma_floor_deg", [](AttitudeEstimatorParams& p) { return &p.heading_sigma_floor_deg; }},
  {"accel_lowpass_tau_s", [](AttitudeEstimatorParams& p) { return &p.accel_lowpass.tau_s; }},
  {"accel_rejection_angle_deg", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.rejection_angle_deg; }},
  {"accel_reference_tau_s", [](AttitudeEstimatorParams& p) { return &p.accel_lowpass.reference_tau_s; }},
  {"accel_release_angle_deg", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.release_angle_deg; }},
  {"accel_residual_sigmas", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.residual_sigmas; }},
  {"accel_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.max_rejection_time_s; }},
  {"accel_tolerance_mps2", [](AttitudeEstimatorParams& p) { return &p.linear_acceleration.tolerance_mps2; }},
  {"mag_norm_threshold", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.norm_threshold; }},
  {"mag_dip_threshold_deg", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.dip_threshold_deg; }},
  {"mag_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.max_rejection_time_s; }},
  {"mag_new_reference_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.new_reference_time_s; }},
  {"mag_new_reference_min_gyro_dps", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.new_reference_min_gyro_dps; }},
  {"mag_reference_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_disturbance.reference_tau_s; }},
  {"mag_gate_innovation_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.innovation_tau_s; }},
  {"mag_gate_base_deg", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.base_deg; }},
  {"mag_gate_rotation_memory_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.rotation_memory_s; }},
  {"mag_gate_rate_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.rate_tau_s; }},
  {"mag_gate_settled_variance_tau_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.settled_variance_tau_s; }},
  {"mag_gate_drift_per_rad", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.drift_per_rad; }},
  {"mag_gate_sigmas", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.sigmas; }},
  {"mag_gate_max_rejection_time_s", [](AttitudeEstimatorParams& p) { return &p.mag_heading_gate.max_rejection_time_s; }},
  {"kf_tilt_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.tilt_noise_density; }},
  {"kf_heading_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.heading_noise_density; }},
  {"kf_angular_acceleration_noise_density", [](AttitudeEstimatorParams& p) { return &p.kf.angular_acceleration_noise_density; }},
}};
// clang-format on

}  // namespace

std::vector<std::string_view> estimator_param_names() {
  std::vector<std::string_view> names;
  for (const NamedParam& p : kParams) names.push_back(p.name);
  return names;
}

std::string set_estimator_param(AttitudeEstimatorParams& params, std::string_view name,
                                double value) {
  for (const NamedParam& p : kParams) {
    if (p.name == name) {
      // Every one is a density, time, angle, threshold or factor: a negative value has no
      // meaning (a negative density would act as its magnitude, squared into a variance).
      if (!(value >= 0.0)) {
        std::ostringstream err;
        err << "fusion parameter '" << name << "' must be >= 0, not " << value;
        return err.str();
      }
      *p.member(params) = value;
      return {};
    }
  }
  std::string known;
  for (const NamedParam& p : kParams) known += (known.empty() ? "" : ", ") + std::string(p.name);
  return "unknown fusion parameter '" + std::string(name) + "' (known: " + known + ")";
}

}  // namespace ecompass::fusion
