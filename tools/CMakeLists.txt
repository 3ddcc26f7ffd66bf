add_library(ffr_cli_main OBJECT cli_main.cpp)
target_link_libraries(ffr_cli_main PUBLIC ffr_io CLI11::CLI11 PRIVATE ffr_warnings)

add_executable(ffr ffr_main.cpp cmd_build_model.cpp cmd_simulate.cpp cmd_reduce_model.cpp
  cmd_design_primary.cpp cmd_design_controller.cpp cmd_study.cpp cmd_make_grid.cpp
  cmd_assess.cpp cmd_plot.cpp cmd_analyze.cpp cmd_export.cpp)
target_link_libraries(ffr PRIVATE ffr_lib ffr_cli_main CLI11::CLI11 ffr_warnings)
# ffr plot finds results/plot/figures.py in the source tree it was built from (docs/plot.md).
target_compile_definitions(ffr PRIVATE FFR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The separate runner: the runtime libraries only.
add_executable(ffr-run ffr_run.cpp)
target_link_libraries(ffr-run PRIVATE ffr_runtime ffr_cli_main CLI11::CLI11 ffr_warnings)
