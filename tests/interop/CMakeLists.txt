# Cyclone DDS programs generated from the same idl/ecompass.idl with Cyclone's idlc: the proof
# of the contract with other DDS implementations.
find_package(CycloneDDS QUIET)
if(NOT CycloneDDS_FOUND)
  message(WARNING "Cyclone DDS not found: interop tests are not built (apt-get install cyclonedds-dev)")
  return()
endif()
idlc_generate(TARGET ecompass_cyclone_idl FILES ${PROJECT_SOURCE_DIR}/idl/ecompass.idl WARNINGS no-implicit-extensibility)
add_executable(cyclone_heading_sub cyclone_heading_sub.c)
target_link_libraries(cyclone_heading_sub PRIVATE ecompass_cyclone_idl CycloneDDS::ddsc)
add_executable(cyclone_raw_pub cyclone_raw_pub.c)
target_link_libraries(cyclone_raw_pub PRIVATE ecompass_cyclone_idl CycloneDDS::ddsc m)

# The ROS 2 topics (--ros2) read the way a ROS 2 node on rmw_cyclonedds_cpp would: idlc on the ROS 2
# IDL generated in idl/ros2, run per package folder (idlc writes into the current folder and the
# generated includes name PKG/msg/NAME.h).
find_program(IDLC idlc REQUIRED)
set(ROS2_CYCLONE_DIR ${CMAKE_CURRENT_BINARY_DIR}/ros2)
set(ros2_c_files "")
foreach(message ${ECOMPASS_ROS2_MESSAGES})
  get_filename_component(folder ${message} DIRECTORY)
  get_filename_component(name ${message} NAME)
  set(out ${ROS2_CYCLONE_DIR}/${message}.c ${ROS2_CYCLONE_DIR}/${message}.h)
  file(MAKE_DIRECTORY ${ROS2_CYCLONE_DIR}/${folder})  # the command runs in it
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${IDLC} -x final -I ${ECOMPASS_ROS2_IDL_DIR} ${ECOMPASS_ROS2_IDL_DIR}/${message}.idl
    WORKING_DIRECTORY ${ROS2_CYCLONE_DIR}/${folder}
    DEPENDS ecompass_ros2_idl_files ${ECOMPASS_ROS2_IDL_DIR}/${message}.idl
    COMMENT "idlc ${message}.idl"
    VERBATIM)
  list(APPEND ros2_c_files ${ROS2_CYCLONE_DIR}/${message}.c)
endforeach()
add_library(ecompass_cyclone_ros2_idl STATIC ${ros2_c_files})
target_include_directories(ecompass_cyclone_ros2_idl PUBLIC ${ROS2_CYCLONE_DIR})
target_link_libraries(ecompass_cyclone_ros2_idl PUBLIC CycloneDDS::ddsc)
add_executable(cyclone_ros2_sub cyclone_ros2_sub.c)
target_link_libraries(cyclone_ros2_sub PRIVATE ecompass_cyclone_ros2_idl CycloneDDS::ddsc)
if(TARGET ros2_topics_test)
  add_dependencies(ros2_topics_test cyclone_ros2_sub)
endif()
