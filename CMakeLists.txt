cmake_minimum_required(VERSION 3.20)
project(ecompass_dds VERSION 0.1.0 LANGUAGES C CXX)

# One build for the whole stack. Algorithm libraries (transport/, calibration/, fusion/) never
# depend on DDS; the generated IDL types are their own target; components/ links everything.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# ECOMPASS_SANITIZE: OFF, address (AddressSanitizer + UndefinedBehaviorSanitizer; ON means the
# same) or thread (ThreadSanitizer). Built -O1 -g1: fast enough for the recorded-data tests (Eigen
# at -O0 is tens of times slower); line tables only (-g1) give the reports file:line for every
# frame at a fraction of full debug info's compile and link time (CI builds these every run).
set(ECOMPASS_SANITIZE OFF CACHE STRING "OFF, address (ASan + UBSan) or thread (TSan)")
option(ECOMPASS_BUILD_TESTS "Build the test suite" ON)
option(ECOMPASS_BUILD_BENCH "Build the benchmarks under tests/bench" ON)
# The sanitizer builds of `./run test` leave these out: the VM tests run the normal build's
# binaries in qemu, and the fuzz targets are built with ASan + UBSan by tests/fuzz/run_fuzz.sh.
option(ECOMPASS_BUILD_VM_TESTS "Register the real-SocketCAN tests under tests/vm (qemu)" ON)
option(ECOMPASS_BUILD_FUZZ_REPLAY "Build the fuzz targets' corpus replays (ctest fuzz_corpus_*)" ON)
option(ECOMPASS_FUZZ "libFuzzer targets under tests/fuzz (clang, own build dir; tests/fuzz/run_fuzz.sh)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings for our own code only (generated code and third-party headers are excluded by target).
add_library(ecompass_warnings INTERFACE)
target_compile_options(ecompass_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
  -Wcast-align -Woverloaded-virtual -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra>)

if(ECOMPASS_SANITIZE STREQUAL "ON" OR ECOMPASS_SANITIZE STREQUAL "address")
  add_compile_options(-O1 -g1 -fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(ECOMPASS_SANITIZE STREQUAL "thread")
  add_compile_options(-O1 -g1 -fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  # pthread_mutex_clocklock through pthread_mutex_timedlock, which TSan sees (why: the file's
  # comment); in every executable, so that the libraries they load use it too.
  add_library(ecompass_tsan_clocklock OBJECT tests/support/tsan_clocklock.c)
  link_libraries(ecompass_tsan_clocklock)
elseif(ECOMPASS_SANITIZE AND NOT ECOMPASS_SANITIZE STREQUAL "OFF")
  message(FATAL_ERROR "ECOMPASS_SANITIZE: expected OFF, address or thread, got '${ECOMPASS_SANITIZE}'")
endif()

if(ECOMPASS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ECOMPASS_FUZZ needs clang (CC=clang CXX=clang++ in a build dir of its own)")
  endif()
  # Coverage instrumentation for libFuzzer plus ASan/UBSan on every library the targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(transport)
add_subdirectory(calibration)
add_subdirectory(fusion)
add_subdirectory(components)

# `cmake --install build [--prefix /usr/local]`: the binary and the data it reads at run time,
# found beside it in PREFIX/share/ecompass (common/include/ecompass/data_dir.hpp), with the
# profiles, example configs, systemd units and security script to copy from there into /etc.
install(TARGETS ecompass RUNTIME DESTINATION bin)
install(DIRECTORY deploy/can/ DESTINATION share/ecompass/can
        FILES_MATCHING PATTERN "*.dbc" PATTERN "*.yaml" PATTERN "*.md")
install(FILES deploy/wmm/wmm2025.wmm deploy/wmm/wmm2025.wmm.cof deploy/wmm/README.md
        DESTINATION share/ecompass/wmm)
install(FILES deploy/profiles/ecompass_profiles.xml DESTINATION share/ecompass/profiles)
install(DIRECTORY deploy/config/ DESTINATION share/ecompass/config)
install(DIRECTORY deploy/systemd/ DESTINATION share/ecompass/systemd)
install(PROGRAMS deploy/security/make_security.sh DESTINATION share/ecompass/security)

if(ECOMPASS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
