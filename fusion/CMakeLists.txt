# ecompass_fusion: tilt compensation, KF / EKF / UKF, disturbance detection, World Magnetic Model
# (see DESIGN.md). Eigen and GeographicLib; no DDS, no CAN.
find_library(GEOGRAPHICLIB_LIBRARY NAMES GeographicLib REQUIRED)
find_path(GEOGRAPHICLIB_INCLUDE_DIR GeographicLib/MagneticModel.hpp REQUIRED)

add_library(ecompass_fusion STATIC
  src/attitude_estimator.cpp
  src/estimator_param_names.cpp
  src/heading_kalman_filter.cpp
  src/inertial_accel_lowpass.cpp
  src/linear_acceleration_detector.cpp
  src/magnetic_disturbance_detector.cpp
  src/magnetic_heading_gate.cpp
  src/gyro_scale_estimator.cpp
  src/orientation_filter.cpp
  src/quaternion_ekf.cpp
  src/quaternion_ukf.cpp
  src/rest_detector.cpp
  src/rotation.cpp
  src/rts_smoother.cpp
  src/tilt_compensator.cpp
  src/world_magnetic_model.cpp)
target_include_directories(ecompass_fusion PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(ecompass_fusion SYSTEM PRIVATE ${GEOGRAPHICLIB_INCLUDE_DIR})
target_link_libraries(ecompass_fusion PUBLIC Eigen3::Eigen ecompass_common PRIVATE ${GEOGRAPHICLIB_LIBRARY} fmt::fmt ecompass_warnings)
# Where the World Magnetic Model files are found unless $ECOMPASS_WMM_DIR says otherwise.
target_compile_definitions(ecompass_fusion PRIVATE ECOMPASS_WMM_DIR="${PROJECT_SOURCE_DIR}/deploy/wmm")
# The filters run at every sensor sample: -O3 (after the build type's -O2, so it wins) unrolls
# and inlines the fixed-size 6x6 / 6x3 products. Measured with bench_fusion's EKF step on this
# machine under load: 0.65 us at -O2, 0.46-0.54 us at -O3. IEEE semantics are kept (no fast-math),
# so the results are the same.
target_compile_options(ecompass_fusion PRIVATE $<$<CONFIG:Release,RelWithDebInfo>:-O3>)

# The input check every live component core applies (time rules, finite and plausible values);
# shared by the fusion core and the calibrator core (calibration/). No DDS.
add_library(ecompass_input_check STATIC src/input_check.cpp)
target_include_directories(ecompass_input_check PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_input_check PUBLIC Eigen3::Eigen PRIVATE ecompass_warnings)

# The fusion component's core: one sensor module's alignment, staleness, estimator and flags,
# without DDS (components/fusion/ wires it to topics).
add_library(ecompass_fusion_core STATIC src/fusion_core.cpp)
target_link_libraries(ecompass_fusion_core PUBLIC ecompass_fusion ecompass_input_check
  PRIVATE ecompass_warnings)
