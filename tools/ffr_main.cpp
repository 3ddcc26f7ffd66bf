// ffr: fast frequency regulation design toolchain. Argument parsing and I/O only; the logic is
// in lib/. Exit codes: 0 ok, 1 numerical/runtime failure, 2 bad usage or bad input, 130/143
// interrupted by SIGINT/SIGTERM.
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "ffr/version.hpp"
#include "io/errors.hpp"
#include "io/interrupt.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "ffr: design, freeze and test two-layer fast frequency regulation (droop/VSM primary,\n"
      "MPC secondary) for multi-area grids with inverter-based resources.\n"
      "Pipeline: build-model | design-primary | reduce-model | design-controller | simulate;\n"
      "studies (sweeps, Monte Carlo) with `ffr study`, synthetic grids with `ffr make-grid`.",
      "ffr"};
  // SIGINT/SIGTERM: exit 130/143 with one line, the previous outputs as they were (docs/hardening.md).
  ffr::io::install_interrupt_handlers();
  app.set_version_flag("--version", std::string("ffr ") + ffr::kVersion);
  app.require_subcommand(1);
  ffr::tools::register_build_model(app);
  ffr::tools::register_make_grid(app);
  ffr::tools::register_design_primary(app);
  ffr::tools::register_design_controller(app);
  ffr::tools::register_reduce_model(app);
  ffr::tools::register_simulate(app);
  ffr::tools::register_study(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "error: %s\nRun with --help for usage.\n", e.what());
    return 2;
  } catch (const ffr::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const ffr::RuntimeError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const ffr::NumericalError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: internal: %s\n", e.what());
    return 1;
  }
  return ffr::tools::exit_status();
}

int& ffr::tools::exit_status() {
  static int code = 0;
  return code;
}
