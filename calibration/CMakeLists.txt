# ecompass_calibration: see DESIGN.md. No DDS dependency, no JSON.
add_library(ecompass_calibration STATIC
  src/calibration_types.cpp
  src/calibration_check.cpp
  src/coverage.cpp
  src/algebraic_fit.cpp
  src/geometric_refinement.cpp
  src/heading_prediction.cpp
  src/ellipsoid_fit.cpp
  src/reading_noise.cpp
  src/online_calibrator.cpp
  src/accel_calibration.cpp)
target_include_directories(ecompass_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_calibration PUBLIC Eigen3::Eigen PRIVATE ecompass_common fmt::fmt ecompass_warnings)

# ecompass_calibration_io: the calibration files, kept out of the algorithms: the calibration
# JSON (written by `ecompass calibrate`, read by `fuse --calibration`, `calibrator --calibration`)
# and the online calibrator's state file. Atomic writes come from ecompass_io.
add_library(ecompass_calibration_io STATIC
  io/src/calibration_json.cpp
  io/src/calibration_state_file.cpp
  io/src/json_text.cpp)
target_include_directories(ecompass_calibration_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/io/include)
target_link_libraries(ecompass_calibration_io PUBLIC ecompass_common ecompass_calibration Eigen3::Eigen
  PRIVATE ecompass_io nlohmann_json::nlohmann_json fmt::fmt ecompass_warnings)

# The calibrator component's core: one sensor module's pairing, commands, acceptance and state,
# without DDS (components/calibrator/ wires it to topics and state files).
add_library(ecompass_calibrator_core STATIC src/calibrator_core.cpp)
target_link_libraries(ecompass_calibrator_core PUBLIC ecompass_common ecompass_calibration ecompass_input_check
  PRIVATE fmt::fmt ecompass_warnings)
