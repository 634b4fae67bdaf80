#include "ecompass/sim/trajectory.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "ecompass/sim/rate_profile.hpp"
#include "ecompass/sim/vehicle_drive.hpp"

namespace ecompass::sim {
namespace {

constexpr double kPi = M_PI;
constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kDeg = M_PI / 180.0;

struct NamedScenario {
  Scenario scenario;
  const char* name;
};
constexpr std::array<NamedScenario, 6> kScenarios{{{Scenario::kStatic, "static"},
                                                   {Scenario::kTumble, "tumble"},
                                                   {Scenario::kTurntable, "turntable"},
                                                   {Scenario::kDrive, "drive"},
                                                   {Scenario::kDemo, "demo"},
                                                   {Scenario::kVehicle, "vehicle"}}};

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("trajectory: " + what);
}

// Rest before and after a ramped motion: a time warp tau(t) whose rate tau'(t) blends 0 -> 1 over
// `ramp`, holds 1, and blends back to 0 so the motion stops at `duration`.
RateProfile make_warp(double duration, double ramp, bool stop_at_end) {
  RateProfile warp(0.0);
  if (duration <= 0.0) return warp;
  if (stop_at_end) {
    ramp = std::min(ramp, duration / 4.0);
    warp.blend_to(1.0, ramp);
    if (duration - 2.0 * ramp > 0.0) warp.hold(duration - 2.0 * ramp);
    warp.blend_to(0.0, ramp);
  } else {
    ramp = std::min(ramp, duration / 2.0);
    warp.blend_to(1.0, ramp);
  }
  return warp;
}

class StaticTrajectory final : public Trajectory {
 public:
  explicit StaticTrajectory(const TrajectoryParams& p) {
    EulerMotion m;
    m.yaw = p.initial_heading_deg * kDeg;
    m.pitch = p.static_pitch_deg * kDeg;
    m.roll = p.static_roll_deg * kDeg;
    state_ = from_euler(m, Eigen::Vector3d::Zero());
  }
  TrajectoryState state(double) const override { return state_; }

 private:
  TrajectoryState state_;
};

class TurntableTrajectory final : public Trajectory {
 public:
  explicit TurntableTrajectory(const TrajectoryParams& p)
      : warp_(make_warp(p.duration_s, p.ramp_s, true)),
        yaw0_(p.initial_heading_deg * kDeg),
        pitch_(p.turntable_pitch_deg * kDeg),
        roll_(p.turntable_roll_deg * kDeg),
        rate_(p.turntable_rate_deg_s * kDeg) {}

  TrajectoryState state(double t) const override {
    EulerMotion m;
    m.yaw = yaw0_ + rate_ * warp_.integral(t);
    m.yaw_rate = rate_ * warp_.value(t);
    m.pitch = pitch_;
    m.roll = roll_;
    return from_euler(m, Eigen::Vector3d::Zero());
  }

 private:
  RateProfile warp_;
  double yaw0_, pitch_, roll_, rate_;
};

// A smooth triangle wave of period 2 pi and peak 1: the first three odd harmonics of the
// triangle's Fourier series, sin x - sin 3x / 9 + sin 5x / 25 (peak 1 + 1/9 + 1/25), so the pitch
// sweeps at a nearly constant rate instead of the sine's fast middle and slow ends.
constexpr double kTrianglePeak = 1.0 + 1.0 / 9.0 + 1.0 / 25.0;
double triangle(double x) {
  return (std::sin(x) - std::sin(3.0 * x) / 9.0 + std::sin(5.0 * x) / 25.0) / kTrianglePeak;
}
double triangle_derivative(double x) {
  return (std::cos(x) - std::cos(3.0 * x) / 3.0 + std::cos(5.0 * x) / 5.0) / kTrianglePeak;
}

// Hand tumble: roll turns whole revolutions, yaw whole revolutions (back to the start heading),
// pitch sweeps +-amplitude in whole periods; all on a warped time that starts and ends at
// rest, so the module starts and ends level, still, at the initial heading.
class TumbleTrajectory final : public Trajectory {
 public:
  TumbleTrajectory(const TrajectoryParams& p, double duration)
      : warp_(make_warp(duration, p.ramp_s, true)),
        yaw0_(p.initial_heading_deg * kDeg),
        pitch_amplitude_(p.tumble_pitch_amplitude_deg * kDeg),
        hand_accel_(p.tumble_hand_accel_m_s2) {
    const double tau_end = warp_.integral(duration);
    if (tau_end <= 0.0) return;
    // Whole turns and cycles nearest the nominal rates (at most twice them; a count rounds to 0,
    // that motion left out, when the tumble is too short for it).
    double roll_turns = std::round(tau_end * p.tumble_roll_rate_deg_s / 360.0);
    const double yaw_turns = std::round(tau_end * p.tumble_yaw_rate_deg_s / 360.0);
    double pitch_cycles = std::round(tau_end / p.tumble_pitch_period_s);
    // Commensurate counts make the path close on itself early and leave holes in the sphere:
    // pitch cycles differ from yaw turns, roll turns are coprime with pitch cycles.
    if (pitch_cycles > 0.0 && pitch_cycles == yaw_turns) pitch_cycles += 1.0;
    while (roll_turns > 0.0 && pitch_cycles > 0.0 &&
           std::gcd(static_cast<long>(roll_turns), static_cast<long>(pitch_cycles)) != 1) {
      roll_turns += 1.0;
    }
    roll_rate_ = kTwoPi * roll_turns / tau_end;
    yaw_rate_ = kTwoPi * yaw_turns / tau_end;
    pitch_omega_ = kTwoPi * pitch_cycles / tau_end;
  }

  TrajectoryState state(double t) const override {
    const double tau = warp_.integral(t);
    const double w = warp_.value(t);
    EulerMotion m;
    m.roll = roll_rate_ * tau;
    m.roll_rate = roll_rate_ * w;
    m.yaw = yaw0_ + yaw_rate_ * tau;
    m.yaw_rate = yaw_rate_ * w;
    m.pitch = pitch_amplitude_ * triangle(pitch_omega_ * tau);
    m.pitch_rate = pitch_amplitude_ * pitch_omega_ * triangle_derivative(pitch_omega_ * tau) * w;
    // The hand's linear acceleration: incommensurate sinusoids, faded with the motion.
    const Eigen::Vector3d a(std::sin(2.1 * tau), std::sin(1.7 * tau + 1.0),
                            0.7 * std::sin(2.9 * tau + 2.0));
    return from_euler(m, hand_accel_ * w * a);
  }

 private:
  RateProfile warp_;
  double yaw0_, pitch_amplitude_, hand_accel_;
  double roll_rate_ = 0.0, yaw_rate_ = 0.0, pitch_omega_ = 0.0;
};

// Vehicle drive: speed and yaw-rate profiles built from a repeated script of manoeuvres.
// Body attitude follows the vehicle dynamics: pitch with the road grade and, nose up, with the
// longitudinal acceleration (squat/dive); roll outward in turns with the lateral acceleration.
class DriveTrajectory final : public Trajectory {
 public:
  DriveTrajectory(const TrajectoryParams& p, double duration)
      : yaw0_(p.initial_heading_deg * kDeg),
        grade_(p.road_grade_deg * kDeg),
        vibration_(p.vibration_scale) {
    // One cycle of about 110 s; repeated until the duration is covered.
    while (speed_.end_time() < duration) {
      stand(3.0);
      speed_to(14.0, 8.0);
      cruise(4.0);
      turn(90.0, 12.0, 2.0);
      cruise(3.0);
      speed_to(7.0, 4.0);
      turn(-180.0, 20.0, 2.0);
      speed_to(20.0, 10.0);
      cruise(4.0);
      turn(45.0, 6.0, 3.0);
      cruise(3.0);
      speed_to(10.0, 4.0);
      turn(270.0, 15.0, 2.0);
      cruise(2.0);
      speed_to(0.0, 5.0);
      stand(3.0);
    }
  }

  TrajectoryState state(double t) const override {
    const double v = speed_.value(t), dv = speed_.derivative(t), ddv = speed_.second_derivative(t);
    const double r = yaw_rate_.value(t), dr = yaw_rate_.derivative(t);
    const double lateral = v * r, dlateral = dv * r + v * dr;

    // Grade: G sin(w1 t) sin(w2 t), zero with zero rate at t = 0 (level start for the demo).
    const double w1 = kTwoPi / 45.0, w2 = kPi / 45.0;
    const double grade = grade_ * std::sin(w1 * t) * std::sin(w2 * t);
    const double dgrade = grade_ * (w1 * std::cos(w1 * t) * std::sin(w2 * t) +
                                    w2 * std::sin(w1 * t) * std::cos(w2 * t));

    // Road vibration, growing with speed (v / 15 m/s): body modes near 11 and 18 Hz.
    const double k = vibration_ * v / 15.0, dk = vibration_ * dv / 15.0;
    const double f1 = kTwoPi * 11.3, f2 = kTwoPi * 17.9;
    const double vib_roll = 0.10 * kDeg * std::sin(f1 * t) + 0.05 * kDeg * std::sin(f2 * t + 0.4);
    const double dvib_roll =
        0.10 * kDeg * f1 * std::cos(f1 * t) + 0.05 * kDeg * f2 * std::cos(f2 * t + 0.4);
    const double vib_pitch = 0.08 * kDeg * std::sin(f2 * t + 1.3);
    const double dvib_pitch = 0.08 * kDeg * f2 * std::cos(f2 * t + 1.3);

    constexpr double kSquat = 0.3 * kDeg;  // rad of pitch per m/s^2 of longitudinal acceleration
    constexpr double kLean = 0.5 * kDeg;   // rad of roll per m/s^2 of lateral acceleration
    EulerMotion m;
    m.yaw = yaw0_ + yaw_rate_.integral(t);
    m.yaw_rate = r;
    m.pitch = grade + kSquat * dv + k * vib_pitch;
    m.pitch_rate = dgrade + kSquat * ddv + dk * vib_pitch + k * dvib_pitch;
    m.roll = -kLean * lateral + k * vib_roll;
    m.roll_rate = -kLean * dlateral + dk * vib_roll + k * dvib_roll;

    const double c = std::cos(m.yaw), s = std::sin(m.yaw);
    Eigen::Vector3d a(dv * c - lateral * s, dv * s + lateral * c, 0.0);
    // Vertical and lateral vibration, m/s^2.
    a.z() += k * (0.6 * std::sin(f1 * t + 0.7) + 0.3 * std::sin(f2 * t));
    a.x() += k * 0.15 * std::sin(f2 * t + 2.1);
    a.y() += k * 0.2 * std::sin(f1 * t + 1.9);
    return from_euler(m, a);
  }

 private:
  void stand(double duration) { cruise(duration); }
  void cruise(double duration) {
    speed_.hold(duration);
    yaw_rate_.hold(duration);
  }
  void speed_to(double speed, double duration) {
    speed_.blend_to(speed, duration);
    yaw_rate_.hold(duration);
  }
  // A turn of `angle_deg` (clockwise positive) at `rate_deg_s`, rate ramps of `ramp_s`.
  void turn(double angle_deg, double rate_deg_s, double ramp_s) {
    const double rate = std::copysign(rate_deg_s * kDeg, angle_deg);
    const double hold = std::abs(angle_deg) / rate_deg_s - ramp_s;
    yaw_rate_.blend_to(rate, ramp_s);
    if (hold > 0.0) yaw_rate_.hold(hold);
    yaw_rate_.blend_to(0.0, ramp_s);
    speed_.hold(2.0 * ramp_s + std::max(hold, 0.0));
  }

  RateProfile speed_{0.0};
  RateProfile yaw_rate_{0.0};
  double yaw0_, grade_, vibration_;
};

class DemoTrajectory final : public Trajectory {
 public:
  explicit DemoTrajectory(const TrajectoryParams& p)
      : tumble_end_(p.demo_tumble_s),
        tumble_(p, tumble_end_),
        drive_(p, std::max(0.0, p.duration_s - tumble_end_)) {}

  TrajectoryState state(double t) const override {
    return t < tumble_end_ ? tumble_.state(t) : drive_.state(t - tumble_end_);
  }

 private:
  double tumble_end_;
  TumbleTrajectory tumble_;
  DriveTrajectory drive_;
};

// Holds the final state after the scenario's duration.
class Clamped final : public Trajectory {
 public:
  Clamped(std::unique_ptr<Trajectory> inner, double end) : inner_(std::move(inner)), end_(end) {
    final_ = inner_->state(end_);
    final_.omega_b.setZero();
    final_.accel_n.setZero();
  }
  TrajectoryState state(double t) const override { return t < end_ ? inner_->state(t) : final_; }

 private:
  std::unique_ptr<Trajectory> inner_;
  double end_;
  TrajectoryState final_;
};

}  // namespace

const char* scenario_name(Scenario scenario) {
  for (const auto& s : kScenarios) {
    if (s.scenario == scenario) return s.name;
  }
  return "unknown";
}

std::optional<Scenario> parse_scenario(std::string_view name) {
  for (const auto& s : kScenarios) {
    if (name == s.name) return s.scenario;
  }
  return std::nullopt;
}

std::vector<std::string> scenario_names() {
  std::vector<std::string> names;
  for (const auto& s : kScenarios) names.emplace_back(s.name);
  return names;
}

TrajectoryState from_euler(const EulerMotion& m, const Eigen::Vector3d& accel_n) {
  TrajectoryState s;
  s.yaw = m.yaw;
  s.pitch = m.pitch;
  s.roll = m.roll;
  s.q_nb = Eigen::AngleAxisd(m.yaw, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(m.pitch, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(m.roll, Eigen::Vector3d::UnitX());
  s.q_nb.normalize();
  if (s.q_nb.w() < 0.0) s.q_nb.coeffs() = -s.q_nb.coeffs();  // unique sign: w >= 0
  const double sr = std::sin(m.roll), cr = std::cos(m.roll);
  const double sp = std::sin(m.pitch), cp = std::cos(m.pitch);
  s.omega_b =
      Eigen::Vector3d(m.roll_rate - m.yaw_rate * sp, m.pitch_rate * cr + m.yaw_rate * cp * sr,
                      -m.pitch_rate * sr + m.yaw_rate * cp * cr);
  s.accel_n = accel_n;
  return s;
}

std::unique_ptr<Trajectory> make_trajectory(const TrajectoryParams& p) {
  require(std::isfinite(p.duration_s) && p.duration_s > 0.0, "duration must be > 0 s");
  require(std::isfinite(p.initial_heading_deg), "initial heading must be finite");
  require(p.ramp_s > 0.0, "ramp time must be > 0 s");
  std::unique_ptr<Trajectory> t;
  switch (p.scenario) {
    case Scenario::kStatic:
      return std::make_unique<StaticTrajectory>(p);
    case Scenario::kTurntable:
      t = std::make_unique<TurntableTrajectory>(p);
      break;
    case Scenario::kTumble:
      require(p.tumble_pitch_period_s > 0.0, "tumble pitch period must be > 0 s");
      t = std::make_unique<TumbleTrajectory>(p, p.duration_s);
      break;
    case Scenario::kDrive:
      t = std::make_unique<DriveTrajectory>(p, p.duration_s);
      break;
    case Scenario::kVehicle:
      t = make_vehicle_trajectory(p, p.duration_s);
      break;
    case Scenario::kDemo:
      require(p.demo_tumble_s > 0.0, "demo tumble length must be > 0 s");
      require(p.tumble_pitch_period_s > 0.0, "tumble pitch period must be > 0 s");
      t = std::make_unique<DemoTrajectory>(p);
      break;
  }
  require(t != nullptr, "unknown scenario");
  return std::make_unique<Clamped>(std::move(t), p.duration_s);
}

}  // namespace ecompass::sim
