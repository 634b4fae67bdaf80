// Magnetic disturbance detection from field strength and dip against a reference, after the
// magnetic disturbance rejection of VQF (D. Laidig, T. Seel, "VQF: Highly accurate IMU orientation
// estimation with bias estimation and magnetic disturbance rejection", Information Fusion 91,
// 2023), MATLAB ahrsfilter (expected field strength) and x-io Fusion (magnetic rejection with a
// recovery trigger).
//
// Per magnetometer sample (with the current estimate of the down direction):
//   * norm and dip are low-passed (current_tau_s);
//   * disturbed when |norm - ref| > norm_threshold * ref or |dip - ref_dip| > dip_threshold;
//     a single raw sample beyond the thresholds is rejected as well (the onset of a disturbance);
//     after a disturbance the field must be back for min_undisturbed_time_s before it is used;
//   * while disturbed the heading update is rejected, for at most max_rejection_time_s in total;
//     the budget recovers at rejection_factor x real time while undisturbed. Past the budget the
//     update is used again, de-weighted (variance x rejection_factor^2), so a permanent change
//     of the field cannot freeze the heading forever;
//   * a disturbed field that stays self-consistent while the sensor turns (new_reference_time_s
//     of motion faster than new_reference_min_gyro) becomes the new reference: the environment
//     changed (VQF's "new magnetic field acceptance"). During the first new_reference_time_s
//     after start, new_reference_first_time_s suffices.
//   * while undisturbed, the reference follows the field slowly (reference_tau_s).
// The reference starts from the first sample unless set (calibration field strength and dip, or
// the World Magnetic Model).
#pragma once

#include <Eigen/Core>

namespace ecompass::fusion {

struct MagneticDisturbanceParams {
  bool enabled = true;                  // false: never flag or reject
  double norm_threshold = 0.1;          // relative deviation of |B| from the reference. 0.1
  double dip_threshold_deg = 10.0;      // deviation of the dip angle. deg. 10
  double current_tau_s = 0.05;          // low-pass of the current norm and dip. s. 0.05
  double reference_tau_s = 20.0;        // adaptation of the reference while undisturbed. s. 20
  double min_undisturbed_time_s = 0.5;  // field back in range this long before it is used. s. 0.5
  double max_rejection_time_s = 60.0;   // longest total rejection. s. 60
  double rejection_factor = 2.0;        // budget recovery rate and de-weighting past it. 2
  double new_reference_time_s = 20.0;   // consistent disturbed field accepted as new. s. 20
  double new_reference_first_time_s = 5.0;   // the same during the first new_reference_time_s. s. 5
  double new_reference_min_gyro_dps = 20.0;  // turn rate that counts toward acceptance. deg/s. 20
};

struct MagneticDisturbanceResult {
  bool disturbed = false;       // report HEADING_FLAG_MAG_DISTURBED
  bool reject = false;          // skip the heading update
  double variance_scale = 1.0;  // multiply the heading-update variance by this
  double norm = 0.0;            // low-passed |B| (input unit)
  double dip_rad = 0.0;         // low-passed dip, positive down
};

class MagneticDisturbanceDetector {
 public:
  using Params = MagneticDisturbanceParams;

  struct State {
    bool have_current = false, have_candidate = false;
    bool have_reference_norm = false, have_reference_dip = false;
    bool disturbed = false;
    double current_norm = 0.0, current_dip = 0.0;
    double reference_norm = 0.0, reference_dip = 0.0;
    double candidate_norm = 0.0, candidate_dip = 0.0, candidate_time = 0.0;
    double undisturbed_time = 0.0;
    double rejection_time = 0.0;
    double elapsed = 0.0;  // since the first sample
  };

  explicit MagneticDisturbanceDetector(Params params = {});

  // `mag` in any unit (the reference is in the same unit), `down_body` the current estimate of
  // the world down direction in the body frame, `dt` since the previous magnetometer sample,
  // `gyro_norm` the turn rate (rad/s, NaN without a gyroscope).
  MagneticDisturbanceResult update(const Eigen::Vector3d& mag, const Eigen::Vector3d& down_body,
                                   double dt, double gyro_norm);
  // Sets the reference (e.g. field strength from the calibration, dip from the World Magnetic
  // Model). dip in rad. A NaN part is learned from the first sample instead.
  void set_reference(double norm, double dip_rad);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  bool deviates(double norm, double dip, double ref_norm, double ref_dip) const;
  // The stages of update(): the low-passed current field; the reference following it while it
  // agrees; a candidate for a new reference while it does not; the verdict on this sample.
  void track_current(double norm, double dip, double dt);
  void follow_reference(double dt);
  void track_candidate(double dt, double gyro_norm);
  MagneticDisturbanceResult verdict(double norm, double dip, double dt) const;

  Params params_;
  State state_;
  double dip_threshold_rad_ = 0.0;
  double min_gyro_radps_ = 0.0;
};

}  // namespace ecompass::fusion
