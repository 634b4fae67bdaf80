# ecompass_fusion: see DESIGN.md. No DDS dependency.
add_library(ecompass_fusion INTERFACE)
target_include_directories(ecompass_fusion INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_fusion INTERFACE Eigen3::Eigen)
