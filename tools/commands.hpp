#pragma once
// Each subcommand lives in its own file and registers itself on the app. Subcommand callbacks
// throw ffr::InputError (exit 2) or ffr::NumericalError (exit 1); ffr_main.cpp maps them.
#include <CLI/CLI.hpp>

namespace ffr::tools {

void register_build_model(CLI::App& app);
void register_make_grid(CLI::App& app);
void register_design_controller(CLI::App& app);
void register_design_primary(CLI::App& app);
void register_reduce_model(CLI::App& app);
void register_simulate(CLI::App& app);
void register_study(CLI::App& app);

/// The exit code of a command that succeeded but reports a state (ffr study status): 0 unless set.
int& exit_status();

}  // namespace ffr::tools
