// Status flags of a fused attitude estimate. The bit values are those of HEADING_FLAG_* in
// idl/ecompass.idl, so the DDS fusion component passes them through unchanged.
#pragma once

#include <cstdint>

namespace ecompass::fusion {

constexpr std::uint32_t kFlagInitializing = 0x00000001;  // filter not converged yet
constexpr std::uint32_t kFlagMagDisturbed =
    0x00000002;  // magnetometer updates rejected/de-weighted
constexpr std::uint32_t kFlagAccelDisturbed = 0x00000004;  // linear acceleration: tilt de-weighted
constexpr std::uint32_t kFlagAtRest = 0x00000008;          // rest detected, gyro bias estimated
constexpr std::uint32_t kFlagUncalibrated = 0x00000010;    // magnetometer not calibrated
constexpr std::uint32_t kFlagStaleInput = 0x00000020;      // set by the component (deadlines)
constexpr std::uint32_t kFlagGimbal = 0x00000040;  // |pitch| near 90 deg: heading ill-defined
constexpr std::uint32_t kFlagSampleSkipped = 0x00000080;       // an invalid sample was skipped
constexpr std::uint32_t kFlagNoGyro = 0x00000100;              // running without a gyroscope
constexpr std::uint32_t kFlagTrueHeadingInvalid = 0x00000200;  // declination unknown

}  // namespace ecompass::fusion
