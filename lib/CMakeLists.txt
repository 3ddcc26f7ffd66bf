# One library target per area; ffr_lib is the umbrella. The runtime areas (io, grid,
# model, sim) link no design-time optimiser or SLICOT, so a runner can be deployed alone.
function(ffr_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/lib ${CMAKE_BINARY_DIR}/generated)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ffr_warnings)
endfunction()

ffr_library(ffr_io SOURCES io/errors.cpp io/json_reader.cpp io/json_matrix.cpp io/atomic_write.cpp io/interrupt.cpp io/hash.cpp io/csv.cpp io/json_writer.cpp
  DEPS nlohmann_json::nlohmann_json Eigen3::Eigen)
ffr_library(ffr_model SOURCES model/turbine_model.cpp model/steam_reheat.cpp model/gas_rowen.cpp model/hydro.cpp
  model/grid.cpp model/grid_loader.cpp model/model_builder.cpp model/model_io.cpp
  DEPS ffr_io)
ffr_library(ffr_sim SOURCES sim/cvode_integrator.cpp sim/scenario.cpp sim/open_loop.cpp sim/metrics.cpp sim/sim_output.cpp
  DEPS ffr_model SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
       SUNDIALS::sunlinsoldense_shared)

find_package(PkgConfig REQUIRED)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

# Design-time areas (link SLICOT): LTI numerics and model reduction.
ffr_library(ffr_lti SOURCES lti/state_space.cpp lti/slicot.cpp lti/riccati.cpp DEPS ffr_io Eigen3::Eigen SLICOT::SLICOT)
ffr_library(ffr_primary SOURCES primary/primary_controller.cpp primary/primary_cost.cpp
  primary/local_solver.cpp primary/nlopt_solver.cpp primary/ipopt_solver.cpp
  primary/primary_design.cpp primary/primary_io.cpp
  DEPS ffr_model PkgConfig::NLOPT PkgConfig::IPOPT Threads::Threads)
# The QP solvers the closed-loop MPC calls: the active-set one is Eigen only; Ipopt is the
# reference.
ffr_library(ffr_qp SOURCES qp/qp.cpp qp/goldfarb_idnani.cpp qp/ipopt_qp.cpp
  DEPS ffr_io Eigen3::Eigen PkgConfig::IPOPT)
ffr_library(ffr_mpc SOURCES mpc/artifacts.cpp mpc/prediction.cpp mpc/condensed_qp.cpp mpc/lifted_qp.cpp mpc/mpc_settings.cpp mpc/controller.cpp DEPS ffr_primary ffr_qp ffr_observer)
ffr_library(ffr_closedloop SOURCES closedloop/closed_loop.cpp closedloop/run_output.cpp DEPS ffr_mpc ffr_sim ffr_model)
ffr_library(ffr_study SOURCES study/study.cpp study/backend.cpp DEPS ffr_closedloop)
ffr_library(ffr_observer SOURCES observer/kalman_bucy.cpp DEPS ffr_lti)
ffr_library(ffr_reduce SOURCES reduce/reduction.cpp reduce/reduction_io.cpp DEPS ffr_lti ffr_model)

add_library(ffr_lib INTERFACE)
target_link_libraries(ffr_lib INTERFACE ffr_io ffr_model ffr_sim ffr_lti ffr_reduce ffr_primary ffr_observer ffr_qp ffr_mpc ffr_closedloop ffr_study)
