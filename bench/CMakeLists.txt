# `cmake --build build --target bench` runs the benchmarks and writes build/bench-report.md
# (pipeline stages) and build/bench-closed-loop.md (the Table IV runs and their QPs; it needs
# the design artifacts of `make -C results`, which it makes first).
add_executable(ffr_bench bench_pipeline.cpp)
target_link_libraries(ffr_bench PRIVATE ffr_lib ffr_warnings)
add_executable(ffr_bench_closed_loop bench_closed_loop.cpp)
target_link_libraries(ffr_bench_closed_loop PRIVATE ffr_lib ffr_warnings)

set(FFR_SCEN ${PROJECT_SOURCE_DIR}/configs/scenarios)
add_custom_target(bench
  COMMAND ffr_bench ${PROJECT_SOURCE_DIR}/configs/ksa-2030.json
          ${FFR_SCEN}/fig2-ksa-2030.json --repeat 20
          --report ${CMAKE_BINARY_DIR}/bench-report.md
  COMMAND make -C ${PROJECT_SOURCE_DIR}/results -j2 FFR=$<TARGET_FILE:ffr> ksa/controller-ufls.json
          ksa/controller-ufls-wide.json ksa/controller-no-primary.json ksa/controller.json
  COMMAND ffr_bench_closed_loop ${FFR_SCEN}/s4-central.json ${FFR_SCEN}/s5-central-no-primary.json
          ${FFR_SCEN}/s6-damping-0.6.json ${FFR_SCEN}/s6-damping-0.8.json
          ${FFR_SCEN}/s6-damping-1.0.json ${FFR_SCEN}/s7-multi-area.json
          ${FFR_SCEN}/s8-pseudorandom.json ${FFR_SCEN}/s4-central-pi-agc.json
          ${FFR_SCEN}/s4-central-primary-only.json --repeat 10
          --report ${CMAKE_BINARY_DIR}/bench-closed-loop.md
  DEPENDS ffr_bench ffr_bench_closed_loop ffr
  COMMENT "Benchmarks: pipeline stages; closed-loop runs and their QPs"
  USES_TERMINAL)

# `cmake --build build --target bench-primary` times design-primary (build/bench-primary.md): KSA
# with and without the isolated-nadir constraint, and synthetic grids of 4, 10 and 100 regions
# (ffr make-grid, seed 1) with the scaling settings, with and without the constraint.
add_executable(ffr_bench_primary bench_primary.cpp)
target_link_libraries(ffr_bench_primary PRIVATE ffr_lib ffr_warnings)
set(FFR_PRIM ${PROJECT_SOURCE_DIR}/configs/primary)
add_custom_target(bench-primary
  COMMAND ffr make-grid --regions 4 -o ${CMAKE_BINARY_DIR}/bench-grid-4.json -q
  COMMAND ffr make-grid --regions 10 -o ${CMAKE_BINARY_DIR}/bench-grid-10.json -q
  COMMAND ffr make-grid --regions 100 -o ${CMAKE_BINARY_DIR}/bench-grid-100.json -q
  COMMAND ffr_bench_primary
          ksa=${PROJECT_SOURCE_DIR}/configs/ksa-2030.json=${FFR_PRIM}/ksa-2030.json
          ksa-ufls=${PROJECT_SOURCE_DIR}/configs/ksa-2030.json=${FFR_PRIM}/ksa-2030-ufls.json
          grid-4=${CMAKE_BINARY_DIR}/bench-grid-4.json=${FFR_PRIM}/scaling.json
          grid-4-ufls=${CMAKE_BINARY_DIR}/bench-grid-4.json=${FFR_PRIM}/scaling-ufls.json
          grid-10=${CMAKE_BINARY_DIR}/bench-grid-10.json=${FFR_PRIM}/scaling.json
          grid-10-ufls=${CMAKE_BINARY_DIR}/bench-grid-10.json=${FFR_PRIM}/scaling-ufls.json
          grid-100=${CMAKE_BINARY_DIR}/bench-grid-100.json=${FFR_PRIM}/scaling.json
          grid-100-ufls=${CMAKE_BINARY_DIR}/bench-grid-100.json=${FFR_PRIM}/scaling-ufls.json
          --repeat 3 --report ${CMAKE_BINARY_DIR}/bench-primary.md
  DEPENDS ffr_bench_primary ffr
  COMMENT "Benchmark: design-primary on KSA and synthetic grids"
  USES_TERMINAL)

# `cmake --build build --target bench-run` times scenario 4 whole and by stage (load, run,
# metrics, format, write, sync: `ffr simulate --timings`), 20 runs, into build/bench-run.md; it
# needs the design artifacts of `make -C results`, which it makes first.
add_custom_target(bench-run
  COMMAND make -C ${PROJECT_SOURCE_DIR}/results -j2 FFR=$<TARGET_FILE:ffr> ksa/controller-ufls.json
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/run_timings.py $<TARGET_FILE:ffr>
          ${FFR_SCEN}/s4-central.json --repeat 20 --report ${CMAKE_BINARY_DIR}/bench-run.md
  DEPENDS ffr
  COMMENT "Benchmark: one closed-loop run, whole and by stage"
  USES_TERMINAL)
