# Unit tests: no DDS traffic, no CAN hardware. One ecompass_add_test per area file.
ecompass_add_test(expected_test SOURCES expected_test.cpp LIBS ecompass_common)
ecompass_add_test(printable_test SOURCES printable_test.cpp LIBS ecompass_common)
ecompass_add_test(exit_watchdog_test SOURCES exit_watchdog_test.cpp LIBS ecompass_dds)
ecompass_add_test(fastdds_log_test SOURCES fastdds_log_test.cpp LIBS ecompass_dds)
ecompass_add_test(background_worker_test SOURCES background_worker_test.cpp LIBS ecompass_io)
ecompass_add_test(imu_source_test SOURCES imu_source_test.cpp LIBS ecompass_dds)
ecompass_add_test(late_delivery_test SOURCES late_delivery_test.cpp LIBS ecompass_dds)
ecompass_add_test(idl_roundtrip_test SOURCES idl_roundtrip_test.cpp LIBS ecompass_idl ecompass_dds)
ecompass_add_test(sim_model_test SOURCES sim_model_test.cpp LIBS ecompass_sim LABELS sim)
ecompass_add_test(sim_pacer_test SOURCES sim_pacer_test.cpp LIBS ecompass_sim LABELS sim)
ecompass_add_test(sim_frames_test SOURCES sim_frames_test.cpp LIBS ecompass_sim ecompass_transport LABELS sim)
ecompass_add_test(sim_cli_test SOURCES sim_cli_test.cpp
  LIBS ecompass_transport ecompass_test_support ecompass_io LABELS sim)
add_dependencies(sim_cli_test ecompass)  # runs build/bin/ecompass sim (and decode when present)
# transport (issue 5): no CAN needed; the real-socket tests are tests/vm/socketcan_vm_test.cpp.
ecompass_add_test(transport_filter_test SOURCES transport_filter_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_dbc_test SOURCES transport_dbc_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_decoder_test SOURCES transport_decoder_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_candump_test SOURCES transport_candump_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_stamp_check_test SOURCES transport_stamp_check_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_socketcan_host_test SOURCES transport_socketcan_host_test.cpp LIBS ecompass_transport LABELS transport)
ecompass_add_test(transport_canmatrix_test SOURCES transport_canmatrix_test.cpp
  LIBS ecompass_transport ecompass_test_support nlohmann_json::nlohmann_json LABELS transport)
ecompass_add_test(transport_decode_cli_test SOURCES transport_decode_cli_test.cpp
  LIBS ecompass_transport ecompass_test_support ecompass_io LABELS transport)
if(TARGET transport_decode_cli_test)
  add_dependencies(transport_decode_cli_test ecompass)  # runs build/bin/ecompass decode
endif()
ecompass_add_test(transport_reader_cli_test DDS SOURCES transport_reader_cli_test.cpp
  LIBS ecompass_test_support LABELS transport)
if(TARGET transport_reader_cli_test)
  add_dependencies(transport_reader_cli_test ecompass)  # runs build/bin/ecompass reader
endif()
# fusion (issue 4)
ecompass_add_test(fusion_tilt_test SOURCES fusion_tilt_test.cpp LIBS ecompass_fusion LABELS fusion)
ecompass_add_test(fusion_filters_test SOURCES fusion_filters_test.cpp LIBS ecompass_fusion LABELS fusion)
ecompass_add_test(fusion_heading_gate_test SOURCES fusion_heading_gate_test.cpp LIBS ecompass_fusion LABELS fusion)
ecompass_add_test(fusion_wmm_test SOURCES fusion_wmm_test.cpp LIBS ecompass_fusion LABELS fusion)
ecompass_add_test(fusion_smoother_test SOURCES fusion_smoother_test.cpp LIBS ecompass_fusion LABELS fusion)
ecompass_add_test(fusion_vehicle_test SOURCES fusion_vehicle_test.cpp LIBS ecompass_fusion ecompass_sim LABELS fusion)
ecompass_add_test(fusion_broad_test SOURCES fusion_broad_test.cpp LIBS ecompass_fusion ecompass_io LABELS fusion)
# calibration (issue 3)
ecompass_add_test(calibration_fit_test SOURCES calibration_fit_test.cpp LIBS ecompass_calibration LABELS calibration)
# 10 s in the plain build, but 270 s (passing CI, session 11) to over 300 s (a timeout on the next
# fresh clone) under ASan beside calibration_uncertainty_test: the default 300 s was no margin.
ecompass_add_test(calibration_online_test SOURCES calibration_online_test.cpp LIBS ecompass_calibration_io ecompass_io nlohmann_json::nlohmann_json LABELS calibration
  TIMEOUT 900)
ecompass_add_test(calibration_broad_test SOURCES calibration_broad_test.cpp LIBS ecompass_calibration ecompass_io LABELS calibration)
ecompass_add_test(calibration_cli_test SOURCES calibration_cli_test.cpp LIBS ecompass_calibration_io ecompass_io LABELS calibration)
add_dependencies(calibration_cli_test ecompass)  # runs build/bin/ecompass calibrate
# ~4 min on a loaded 2-core machine (16 block-bootstrap refits of 3 real recordings + 4 simulated)
ecompass_add_test(calibration_uncertainty_test SOURCES calibration_uncertainty_test.cpp
  LIBS ecompass_calibration ecompass_io LABELS calibration TIMEOUT 1200)
ecompass_add_test(fusion_cli_test SOURCES fusion_cli_test.cpp
  LIBS ecompass_fusion ecompass_io ecompass_test_support LABELS fusion)
add_dependencies(fusion_cli_test ecompass)  # runs build/bin/ecompass fuse
ecompass_add_test(yaml_config_test SOURCES yaml_config_test.cpp LIBS ecompass_test_support)
add_dependencies(yaml_config_test ecompass)  # runs build/bin/ecompass COMPONENT --config
# offline commands under hostile input (issue 14): time rules, option ranges, outputs on error
ecompass_add_test(cli_input_test SOURCES cli_input_test.cpp LIBS ecompass_test_support ecompass_io)
add_dependencies(cli_input_test ecompass)  # runs build/bin/ecompass fuse/sim/decode
# component cores (issue 12): DDS-free, what the live components do per sensor
ecompass_add_test(fusion_core_test SOURCES fusion_core_test.cpp LIBS ecompass_fusion_core LABELS fusion)
ecompass_add_test(calibrator_core_test SOURCES calibrator_core_test.cpp LIBS ecompass_calibrator_core ecompass_io
  ecompass_calibration_io
  LABELS calibration)
ecompass_add_test(sensor_filter_test SOURCES sensor_filter_test.cpp LIBS ecompass_dds)

# ROS 2 output: the conversion core against hand-worked cases, and the generated ROS 2 types
# against the ROS 2 definitions, field by field (idl/ros2).
ecompass_add_test(ros2_test SOURCES ros2_test.cpp LIBS ecompass_ros2_core LABELS ros2)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME ros2_idl_check COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ros2_idl_check.py
  ${ECOMPASS_ROS2_IDL_DIR} ${ECOMPASS_ROS2_CPP_DIR})
set_tests_properties(ros2_idl_check PROPERTIES LABELS ros2 TIMEOUT 60)

# echo --csv rows (components/tools/topic_format.cpp, compiled here as it is into the command).
ecompass_add_test(topic_format_test SOURCES topic_format_test.cpp
  ${PROJECT_SOURCE_DIR}/components/tools/topic_format.cpp LIBS ecompass_dds fmt::fmt LABELS cli)
target_include_directories(topic_format_test PRIVATE ${PROJECT_SOURCE_DIR}/components/tools)
