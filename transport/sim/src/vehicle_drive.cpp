#include "ecompass/sim/vehicle_drive.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/sim/rate_profile.hpp"

namespace ecompass::sim {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kDeg = M_PI / 180.0;
constexpr double kG = 9.80665;

// The script of one cycle, built onto three profiles of time: longitudinal acceleration (speed
// is its integral), yaw rate and road grade. Each manoeuvre advances all three together. The
// field events are stamped where they happen.
class VehicleScript {
 public:
  explicit VehicleScript(double duration_s) {
    while (accel_.end_time() < duration_s) cycle();
  }

  RateProfile accel_{0.0}, yaw_rate_{0.0}, grade_{0.0};
  std::vector<ScenarioFieldEvent> events_;

 private:
  double now() const { return accel_.end_time(); }
  void wait(double s) {
    accel_.hold(s);
    yaw_rate_.hold(s);
    grade_.hold(s);
  }
  // Longitudinal acceleration `a` (m/s^2) held for `hold_s`, 0.5 s blends in and out (speed
  // change a * (hold_s + 0.5)).
  void accelerate(double a, double hold_s, double blend_s = 0.5) {
    accel_.blend_to(a, blend_s);
    accel_.hold(hold_s);
    accel_.blend_to(0.0, blend_s);
    const double d = hold_s + 2.0 * blend_s;
    yaw_rate_.hold(d);
    grade_.hold(d);
  }
  // Turn of `angle_deg` (clockwise positive) at `rate_deg_s` with `ramp_s` rate ramps.
  void turn(double angle_deg, double rate_deg_s, double ramp_s) {
    const double rate = std::copysign(rate_deg_s * kDeg, angle_deg);
    const double hold = std::max(0.0, std::abs(angle_deg) / rate_deg_s - ramp_s);
    yaw_rate_.blend_to(rate, ramp_s);
    yaw_rate_.hold(hold);
    yaw_rate_.blend_to(0.0, ramp_s);
    accel_.hold(2.0 * ramp_s + hold);
    grade_.hold(2.0 * ramp_s + hold);
  }
  // A ramp of `grade_deg` taken while turning `angle_deg` at `rate_deg_s`: grade and yaw rate
  // blend in together over 2 s, hold, and blend out together over 2 s.
  void ramp_turn(double grade_deg, double angle_deg, double rate_deg_s) {
    const double rate = std::copysign(rate_deg_s * kDeg, angle_deg);
    const double hold = std::max(0.0, std::abs(angle_deg) / rate_deg_s - 2.0);
    grade_.blend_to(grade_deg * kDeg, 2.0);
    yaw_rate_.blend_to(rate, 2.0);
    grade_.hold(hold);
    yaw_rate_.hold(hold);
    grade_.blend_to(0.0, 2.0);
    yaw_rate_.blend_to(0.0, 2.0);
    accel_.hold(4.0 + hold);
  }
  void event(double after_s, double duration_s, double n, double e, double d) {
    events_.push_back({now() + after_s, duration_s, Eigen::Vector3d(n, e, d)});
  }

  void cycle() {
    wait(5.0);                        // engine idling, at rest
    accelerate(2.5, 8.5);             // 0 -> 22.5 m/s at 0.25 g
    event(1.0, 5.0, 3.0, -7.0, 4.0);  // a truck alongside
    wait(12.0);
    accelerate(-0.6 * kG, 3.0, 0.2);  // brake at 0.6 g for 3 s: 22.5 -> 3.6 m/s
    accelerate(2.3, 4.5);             // -> 15 m/s
    wait(12.0);
    turn(172.0, 15.0, 1.5);            // 0.4 g for 10 s at 15 m/s (15 deg/s)
    event(4.0, 3.0, -4.0, 4.0, 12.0);  // steel bridge overhead
    wait(12.0);
    accelerate(-1.75, 3.5);   // -> 8 m/s
    turn(30.0, 20.0, 1.0);    // roundabout: in,
    turn(-300.0, 28.0, 1.5);  // around at 0.4 g,
    turn(30.0, 20.0, 1.0);    // out
    accelerate(1.5, 2.5);     // -> 12.5 m/s
    wait(12.0);
    accelerate(-2.0, 3.5);  // -> 4.5 m/s: into the car park
    event(0.0, 45.0, 6.0, 8.0, -5.0);
    event(8.0, 10.0, -5.0, 3.0, 3.0);  // parked cars passed close
    ramp_turn(8.0, 180.0, 18.0);       // up the ramp, turning
    wait(3.0);
    turn(90.0, 25.0, 1.0);
    event(6.0, 10.0, 4.0, -4.0, 6.0);
    wait(4.0);
    turn(-90.0, 25.0, 1.0);
    accelerate(-1.5, 2.5);  // stop in the car park
    wait(4.0);
    accelerate(1.5, 2.5);
    ramp_turn(-8.0, -180.0, 18.0);  // down the ramp
    accelerate(-1.5, 2.5);          // stop
    wait(5.0);
  }
};

class VehicleTrajectory final : public Trajectory {
 public:
  VehicleTrajectory(const TrajectoryParams& p, double duration)
      : script_(duration), yaw0_(p.initial_heading_deg * kDeg), vibration_(p.vibration_scale) {}

  TrajectoryState state(double t) const override {
    const double dv = script_.accel_.value(t), ddv = script_.accel_.derivative(t);
    const double v = script_.accel_.integral(t);
    const double r = script_.yaw_rate_.value(t), dr = script_.yaw_rate_.derivative(t);
    const double grade = script_.grade_.value(t), dgrade = script_.grade_.derivative(t);
    const double lateral = v * r, dlateral = dv * r + v * dr;

    // Engine (always) and road (growing with speed) vibration.
    const double fe = kTwoPi * 26.7, f1 = kTwoPi * 11.3, f2 = kTwoPi * 17.9;
    const double k = vibration_ * v / 15.0, dk = vibration_ * dv / 15.0;
    // The engine starts during the first second (raised-cosine ramp), so the drive starts at rest.
    const double ramp = t < 1.0 ? 0.5 * (1.0 - std::cos(M_PI * t)) : 1.0;
    const double dramp = t < 1.0 ? 0.5 * M_PI * std::sin(M_PI * t) : 0.0;
    const double ve = vibration_ * 0.02 * kDeg * ramp, dve = vibration_ * 0.02 * kDeg * dramp;
    const double vib_roll = 0.10 * kDeg * std::sin(f1 * t) + 0.05 * kDeg * std::sin(f2 * t + 0.4);
    const double dvib_roll =
        0.10 * kDeg * f1 * std::cos(f1 * t) + 0.05 * kDeg * f2 * std::cos(f2 * t + 0.4);
    const double vib_pitch = 0.08 * kDeg * std::sin(f2 * t + 1.3);
    const double dvib_pitch = 0.08 * kDeg * f2 * std::cos(f2 * t + 1.3);

    constexpr double kSquat = 0.3 * kDeg, kLean = 0.5 * kDeg;
    EulerMotion m;
    m.yaw = yaw0_ + script_.yaw_rate_.integral(t);
    m.yaw_rate = r;
    m.pitch = grade + kSquat * dv + k * vib_pitch + ve * std::sin(fe * t + 0.3);
    m.pitch_rate = dgrade + kSquat * ddv + dk * vib_pitch + k * dvib_pitch +
                   ve * fe * std::cos(fe * t + 0.3) + dve * std::sin(fe * t + 0.3);
    m.roll = -kLean * lateral + k * vib_roll + ve * std::sin(fe * t);
    m.roll_rate = -kLean * dlateral + dk * vib_roll + k * dvib_roll + ve * fe * std::cos(fe * t) +
                  dve * std::sin(fe * t);

    // Acceleration along the road (up the grade) and across it, NED.
    const double c = std::cos(m.yaw), s = std::sin(m.yaw), cg = std::cos(grade),
                 sg = std::sin(grade);
    Eigen::Vector3d a(dv * cg * c - lateral * s, dv * cg * s + lateral * c, -dv * sg);
    a.z() += vibration_ * 0.3 * ramp * std::sin(fe * t + 1.1) +
             k * (0.6 * std::sin(f1 * t + 0.7) + 0.3 * std::sin(f2 * t));
    a.x() += k * 0.15 * std::sin(f2 * t + 2.1);
    a.y() += k * 0.2 * std::sin(f1 * t + 1.9);
    return from_euler(m, a);
  }

 private:
  VehicleScript script_;
  double yaw0_, vibration_;
};

}  // namespace

std::unique_ptr<Trajectory> make_vehicle_trajectory(const TrajectoryParams& params,
                                                    double duration_s) {
  return std::make_unique<VehicleTrajectory>(params, duration_s);
}

std::vector<ScenarioFieldEvent> vehicle_field_events(double duration_s) {
  std::vector<ScenarioFieldEvent> events = VehicleScript(duration_s).events_;
  std::vector<ScenarioFieldEvent> out;
  for (const ScenarioFieldEvent& e : events)
    if (e.start_s < duration_s) out.push_back(e);
  return out;
}

}  // namespace ecompass::sim
