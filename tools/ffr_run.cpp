// ffr-run SCENARIO -o OUTDIR: the separate closed-loop runner. It loads the frozen artifacts a
// scenario names (grid, primary.json, controller.json) and runs them against the full-order
// plant, exactly as `ffr simulate` does (both call closedloop::simulate). It is built from the
// runtime libraries only (Eigen, nlohmann-json, SUNDIALS): no NLopt, Ipopt or SLICOT, so it can
// be deployed without the design toolchain (CTest: runner.links-runtime-only).
#include <cstdio>
#include <string>

#include "cli_main.hpp"
#include "closedloop/simulate.hpp"
#include "simulate_options.hpp"
#include "ffr/version.hpp"
#include "io/interrupt.hpp"
#include "io/memory.hpp"

int main(int argc, char** argv) {
  ffr::io::use_huge_page_heap();  // before any allocation of the run (io/memory.hpp)
  CLI::App app{
      "ffr-run: run an ffr.scenario/1 file against the full-order plant with its frozen\n"
      "artifacts (open loop, or closed loop with primary, observer and MPC or PI-AGC); write\n"
      "timeseries.csv, metrics.json and, with an MPC, mpc_log.csv into OUTDIR. The same\n"
      "outputs as `ffr simulate`; the QP backend is the active-set one (goldfarb-idnani).",
      "ffr-run"};
  ffr::io::install_interrupt_handlers();
  app.set_version_flag("--version", std::string("ffr-run ") + ffr::kVersion);
  ffr::closedloop::SimulateOptions options;
  bool quiet = false;
  ffr::tools::add_simulate_options(app, options, quiet);
  app.callback([&] {
    ffr::io::set_interrupt_outputs(options.output_dir.c_str());
    options.progress = !quiet;
    const std::string report = ffr::closedloop::simulate(options);
    if (!quiet) std::fputs(report.c_str(), stdout);
  });
  return ffr::tools::run_cli(app, argc, argv);
}
