# libFuzzer targets (issue 14). With -DECOMPASS_FUZZ=ON, in a build directory of their own
# configured with clang (CC=clang CXX=clang++; tests/fuzz/run_fuzz.sh does both and runs them),
# each is a libFuzzer binary. In an ordinary build each target is instead linked with
# replay_main.cpp and run by ctest over its committed corpus (test fuzz_corpus_<target>), so seeds
# and regression inputs stay checked without clang.
#
# To add a target: write fuzz_<what>.cpp defining LLVMFuzzerTestOneInput (fuzz_common.hpp has
# helpers), add one ecompass_add_fuzzer() line below, and put a few small seed inputs in
# corpus/fuzz_<what>/. run_fuzz.sh picks every target up from fuzz_targets.txt.
set(ECOMPASS_FUZZ_TARGETS "" CACHE INTERNAL "")

# ecompass_add_fuzzer(NAME SOURCES ... [LIBS ...])
function(ecompass_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  if(ECOMPASS_FUZZ)
    add_executable(${name} ${F_SOURCES})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set(ECOMPASS_FUZZ_TARGETS ${ECOMPASS_FUZZ_TARGETS} ${name} CACHE INTERNAL "")
  else()
    add_executable(${name} ${F_SOURCES} replay_main.cpp)
    add_test(NAME fuzz_corpus_${name} COMMAND ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_corpus_${name} PROPERTIES LABELS "fuzz;transport" TIMEOUT 120)
  endif()
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

ecompass_add_fuzzer(fuzz_dbc SOURCES fuzz_dbc.cpp LIBS ecompass_transport)
ecompass_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp LIBS ecompass_transport)
ecompass_add_fuzzer(fuzz_decoder SOURCES fuzz_decoder.cpp LIBS ecompass_transport)
ecompass_add_fuzzer(fuzz_mapping SOURCES fuzz_mapping.cpp LIBS ecompass_transport)

if(ECOMPASS_FUZZ)
  string(REPLACE ";" "\n" _fuzz_list "${ECOMPASS_FUZZ_TARGETS}")
  file(WRITE ${CMAKE_BINARY_DIR}/fuzz_targets.txt "${_fuzz_list}\n")
endif()
