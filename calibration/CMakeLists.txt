# ecompass_calibration: see DESIGN.md. No DDS dependency.
add_library(ecompass_calibration INTERFACE)
target_include_directories(ecompass_calibration INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_calibration INTERFACE Eigen3::Eigen)
