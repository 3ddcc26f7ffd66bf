#pragma once
// Each subcommand lives in its own file and registers itself on the app. Subcommand callbacks
// throw ffr::InputError (exit 2) or ffr::NumericalError (exit 1); ffr_main.cpp maps them.
#include <CLI/CLI.hpp>

#include "cli_main.hpp"

namespace ffr::tools {

void register_build_model(CLI::App& app);
void register_make_grid(CLI::App& app);
void register_design_controller(CLI::App& app);
void register_design_primary(CLI::App& app);
void register_reduce_model(CLI::App& app);
void register_simulate(CLI::App& app);
void register_study(CLI::App& app);
void register_assess(CLI::App& app);
void register_plot(CLI::App& app);
void register_analyze(CLI::App& app);
void register_export(CLI::App& app);

/// The machine's hardware threads (1 if unknown): the default worker count.
int machine_threads();
/// The absolute path of the running ffr (/proc/self/exe): what Slurm array tasks run.
std::string self_executable();

}  // namespace ffr::tools
