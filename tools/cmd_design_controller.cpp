// ffr design-controller --reduced R --primary P --mpc M -o controller.json: the observer, the
// prediction model and the condensed MPC QP, frozen into one artifact (paper Sec. IV-B, IV-C).
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/json_writer.hpp"
#include "io/interrupt.hpp"
#include "io/output_guard.hpp"
#include "mpc/controller_design.hpp"
#include "primary/primary_artifact.hpp"
#include "reduce/reduced_artifact.hpp"

namespace ffr::tools {
namespace {

struct DesignControllerOptions {
  std::string reduced, primary, mpc, output;
  bool quiet = false;
  bool no_reference = false;
  bool accept_edited = false;
};

void run(const DesignControllerOptions& o) {
  io::check_output_file("-o", o.output, {o.reduced, o.primary, o.mpc});
  io::set_interrupt_outputs(o.output.c_str());
  io::ReadOptions read;
  read.accept_edited = o.accept_edited;
  const reduce::ReducedArtifact reduced = reduce::read_reduced(o.reduced, read);
  const primary::PrimaryArtifact primary = primary::read_primary(o.primary, read);
  for (const io::Provenance* a : {static_cast<const io::Provenance*>(&reduced),
                                  static_cast<const io::Provenance*>(&primary)}) {
    if (a->edited)
      std::fprintf(stderr, "warning: %s was edited after ffr wrote it; used as it is "
                           "(--accept-edited; recorded in the controller's source)\n",
                   a->file.c_str());
  }
  mpc::check_same_grid(reduced, primary);
  const mpc::MpcConfig config = mpc::load_mpc_config(o.mpc, reduced.region_names);
  mpc::ControllerDesign design = mpc::design_controller(reduced, primary, config, !o.no_reference);
  design.controller.file = o.output;  // the inputs' paths are recorded relative to its folder
  io::write_json_atomic(o.output, mpc::to_json(design.controller));
  if (!o.quiet) {
    std::printf("Controller for grid %s (%s, %s, %s)\n", reduced.grid_name.c_str(),
                o.reduced.c_str(), o.primary.c_str(), o.mpc.c_str());
    std::fputs(mpc::format_controller_report(design).c_str(), stdout);
    std::printf("wrote %s\n", o.output.c_str());
  }
}

}  // namespace

void register_design_controller(CLI::App& app) {
  auto opts = std::make_shared<DesignControllerOptions>();
  CLI::App* sub = app.add_subcommand(
      "design-controller",
      "Design the Kalman-Bucy observer and the MPC on the reduced model and freeze them, with "
      "the condensed QP, into controller.json; print the observer poles, the detectability "
      "certificate, the QP size and a test solve with both QP backends.");
  sub->add_option("--reduced", opts->reduced, "reduced model (ffr.reduced/1 JSON)")->required();
  sub->add_option("--primary", opts->primary, "primary design (ffr.primary/1 JSON)")->required();
  sub->add_option("--mpc", opts->mpc, "MPC and observer settings (ffr.mpc/1 JSON)")->required();
  sub->add_option("-o,--output", opts->output, "controller to write (ffr.controller/1 JSON)")
      ->required();
  sub->add_flag("--no-reference-solve", opts->no_reference,
                "skip the test solve with the Ipopt reference (about 1 s on KSA)");
  sub->add_flag("--accept-edited", opts->accept_edited,
                "use a reduced.json or primary.json whose content no longer matches its recorded "
                "payload hash (edited by hand); the controller records that it was");
  sub->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
