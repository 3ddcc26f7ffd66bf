#pragma once
// The part of main() that ffr and ffr-run share: parse, run the callbacks, and map exceptions to
// exit codes (0 ok, 1 numerical/runtime failure, 2 bad usage or bad input; 130/143 on
// SIGINT/SIGTERM are the interrupt handlers'). Errors are one line on stderr.
#include <CLI/CLI.hpp>

namespace ffr::tools {

int run_cli(CLI::App& app, int argc, char** argv);

/// The exit code of a command that succeeded but reports a state (ffr study status): 0 unless set.
int& exit_status();

}  // namespace ffr::tools
