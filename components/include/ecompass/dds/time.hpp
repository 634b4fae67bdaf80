// Conversions between the IDL's Stamp/Vector3/Quaternion and the libraries' types.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>

#include "ecompass.h"

namespace ecompass::dds {

// The last instant a Stamp can hold: its sec is an int32, as in builtin_interfaces/Time, so the
// topics end at 2038-01-19T03:14:07.999999999Z although files and the cores' rules go to 2100.
inline constexpr std::int64_t kMaxStampNs = 2147483647LL * 1000000000LL + 999999999LL;
inline constexpr bool fits_stamp(std::int64_t ns) {
  return ns >= 0 && ns <= kMaxStampNs;
}

// `ns` must fit (fits_stamp): a later time would wrap to 1901. The writers of samples check first.
inline Stamp to_stamp(std::int64_t ns) {
  Stamp s;
  std::int64_t sec = ns / 1000000000;
  std::int64_t rem = ns % 1000000000;
  if (rem < 0) {
    rem += 1000000000;
    --sec;
  }
  s.sec(static_cast<int32_t>(sec));
  s.nanosec(static_cast<uint32_t>(rem));
  return s;
}

inline std::int64_t to_ns(const Stamp& s) {
  return static_cast<std::int64_t>(s.sec()) * 1000000000 + s.nanosec();
}

// The same for a stamp from the wire, which may carry anything: a nanosec field of 10^9 or more
// is not a time and gives INT64_MIN, outside every valid range (the cores refuse and count it).
inline std::int64_t to_ns_checked(const Stamp& s) {
  if (s.nanosec() >= 1000000000u) return INT64_MIN;
  return to_ns(s);
}

inline std::int64_t wall_clock_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

inline Vector3 to_idl(const Eigen::Vector3d& v) {
  Vector3 o;
  o.x(v.x());
  o.y(v.y());
  o.z(v.z());
  return o;
}

inline Eigen::Vector3d to_eigen(const Vector3& v) {
  return {v.x(), v.y(), v.z()};
}

inline Quaternion to_idl(const Eigen::Quaterniond& q) {
  Quaternion o;
  o.w(q.w());
  o.x(q.x());
  o.y(q.y());
  o.z(q.z());
  return o;
}

}  // namespace ecompass::dds
