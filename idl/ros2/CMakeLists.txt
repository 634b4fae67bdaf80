# The ROS 2 message types eCompass-DDS publishes with --ros2 (README "ROS 2"), generated at build
# time, never committed: make_ros2_idl.py turns Debian 12's ROS .msg files (ros-sensor-msgs,
# ros-geometry-msgs) and the two ROS 2 definitions in msg/ into the IDL ROS 2 itself uses
# (`rosidl translate`, packages rosidl-tools / python3-rosidl), then fastddsgen -typeros2 writes
# C++ types registered under ROS 2's wire names (sensor_msgs::msg::dds_::Imu_ ...).
# The IDL tree (ECOMPASS_ROS2_IDL_DIR) also feeds Cyclone's idlc in tests/interop.
find_program(ROSIDL rosidl)
if(NOT ROSIDL)
  message(FATAL_ERROR "rosidl not found: apt-get install rosidl-tools python3-rosidl python3-empy "
                      "python3-catkin-pkg ros-sensor-msgs (./run installs them)")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

set(ECOMPASS_ROS2_IDL_DIR ${CMAKE_CURRENT_BINARY_DIR}/idl CACHE INTERNAL "generated ROS 2 IDL tree")
set(ROS2_CPP_DIR ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(ECOMPASS_ROS2_CPP_DIR ${ROS2_CPP_DIR} CACHE INTERNAL "generated ROS 2 C++ types")
# package -> its messages (make_ros2_idl.py's list, in dependency order)
set(ROS2_PACKAGES builtin_interfaces std_msgs geometry_msgs sensor_msgs)
set(ROS2_builtin_interfaces Time)
set(ROS2_std_msgs Header)
set(ROS2_geometry_msgs Quaternion Vector3 Vector3Stamped)
set(ROS2_sensor_msgs Imu MagneticField)

set(ROS2_MSG_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/msg/builtin_interfaces/msg/Time.msg
  ${CMAKE_CURRENT_SOURCE_DIR}/msg/std_msgs/msg/Header.msg
  /usr/share/geometry_msgs/msg/Quaternion.msg
  /usr/share/geometry_msgs/msg/Vector3.msg
  /usr/share/geometry_msgs/msg/Vector3Stamped.msg
  /usr/share/sensor_msgs/msg/Imu.msg
  /usr/share/sensor_msgs/msg/MagneticField.msg)
set(ROS2_IDL_FILES "")
set(messages "")
foreach(pkg ${ROS2_PACKAGES})
  foreach(name ${ROS2_${pkg}})
    list(APPEND ROS2_IDL_FILES ${ECOMPASS_ROS2_IDL_DIR}/${pkg}/msg/${name}.idl)
    list(APPEND messages ${pkg}/msg/${name})
  endforeach()
endforeach()
set(ECOMPASS_ROS2_MESSAGES "${messages}" CACHE INTERNAL "PKG/msg/NAME of every generated ROS 2 message")

add_custom_command(
  OUTPUT ${ROS2_IDL_FILES}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_ros2_idl.py ${ECOMPASS_ROS2_IDL_DIR}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/make_ros2_idl.py ${ROS2_MSG_SOURCES}
  COMMENT "rosidl translate: ROS 2 IDL of Imu, MagneticField, Vector3Stamped and their parts"
  VERBATIM)
add_custom_target(ecompass_ros2_idl_files DEPENDS ${ROS2_IDL_FILES})

# fastddsgen once per package (one JVM for its files). It also writes the included types' code
# into the same folder; only the package's own files are compiled, so each type is defined once.
set(ROS2_CPP_FILES "")
foreach(pkg ${ROS2_PACKAGES})
  set(idls "")
  set(outs "")
  foreach(name ${ROS2_${pkg}})
    list(APPEND idls ${ECOMPASS_ROS2_IDL_DIR}/${pkg}/msg/${name}.idl)
    foreach(suffix .h .cxx PubSubTypes.h PubSubTypes.cxx)
      list(APPEND outs ${ROS2_CPP_DIR}/${pkg}/msg/${name}${suffix})
    endforeach()
  endforeach()
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${ROS2_CPP_DIR}/${pkg}/msg
    COMMAND ${FASTDDSGEN} -typeros2 -replace -cs -I ${ECOMPASS_ROS2_IDL_DIR} -d ${ROS2_CPP_DIR}/${pkg}/msg ${idls}
    DEPENDS ${ROS2_IDL_FILES}
    COMMENT "fastddsgen -typeros2 ${pkg}"
    VERBATIM)
  list(APPEND ROS2_CPP_FILES ${outs})
endforeach()

add_library(ecompass_ros2_idl STATIC ${ROS2_CPP_FILES})
target_include_directories(ecompass_ros2_idl SYSTEM PUBLIC ${ROS2_CPP_DIR})
target_link_libraries(ecompass_ros2_idl PUBLIC fastcdr fastrtps)
set_target_properties(ecompass_ros2_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
