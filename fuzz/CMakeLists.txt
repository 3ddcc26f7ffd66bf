# libFuzzer targets, one per loader (docs/fuzzing.md). Built only with -DFFR_FUZZ=ON (clang++);
# the libraries are then compiled with -fsanitize=fuzzer-no-link,address,undefined (top level).
set(FFR_FUZZ_TARGETS "")
function(ffr_fuzz_target name)
  add_executable(fuzz_${name} ${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN} ffr_warnings)
  target_compile_definitions(fuzz_${name} PRIVATE
    FFR_FUZZ_DEFAULT_FIXTURES="${CMAKE_BINARY_DIR}/fixtures")
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(FFR_FUZZ_TARGETS ${FFR_FUZZ_TARGETS} fuzz_${name} PARENT_SCOPE)
endfunction()

ffr_fuzz_target(grid ffr_model)
ffr_fuzz_target(scenario ffr_sim)
ffr_fuzz_target(mpc_settings ffr_artifacts)
ffr_fuzz_target(primary_artifact ffr_artifacts)
ffr_fuzz_target(reduced_artifact ffr_artifacts)
ffr_fuzz_target(controller ffr_artifacts)
ffr_fuzz_target(design_settings ffr_primary)
ffr_fuzz_target(reduction_settings ffr_reduce)
ffr_fuzz_target(study ffr_study)

add_custom_target(fuzz_all DEPENDS ${FFR_FUZZ_TARGETS})
