// Topic names of eCompass-DDS: the one place they are spelled. Programs outside the project rely
// on "ecompass/heading" with type ecompass::Heading; do not rename.
#pragma once

namespace ecompass::dds::topics {

inline constexpr const char* kRawMag = "ecompass/raw/mag";      // ecompass::MagSample
inline constexpr const char* kRawAccel = "ecompass/raw/accel";  // ecompass::AccelSample
inline constexpr const char* kRawGyro = "ecompass/raw/gyro";    // ecompass::GyroSample
inline constexpr const char* kRawImu = "ecompass/raw/imu";      // ecompass::ImuSample
inline constexpr const char* kCalibrationMag =
    "ecompass/calibration/mag";  // ecompass::MagCalibration
inline constexpr const char* kCalibrationCommand =
    "ecompass/calibration/command";  // ecompass::CalibrationCommand
inline constexpr const char* kCalibratedMag =
    "ecompass/calibrated/mag";                               // ecompass::CalibratedMagSample
inline constexpr const char* kHeading = "ecompass/heading";  // ecompass::Heading
inline constexpr const char* kStatus = "ecompass/status";    // ecompass::ComponentStatus

}  // namespace ecompass::dds::topics
