add_executable(ffr ffr_main.cpp cmd_build_model.cpp cmd_simulate.cpp cmd_reduce_model.cpp cmd_design_primary.cpp cmd_design_controller.cpp cmd_study.cpp cmd_make_grid.cpp)
target_link_libraries(ffr PRIVATE ffr_lib CLI11::CLI11 ffr_warnings)
