# Two groups of libraries (docs/architecture.md):
#  - runtime: what a control room's runner needs to load the frozen artifacts and run them
#    against the full plant. Links Eigen, nlohmann-json and SUNDIALS only; ffr-run is built from
#    it alone (the CTest test runner.links-runtime-only checks that).
#  - design: the stages that make the artifacts: primary design (NLopt, Ipopt), model reduction
#    and the Riccati/Hautus work (SLICOT), the MPC prediction model and condensing, the Ipopt QP
#    backend.
# ffr_runtime, ffr_design and ffr_lib (both) are the umbrellas.
function(ffr_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  # Installed (cmake/install.cmake, docs/install.md): the headers under include/ffr, which is on
  # the path too because they include each other as "io/errors.hpp"; ffr_warnings is the tree's.
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib>
    $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated> $<INSTALL_INTERFACE:include/ffr>
    $<INSTALL_INTERFACE:include>)
  target_compile_features(${name} PUBLIC cxx_std_20)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE $<BUILD_INTERFACE:ffr_warnings>)
  ffr_use_pch(${name} ffr_io ${FFR_PCH_LIB})
endfunction()

# --- runtime -------------------------------------------------------------------------------
# SHA-256 content hashes (io/hash.cpp): OpenSSL's libcrypto (Debian libssl-dev), which uses the
# processor's SHA extensions where it has them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
ffr_library(ffr_io SOURCES io/errors.cpp io/json_reader.cpp io/json_matrix.cpp io/atomic_write.cpp
  io/interrupt.cpp io/output_guard.cpp io/hash.cpp io/csv.cpp io/json_writer.cpp io/provenance.cpp
  io/memory.cpp
  DEPS nlohmann_json::nlohmann_json Eigen3::Eigen PkgConfig::CRYPTO)
# The dense kernels (matrix exponential, zero-order hold, eigenvalues), compiled once.
ffr_library(ffr_dense SOURCES lti/dense.cpp lti/sparse_expm.cpp DEPS ffr_io Eigen3::Eigen)
ffr_library(ffr_model SOURCES model/turbine_model.cpp model/steam_reheat.cpp model/gas_rowen.cpp
  model/hydro.cpp model/grid.cpp model/grid_loader.cpp model/model_builder.cpp model/model_io.cpp
  DEPS ffr_io)
ffr_library(ffr_sim SOURCES sim/cvode_integrator.cpp sim/scenario.cpp sim/open_loop.cpp
  sim/metrics.cpp sim/sim_output.cpp
  DEPS ffr_model ffr_assess SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
       SUNDIALS::sunlinsoldense_shared)
# The artifacts that pass between the stages, each one C++ type with its reader and writer, and
# the primary filter block F_i(s) they describe.
ffr_library(ffr_artifacts SOURCES primary/primary_controller.cpp primary/primary_artifact.cpp
  reduce/reduced_artifact.cpp mpc/mpc_settings.cpp mpc/condensed_qp.cpp mpc/controller.cpp
  mpc/distributed_polish.cpp
  mpc/distributed_qp.cpp
  DEPS ffr_model ffr_qp Threads::Threads)
# The active-set QP solver the runner calls (Eigen only) and the backend registry.
ffr_library(ffr_qp SOURCES qp/qp.cpp qp/goldfarb_idnani.cpp DEPS ffr_io Eigen3::Eigen)
ffr_library(ffr_closedloop SOURCES closedloop/run_inputs.cpp closedloop/disturbance.cpp
  closedloop/loop_system.cpp closedloop/pi_agc.cpp closedloop/mpc_runtime.cpp
  closedloop/propagation.cpp closedloop/deadband.cpp closedloop/time_grid.cpp
  closedloop/closed_loop.cpp
  closedloop/run_output.cpp closedloop/simulate.cpp
  DEPS ffr_artifacts ffr_qp ffr_sim ffr_model ffr_dense)
ffr_library(ffr_study SOURCES study/study.cpp study/backend.cpp DEPS ffr_closedloop Threads::Threads)
add_library(ffr_runtime INTERFACE)
target_link_libraries(ffr_runtime INTERFACE ffr_io ffr_dense ffr_model ffr_sim ffr_artifacts ffr_qp
  ffr_closedloop ffr_study)
# Grid-code checks of a region's frequency deviation (UFLS, over-frequency, windowed RoCoF,
# recovery into the band; docs/outputs.md "Grid-code checks"). Standard library only.
ffr_library(ffr_assess SOURCES assess/checks.cpp)
target_link_libraries(ffr_runtime INTERFACE ffr_assess)

# --- design --------------------------------------------------------------------------------
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
ffr_library(ffr_lti SOURCES lti/state_space.cpp lti/slicot.cpp lti/riccati.cpp
  DEPS ffr_io ffr_dense Eigen3::Eigen SLICOT::SLICOT)
ffr_library(ffr_primary SOURCES primary/primary_cost.cpp primary/local_solver.cpp
  primary/nlopt_solver.cpp primary/ipopt_solver.cpp primary/primary_design.cpp primary/primary_io.cpp
  primary/interconnected.cpp
  DEPS ffr_artifacts ffr_dense ffr_model PkgConfig::NLOPT PkgConfig::IPOPT Threads::Threads)
ffr_library(ffr_qp_ipopt SOURCES qp/ipopt_qp.cpp DEPS ffr_qp PkgConfig::IPOPT)
ffr_library(ffr_observer SOURCES observer/kalman_bucy.cpp observer/area_observers.cpp DEPS ffr_lti)
ffr_library(ffr_reduce SOURCES reduce/reduction.cpp reduce/reduction_io.cpp
  DEPS ffr_artifacts ffr_lti ffr_model)
ffr_library(ffr_mpc SOURCES mpc/prediction.cpp mpc/condense.cpp mpc/lifted_qp.cpp
  mpc/terminal.cpp mpc/controller_design.cpp mpc/certificate.cpp mpc/analysis.cpp
  DEPS ffr_artifacts ffr_observer ffr_qp_ipopt ffr_dense ffr_closedloop)
add_library(ffr_design INTERFACE)
target_link_libraries(ffr_design INTERFACE ffr_lti ffr_primary ffr_qp_ipopt ffr_observer ffr_reduce
  ffr_mpc)

add_library(ffr_lib INTERFACE)
target_link_libraries(ffr_lib INTERFACE ffr_runtime ffr_design)
# ffr assess (docs/assess.md): contingency set x controller variants in closed loop, judged by
# the grid-code checks (ffr_assess) and the operating limits; the report. The design tool only.
ffr_library(ffr_assessment SOURCES assess/assessment.cpp assess/assessment_folder.cpp
  DEPS ffr_assess ffr_closedloop ffr_study Threads::Threads)
target_link_libraries(ffr_lib INTERFACE ffr_assessment)

# ffr export (docs/matlab.md): artifacts and run folders as one MATLAB file (libmatio, found by
# its pkg-config module matio). Design-time tooling: not in ffr_runtime, so ffr-run does not link
# it (runner.links-runtime-only).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
ffr_library(ffr_export SOURCES export/mat_export.cpp DEPS ffr_mpc ffr_artifacts PkgConfig::MATIO)
target_link_libraries(ffr_lib INTERFACE ffr_export)
