#include "ecompass/sim/rate_profile.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ecompass::sim {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;

// Cycloidal blend and its derivatives / integral with respect to u.
double blend(double u) {
  return u - std::sin(kTwoPi * u) / kTwoPi;
}
double blend_d1(double u) {
  return 1.0 - std::cos(kTwoPi * u);
}
double blend_d2(double u) {
  return kTwoPi * std::sin(kTwoPi * u);
}
// Integral of blend from 0 to u.
double blend_integral(double u) {
  return 0.5 * u * u + (std::cos(kTwoPi * u) - 1.0) / (kTwoPi * kTwoPi);
}

}  // namespace

void RateProfile::blend_to(double target, double duration_s) {
  if (!(duration_s > 0.0)) {
    throw std::invalid_argument("RateProfile: segment duration must be > 0");
  }
  const Segment s{end_time_, duration_s, end_value_, target, end_integral_};
  segments_.push_back(s);
  end_integral_ += duration_s * (s.v0 + (s.v1 - s.v0) * blend_integral(1.0));
  end_time_ += duration_s;
  end_value_ = target;
}

const RateProfile::Segment* RateProfile::find(double t) const {
  if (segments_.empty() || t < 0.0 || t >= end_time_) return nullptr;
  // Segments are contiguous and sorted by start time.
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double x, const Segment& s) { return x < s.t0; });
  return &*(it - 1);
}

double RateProfile::value(double t) const {
  if (const Segment* s = find(t)) {
    return s->v0 + (s->v1 - s->v0) * blend((t - s->t0) / s->duration);
  }
  return t < 0.0 ? initial_value_ : end_value_;
}

double RateProfile::derivative(double t) const {
  if (const Segment* s = find(t)) {
    return (s->v1 - s->v0) * blend_d1((t - s->t0) / s->duration) / s->duration;
  }
  return 0.0;
}

double RateProfile::second_derivative(double t) const {
  if (const Segment* s = find(t)) {
    return (s->v1 - s->v0) * blend_d2((t - s->t0) / s->duration) / (s->duration * s->duration);
  }
  return 0.0;
}

double RateProfile::integral(double t) const {
  if (const Segment* s = find(t)) {
    const double u = (t - s->t0) / s->duration;
    return s->integral_before + s->duration * (s->v0 * u + (s->v1 - s->v0) * blend_integral(u));
  }
  if (t < 0.0) return initial_value_ * t;
  return end_integral_ + end_value_ * (t - end_time_);
}

}  // namespace ecompass::sim
