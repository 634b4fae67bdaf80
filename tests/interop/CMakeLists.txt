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
