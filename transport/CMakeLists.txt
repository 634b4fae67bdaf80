# ecompass_transport: CAN frames, SocketCAN, candump logs, DBC codec, mapping + E2E, sample
# decoder. See DESIGN.md. No DDS dependency.
add_library(ecompass_transport STATIC
  src/can_frame.cpp
  src/bus_state.cpp
  src/can_filter.cpp
  src/candump.cpp
  src/dbc.cpp
  src/e2e.cpp
  src/frame_stamp_check.cpp
  src/imu_grouping.cpp
  src/mapping.cpp
  src/sample_decoder.cpp
  src/socketcan.cpp)
target_include_directories(ecompass_transport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_transport PUBLIC Eigen3::Eigen ecompass_common PRIVATE yaml-cpp ecompass_warnings)

# The simulator of the reference module (issue 5), its own library: ecompass_sim.
add_subdirectory(sim)
