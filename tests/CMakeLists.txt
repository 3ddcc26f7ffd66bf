include(Catch)
add_library(ffr_test_main OBJECT test_main.cpp)
target_link_libraries(ffr_test_main PUBLIC Catch2::Catch2)

# ffr_test(name source...): one Catch2 executable, its cases registered with CTest.
function(ffr_test name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:ffr_test_main>)
  target_link_libraries(${name} PRIVATE ffr_lib Catch2::Catch2 ffr_warnings)
  target_compile_definitions(${name} PRIVATE FFR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  catch_discover_tests(${name})
endfunction()

ffr_test(model_test model/turbine_model_test.cpp model/model_builder_test.cpp)
ffr_test(sim_test sim/open_loop_test.cpp sim/metrics_test.cpp)
ffr_test(io_test io/json_reader_test.cpp)
