# ecompass_calibration: see DESIGN.md. No DDS dependency.
add_library(ecompass_calibration STATIC
  src/calibration_types.cpp
  src/coverage.cpp
  src/algebraic_fit.cpp
  src/geometric_refinement.cpp
  src/heading_prediction.cpp
  src/ellipsoid_fit.cpp
  src/online_calibrator.cpp
  src/accel_calibration.cpp)
target_include_directories(ecompass_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_calibration PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt ecompass_warnings)
