# Tests in tests/bench/ (see tests/CMakeLists.txt for ecompass_add_test).
# transport (issue 5): decode throughput (target >= 1,000,000 frames/s on one core).
if(NOT TARGET benchmark::benchmark)
  find_package(benchmark REQUIRED)
endif()
add_executable(bench_transport bench_transport.cpp)
target_link_libraries(bench_transport PRIVATE ecompass_transport benchmark::benchmark ecompass_warnings)
target_compile_definitions(bench_transport PRIVATE ECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# calibration (issue 3): algebraic fit of 10,000 samples (< 1 ms) and with refinement (< 10 ms).
add_executable(bench_calibration bench_calibration.cpp)
target_link_libraries(bench_calibration PRIVATE ecompass_calibration benchmark::benchmark ecompass_warnings)
# fusion (issue 4): EKF update (< 1 us), UKF update (< 10 us), 186 s trial at 286 Hz (< 0.3 s).
add_executable(bench_fusion bench_fusion.cpp)
target_link_libraries(bench_fusion PRIVATE ecompass_fusion ecompass_io benchmark::benchmark ecompass_warnings)
target_compile_definitions(bench_fusion PRIVATE ECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# pipeline (issue 6): end-to-end latency beside a bare relay, CPU and RSS per component.
add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE ecompass_dds ecompass_io ecompass_warnings)
target_compile_definitions(bench_pipeline PRIVATE ECOMPASS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_pipeline ecompass)
# components (issue 12): N modules at 200 Hz through one calibrator and one fusion.
add_executable(bench_scale bench_scale.cpp)
target_link_libraries(bench_scale PRIVATE ecompass_dds ecompass_io ecompass_warnings)
target_compile_definitions(bench_scale PRIVATE ECOMPASS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_scale ecompass)
# soak (issue 14): the whole pipeline at 1 kHz for 30 min: seq loss, RSS growth, latency p99 per window.
add_executable(bench_soak bench_soak.cpp)
target_link_libraries(bench_soak PRIVATE ecompass_dds ecompass_io ecompass_warnings)
target_compile_definitions(bench_soak PRIVATE ECOMPASS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_soak ecompass)
