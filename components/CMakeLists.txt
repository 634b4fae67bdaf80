# components/: the DDS processes and the `ecompass` CLI. Thin shells over the libraries.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/ecompass/version.hpp @ONLY)

# Shared DDS set-up: participant, profiles, topic names, type registration.
add_library(ecompass_dds STATIC
  src/dds/exit_watchdog.cpp
  src/dds/fastdds_log.cpp
  src/dds/participant.cpp
  src/dds/sensor_filter.cpp
  src/component/common_options.cpp
  src/component/shutdown.cpp
  src/component/status_reporter.cpp
  src/component/yaml_config.cpp)
target_include_directories(ecompass_dds PUBLIC include ${CMAKE_CURRENT_BINARY_DIR}/include)
find_package(tinyxml2 CONFIG REQUIRED)  # Fast DDS's XML parser: named errors in a profiles file
target_link_libraries(ecompass_dds PUBLIC ecompass_common ecompass_idl fastrtps fastcdr spdlog::spdlog CLI11::CLI11
  Eigen3::Eigen yaml-cpp
  PRIVATE ecompass_warnings tinyxml2::tinyxml2)
target_compile_definitions(ecompass_dds PRIVATE
  ECOMPASS_DEFAULT_PROFILES="${PROJECT_SOURCE_DIR}/deploy/profiles/ecompass_profiles.xml")

# components/io: what the processes share that is not DDS: durable file writes, CSV tables,
# stamps as text, SVG plots, child processes (the demo, tests and benchmarks start the
# project's programs through it) and a background worker thread. No DDS.
add_library(ecompass_io STATIC
  io/atomic_file.cpp
  io/background_worker.cpp
  io/child_process.cpp
  io/csv_table.cpp
  io/time_text.cpp
  io/svg_plot.cpp)
target_include_directories(ecompass_io PUBLIC io ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(ecompass_io PUBLIC ecompass_common CLI11::CLI11 fmt::fmt Threads::Threads PRIVATE ecompass_warnings)

# components/ros2: ROS 2 output (--ros2). The conversion core (REP 103/145 frames, units, time,
# covariances, topic and frame names) is DDS-free and unit tested; the publisher fills the ROS 2
# types generated in idl/ros2 and writes them.
add_library(ecompass_ros2_core STATIC ros2/ros_frames.cpp ros2/ros_messages.cpp ros2/ros_names.cpp)
target_include_directories(ecompass_ros2_core PUBLIC ros2)
target_link_libraries(ecompass_ros2_core PUBLIC Eigen3::Eigen ecompass_fusion PRIVATE ecompass_warnings)
add_library(ecompass_ros2 STATIC ros2/ros2_publisher.cpp)
target_link_libraries(ecompass_ros2 PUBLIC ecompass_ros2_core ecompass_ros2_idl ecompass_dds
  PRIVATE ecompass_warnings)

# One object library per subcommand keeps each area buildable on its own.
add_executable(ecompass
  cli/main.cpp
  cli/sim_command.cpp
  cli/sim_field.cpp
  tools/topic_format.cpp
  tools/ros2_format.cpp
  tools/echo_command.cpp
  tools/status_command.cpp
  reader/frame_source.cpp
  reader/reader_command.cpp
  calibrator/calibrator_command.cpp
  fusion/fusion_command.cpp
  demo/demo_command.cpp
  cli/decode_command.cpp
  cli/csv_checks.cpp
  cli/fuse_command.cpp
  cli/calibrate_command.cpp)
target_include_directories(ecompass PRIVATE cli)  # command.hpp, commands.hpp
target_link_libraries(ecompass PRIVATE ecompass_io ecompass_dds ecompass_ros2 ecompass_warnings)
target_link_libraries(ecompass PRIVATE ecompass_fusion ecompass_fusion_core ecompass_calibrator_core
  ecompass_calibration_io)
target_link_libraries(ecompass PRIVATE ecompass_sim ecompass_fusion)  # ecompass sim (WMM field)
target_link_libraries(ecompass PRIVATE ecompass_transport)  # ecompass decode
target_link_libraries(ecompass PRIVATE ecompass_calibration_io)  # ecompass calibrate
target_compile_definitions(ecompass PRIVATE ECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
