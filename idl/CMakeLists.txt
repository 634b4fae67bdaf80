# The DDS types, generated at build time from ecompass.idl (never committed).
# No -typeobject: Cyclone DDS 0.10 rejects TYPE_INFORMATION and would silently receive nothing
# (PLATFORM.md); registration also disables auto-fill (components/src/dds/participant.cpp).
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(ECOMPASS_IDL ${CMAKE_CURRENT_SOURCE_DIR}/ecompass.idl)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/ecompass/idl)
set(GEN_FILES
  ${GEN_DIR}/ecompass.h ${GEN_DIR}/ecompass.cxx
  ${GEN_DIR}/ecompassPubSubTypes.h ${GEN_DIR}/ecompassPubSubTypes.cxx)

add_custom_command(
  OUTPUT ${GEN_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN_DIR}
  COMMAND ${FASTDDSGEN} -replace -cs -d ${GEN_DIR} ${ECOMPASS_IDL}
  DEPENDS ${ECOMPASS_IDL}
  COMMENT "fastddsgen ecompass.idl"
  VERBATIM)

add_library(ecompass_idl STATIC ${GEN_FILES})
target_include_directories(ecompass_idl SYSTEM PUBLIC
  ${CMAKE_CURRENT_BINARY_DIR}/generated/ecompass/idl ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(ecompass_idl PUBLIC fastcdr fastrtps)
set_target_properties(ecompass_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_subdirectory(ros2)  # ROS 2 message types (--ros2), ros2/CMakeLists.txt
