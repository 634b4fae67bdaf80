// A smooth piecewise profile of one scalar (a speed, a yaw rate, a time-warp rate) with its
// derivatives and its integral in closed form, so trajectories built from it have exact
// derivatives (the body rate matches the derivative of the orientation, the acceleration the
// derivative of the speed) without numerical integration.
//
// Each segment moves the value from v0 to v1 over its duration with the cycloidal blend
// S(u) = u - sin(2 pi u) / (2 pi), u in [0, 1], whose first derivative 1 - cos(2 pi u) is zero at
// both ends: the value is C1 (and its derivative continuous) across segment boundaries.
#pragma once

#include <vector>

namespace ecompass::sim {

class RateProfile {
 public:
  // The value before the first segment and, until a segment is added, everywhere.
  explicit RateProfile(double initial_value = 0.0)
      : initial_value_(initial_value), end_value_(initial_value) {}

  // Appends a segment of `duration_s` (> 0) that blends from the current end value to `target`.
  // A segment with target equal to the current value holds it.
  void blend_to(double target, double duration_s);
  void hold(double duration_s) { blend_to(end_value_, duration_s); }

  double end_time() const { return end_time_; }
  double end_value() const { return end_value_; }

  // Value, first and second time derivatives, and the integral from 0 to t. Before 0 the value
  // is the initial value, after end_time() the final value (the integral keeps growing linearly).
  double value(double t) const;
  double derivative(double t) const;
  double second_derivative(double t) const;
  double integral(double t) const;

 private:
  struct Segment {
    double t0, duration, v0, v1, integral_before;
  };
  const Segment* find(double t) const;

  std::vector<Segment> segments_;
  double initial_value_;
  double end_value_;
  double end_time_ = 0.0;
  double end_integral_ = 0.0;
};

}  // namespace ecompass::sim
