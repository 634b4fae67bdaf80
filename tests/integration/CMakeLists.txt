# Multi-process DDS tests. Every test is DDS-confined (see ecompass_add_test ... DDS).
add_executable(heading_probe heading_probe.cpp)
target_link_libraries(heading_probe PRIVATE ecompass_dds ecompass_warnings)

ecompass_add_test(heading_pubsub_test DDS SOURCES heading_pubsub_test.cpp
  LIBS ecompass_test_support TIMEOUT 180)
add_dependencies(heading_pubsub_test heading_probe)

ecompass_add_test(pipeline_test DDS SOURCES pipeline_test.cpp LIBS ecompass_test_support ecompass_dds TIMEOUT 900)
add_dependencies(pipeline_test ecompass)
if(TARGET cyclone_heading_sub)
  add_dependencies(pipeline_test cyclone_heading_sub cyclone_raw_pub)
endif()

ecompass_add_test(security_test DDS SOURCES security_test.cpp LIBS ecompass_test_support TIMEOUT 300)
add_dependencies(security_test ecompass)

ecompass_add_test(data_callback_test DDS SOURCES data_callback_test.cpp LIBS ecompass_test_support ecompass_dds
  TIMEOUT 60)

# --config through the real command, live (issue 14: the file used to be parsed and ignored).
ecompass_add_test(config_test DDS SOURCES config_test.cpp LIBS ecompass_test_support TIMEOUT 120)
add_dependencies(config_test ecompass)

# kill -9 and restart of each component under load, 20 rounds each (issue 14, faults).
ecompass_add_test(fault_test DDS SOURCES fault_test.cpp LIBS ecompass_test_support ecompass_idl TIMEOUT 900)
add_dependencies(fault_test ecompass)

ecompass_add_test(many_modules_test DDS SOURCES many_modules_test.cpp LIBS ecompass_test_support ecompass_dds
  TIMEOUT 300)
add_dependencies(many_modules_test ecompass)

# `ecompass demo` in a real terminal (tmux at 80 and 160 columns) and through a pipe (issue 13).
ecompass_add_test(demo_terminal_test DDS SOURCES demo_terminal_test.cpp LIBS ecompass_test_support
  TIMEOUT 300)
add_dependencies(demo_terminal_test ecompass)

# Separate hosts on a LAN without multicast (Discovery Server) and link cuts (issue 13). Each test
# builds its own namespaces and bridge; it skips without root, ip, nft or fastdds-tools.
ecompass_add_test(separate_hosts_test DDS SOURCES separate_hosts_test.cpp LIBS ecompass_test_support ecompass_idl
  TIMEOUT 900)
add_dependencies(separate_hosts_test ecompass)

# --ros2 (issue 13): the pipeline's ROS 2 topics read by a Cyclone DDS subscriber built from the
# generated ROS 2 IDL, checked against the pipeline's own topics; echo and status on them.
ecompass_add_test(ros2_topics_test DDS SOURCES ros2_topics_test.cpp
  LIBS ecompass_test_support ecompass_ros2_core TIMEOUT 400 LABELS ros2)
add_dependencies(ros2_topics_test ecompass)  # and cyclone_ros2_sub (tests/interop)
