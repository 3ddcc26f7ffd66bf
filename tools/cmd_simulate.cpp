// ffr simulate SCENARIO -o OUTDIR: runs a scenario against the full-order plant, open or closed
// loop (closedloop::simulate, the same function ffr-run calls).
#include <cstdio>
#include <memory>

#include "closedloop/simulate.hpp"
#include "commands.hpp"
#include "simulate_options.hpp"
#include "io/interrupt.hpp"

namespace ffr::tools {

void register_simulate(CLI::App& app) {
  auto opts = std::make_shared<closedloop::SimulateOptions>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Run an ffr.scenario/1 file against the full-order plant: open loop (CVODE), or with a "
      "control block in closed loop (primary, observer, MPC or PI-AGC); write timeseries.csv, "
      "metrics.json and, with an MPC, mpc_log.csv into OUTDIR.");
  add_simulate_options(*sub, *opts, *quiet);
  sub->callback([opts, quiet] {
    io::set_interrupt_outputs(opts->output_dir.c_str());
    opts->progress = !*quiet;
    const std::string report = closedloop::simulate(*opts);
    if (!*quiet) std::fputs(report.c_str(), stdout);
  });
}

}  // namespace ffr::tools
