// Motion of the simulated sensor module: orientation (body FRD -> NED), body angular rate and
// linear acceleration as closed-form functions of time, one per scenario.
//
// Every scenario is written as ZYX Euler angles (yaw, pitch, roll) with analytic derivatives, so
// the body rate is exact (not differentiated numerically) and consistent with the orientation:
//   omega_b = [roll' - yaw' sin(pitch),
//              pitch' cos(roll) + yaw' cos(pitch) sin(roll),
//              -pitch' sin(roll) + yaw' cos(pitch) cos(roll)]
// (Titterton & Weston, "Strapdown Inertial Navigation Technology", 2nd ed., eq. 3.52 inverted).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ecompass::sim {

enum class Scenario {
  kStatic,     // fixed orientation (static_pitch_deg, static_roll_deg, initial heading)
  kTumble,     // hand calibration tumble: roll, pitch and yaw sweeps covering the sphere
  kTurntable,  // rotation about the vertical at a fixed tilt
  kDrive,      // vehicle drive: starts, stops, turns (incl. a 270 deg loop), grade, vibration
  kDemo,       // calibration tumble (demo_tumble_s) followed by a drive
  kVehicle,    // road drive with braking, cornering, roundabout, ramps, iron passed
               // (vehicle_drive.hpp)
};

// "static", "tumble", "turntable", "drive", "demo", "vehicle".
const char* scenario_name(Scenario scenario);
std::optional<Scenario> parse_scenario(std::string_view name);
std::vector<std::string> scenario_names();

struct TrajectoryParams {
  Scenario scenario = Scenario::kTumble;
  // Length of the motion, s. After it the module stays at its final orientation, at rest.
  double duration_s = 60.0;
  // True heading (yaw) at t = 0, deg clockwise from north. Tumble and demo return to it.
  double initial_heading_deg = 0.0;
  // Rates ramp up from and back down to rest over this time (tumble, turntable), s.
  double ramp_s = 2.0;

  // static: the fixed tilt, deg.
  double static_pitch_deg = 0.0;
  double static_roll_deg = 0.0;

  // turntable: fixed tilt, deg, and rotation rate about the vertical, deg/s (clockwise from
  // above when positive).
  double turntable_pitch_deg = 10.0;
  double turntable_roll_deg = -15.0;
  double turntable_rate_deg_s = 20.0;

  // tumble: nominal roll and yaw rates, deg/s (rounded so that whole revolutions fit, the
  // motion ending level at the initial heading), amplitude, deg, and period, s, of the pitch
  // sweep (a smoothed triangle wave). Defaults cover the sphere to within 20 deg in 30 s.
  double tumble_roll_rate_deg_s = 120.0;
  double tumble_yaw_rate_deg_s = 10.0;
  double tumble_pitch_amplitude_deg = 80.0;
  double tumble_pitch_period_s = 15.0;
  // Peak linear acceleration of the hand moving the module, m/s^2.
  double tumble_hand_accel_m_s2 = 0.3;

  // drive, vehicle: multiplier of the road (and engine) vibration; 0 disables it.
  double vibration_scale = 1.0;
  // drive: peak road grade, deg.
  double road_grade_deg = 1.5;

  // demo: length of the calibration tumble before the drive, s (a shorter demo ends within it).
  double demo_tumble_s = 35.0;
};

struct TrajectoryState {
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();  // rotates body FRD into NED
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();         // body angular rate, rad/s
  Eigen::Vector3d accel_n = Eigen::Vector3d::Zero();         // linear acceleration, NED, m/s^2
  double yaw = 0.0, pitch = 0.0, roll = 0.0;                 // ZYX Euler angles, rad
};

// Euler angles with their rates; converted to a state by from_euler().
struct EulerMotion {
  double yaw = 0.0, pitch = 0.0, roll = 0.0;                 // rad
  double yaw_rate = 0.0, pitch_rate = 0.0, roll_rate = 0.0;  // rad/s
};
TrajectoryState from_euler(const EulerMotion& motion, const Eigen::Vector3d& accel_n);

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  // State at time t, s since the start of the scenario.
  virtual TrajectoryState state(double t) const = 0;
};

// Throws std::invalid_argument naming the bad parameter.
std::unique_ptr<Trajectory> make_trajectory(const TrajectoryParams& params);

}  // namespace ecompass::sim
