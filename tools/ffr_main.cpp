// ffr: fast frequency regulation design toolchain. Argument parsing and I/O only; the logic is
// in lib/. Exit codes: 0 ok, 1 numerical/runtime failure, 2 bad usage or bad input, 130/143
// interrupted by SIGINT/SIGTERM.
#include "cli_main.hpp"
#include "commands.hpp"
#include "ffr/version.hpp"
#include "io/interrupt.hpp"
#include "io/memory.hpp"
#include "qp/ipopt_qp.hpp"

int main(int argc, char** argv) {
  ffr::io::use_huge_page_heap();  // before any allocation of the run (io/memory.hpp)
  CLI::App app{
      "ffr: design, freeze and test two-layer fast frequency regulation (droop/VSM primary,\n"
      "MPC secondary) for multi-area grids with inverter-based resources.\n"
      "Pipeline: build-model | design-primary | reduce-model | design-controller | simulate;\n"
      "studies (sweeps, Monte Carlo) with `ffr study`, synthetic grids with `ffr make-grid`.\n"
      "ffr-run runs scenarios alone, built from the runtime libraries only.",
      "ffr"};
  // SIGINT/SIGTERM: exit 130/143 with one line, the previous outputs as they were (docs/hardening.md).
  ffr::io::install_interrupt_handlers();
  // The design tool has every QP backend; ffr-run only the runtime's active-set one.
  ffr::qp::register_ipopt_qp_solver();
  app.set_version_flag("--version", std::string("ffr ") + ffr::kVersion);
  app.require_subcommand(1);
  ffr::tools::register_build_model(app);
  ffr::tools::register_make_grid(app);
  ffr::tools::register_design_primary(app);
  ffr::tools::register_design_controller(app);
  ffr::tools::register_reduce_model(app);
  ffr::tools::register_simulate(app);
  ffr::tools::register_study(app);
  ffr::tools::register_assess(app);
  ffr::tools::register_plot(app);
  ffr::tools::register_analyze(app);
  ffr::tools::register_export(app);
  return ffr::tools::run_cli(app, argc, argv);
}
