# ecompass_transport: see DESIGN.md. No DDS dependency.
add_library(ecompass_transport INTERFACE)
target_include_directories(ecompass_transport INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_transport INTERFACE Eigen3::Eigen)
add_subdirectory(sim)
