# Test support shared by every DDS test: the network-namespace wrapper (in_private_netns.sh) and
# a GoogleTest helper that spawns the project's binaries as child processes.
add_library(ecompass_test_support STATIC process.cpp host_network.cpp heading_log.cpp)
target_include_directories(ecompass_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ecompass_test_support PUBLIC GTest::gtest ecompass_io PRIVATE ecompass_warnings)
target_compile_definitions(ecompass_test_support PRIVATE ECOMPASS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
# The multi-process tests' waits are bounds on a healthy run's time; instrumented processes are
# several times slower (measured here: ASan about 2-3x, TSan 5x and more), so a sanitizer build
# waits longer (process.hpp: time_scale()).
if(ECOMPASS_SANITIZE STREQUAL "thread")
  set(ecompass_test_time_scale 5)
elseif(ECOMPASS_SANITIZE STREQUAL "ON" OR ECOMPASS_SANITIZE STREQUAL "address")
  set(ecompass_test_time_scale 3)
else()
  set(ecompass_test_time_scale 1)
endif()
target_compile_definitions(ecompass_test_support PRIVATE ECOMPASS_TEST_TIME_SCALE=${ecompass_test_time_scale})
