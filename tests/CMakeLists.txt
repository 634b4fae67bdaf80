# Test suite: unit (no DDS, no CAN), integration (multi-process DDS, confined), vm (real SocketCAN
# in qemu), bench (figures, not pass/fail), fuzz.
find_package(GTest REQUIRED)
include(GoogleTest)

set(ECOMPASS_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(ECOMPASS_NETNS_WRAPPER ${CMAKE_CURRENT_SOURCE_DIR}/support/in_private_netns.sh)

# ecompass_add_test(NAME SOURCES ... [LIBS ...] [DDS] [LABELS ...] [TIMEOUT s])
#   DDS: the test talks DDS. ctest runs it through support/in_private_netns.sh, which puts it in
#   a fresh network namespace with only loopback (the network rule), and its participants are
#   also confined to 127.0.0.1 by ECOMPASS_LOOPBACK=1.
function(ecompass_add_test name)
  cmake_parse_arguments(T "DDS" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main ecompass_warnings)
  target_compile_definitions(${name} PRIVATE
    ECOMPASS_TEST_DATA="${ECOMPASS_TEST_DATA}"
    ECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ECOMPASS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  if(T_DDS)
    add_test(NAME ${name} COMMAND ${ECOMPASS_NETNS_WRAPPER} $<TARGET_FILE:${name}>)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "ECOMPASS_LOOPBACK=1"
      LABELS "dds;${T_LABELS}" TIMEOUT ${T_TIMEOUT})
  else()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

add_subdirectory(support)
add_subdirectory(unit)
add_subdirectory(integration)
if(ECOMPASS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(ECOMPASS_BUILD_VM_TESTS)
  add_subdirectory(vm)
endif()
add_subdirectory(interop)
if(ECOMPASS_BUILD_FUZZ_REPLAY OR ECOMPASS_FUZZ)
  add_subdirectory(fuzz)
endif()  # libFuzzer targets with ECOMPASS_FUZZ, else their corpora replayed by ctest

# deploy/'s XML is read by tools other than Fast DDS (xmllint, editors, the Discovery Server's
# own loader): it must be well-formed. Fast DDS's tinyxml2 forgave a "--" inside a comment there.
find_package(Python3 REQUIRED COMPONENTS Interpreter)  # the build needs it anyway (idl/ros2)
add_test(NAME profiles_xml_well_formed
         COMMAND ${Python3_EXECUTABLE} -c
                 "import sys, xml.dom.minidom; [xml.dom.minidom.parse(f) for f in sys.argv[1:]]"
                 ${PROJECT_SOURCE_DIR}/deploy/profiles/ecompass_profiles.xml)

# deploy/systemd's units, read by systemd's own parser (tests/support/verify_systemd_units.sh).
add_test(NAME systemd_units_verify
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/support/verify_systemd_units.sh
                 ${PROJECT_SOURCE_DIR}/deploy/systemd $<TARGET_FILE:ecompass>)
set_tests_properties(systemd_units_verify PROPERTIES SKIP_RETURN_CODE 77)
