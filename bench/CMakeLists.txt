# `cmake --build build --target bench` runs the benchmark and writes build/bench-report.md.
add_executable(ffr_bench bench_pipeline.cpp)
target_link_libraries(ffr_bench PRIVATE ffr_lib ffr_warnings)
add_custom_target(bench
  COMMAND ffr_bench ${PROJECT_SOURCE_DIR}/configs/ksa-2030.json
          ${PROJECT_SOURCE_DIR}/configs/scenarios/fig2-ksa-2030.json --repeat 20
          --report ${CMAKE_BINARY_DIR}/bench-report.md
  DEPENDS ffr_bench
  COMMENT "Benchmark: build-model and a 30 s open-loop run on KSA 2030"
  USES_TERMINAL)
