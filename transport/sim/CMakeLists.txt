# ecompass_sim: physical model of the reference sensor module and its CAN frames (issue 5).
# No DDS. The frame side uses the DBC codec, mapping and encoder of ecompass_transport.
add_library(ecompass_sim STATIC
  src/random.cpp
  src/rate_profile.cpp
  src/trajectory.cpp
  src/vehicle_drive.cpp
  src/earth_field.cpp
  src/sensor_model.cpp
  src/sample_generator.cpp
  src/frame_generator.cpp
  src/pacer.cpp)
target_include_directories(ecompass_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ecompass_sim PUBLIC Eigen3::Eigen ecompass_transport PRIVATE ecompass_warnings)
target_compile_definitions(ecompass_sim PRIVATE ECOMPASS_CAN_DIR="${PROJECT_SOURCE_DIR}/deploy/can")
