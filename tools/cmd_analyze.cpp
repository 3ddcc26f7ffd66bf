// ffr analyze --grid G --primary P --reduced R [--controller C] [--variations] -o analysis.json:
// the primary loops' margins, the closed-loop eigenvalues, the sampled-data certificate (and its
// worst case over plant variations) and the frequency responses of the full and the reduced
// model (docs/analyze.md).
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/interrupt.hpp"
#include "io/json_writer.hpp"
#include "io/output_guard.hpp"
#include "model/grid.hpp"
#include "mpc/analysis.hpp"
#include "primary/primary_artifact.hpp"
#include "reduce/reduced_artifact.hpp"

namespace ffr::tools {
namespace {

struct AnalyzeOptions {
  std::string grid, primary, reduced, controller, output;
  mpc::AnalysisSettings settings;
  std::vector<double> damping{0.6, 0.7, 0.8, 0.9, 1.0}, inertia{0.8, 0.9, 1.0, 1.1, 1.2};
  bool quiet = false;
  bool accept_edited = false;
};

void check_grid_hash(const std::string& file, const std::string& got, const std::string& grid,
                     const std::string& hash, const std::string& rerun) {
  if (got != hash)
    throw InputError(file + ": /source/grid_hash_sha256: got \"" + got + "\"; expected \"" +
                     hash + "\", the hash of " + grid + " (stale or made for another grid: " +
                     rerun + ")");
}

void run_analyze(const AnalyzeOptions& o) {
  io::check_output_file("-o", o.output, {o.grid, o.primary, o.reduced, o.controller});
  io::set_interrupt_outputs(o.output.c_str());
  const mpc::AnalysisSettings& s = o.settings;
  if (!(s.w_max_rad_s > s.w_min_rad_s))
    throw InputError("--w-max " + std::to_string(s.w_max_rad_s) + ": expected a frequency above "
                     "--w-min " + std::to_string(s.w_min_rad_s) + " rad/s");
  if (s.variations && o.controller.empty())
    throw InputError("--variations: the certificate's sweep needs the controller; expected "
                     "--controller controller.json too");
  io::ReadOptions read;
  read.accept_edited = o.accept_edited;
  const model::Grid grid = model::load_grid(o.grid);
  const std::string hash = io::file_hash(o.grid);
  const reduce::ReducedArtifact reduced = reduce::read_reduced(o.reduced, read);
  const primary::PrimaryArtifact primary = primary::read_primary(o.primary, read);
  check_grid_hash(o.reduced, reduced.grid_hash, o.grid, hash, "re-run ffr reduce-model " + o.grid);
  check_grid_hash(o.primary, primary.grid_hash, o.grid, hash, "re-run ffr design-primary " + o.grid);
  std::optional<mpc::Controller> controller;
  if (!o.controller.empty()) {
    controller = mpc::read_controller(o.controller, read);
    check_grid_hash(o.controller, controller->grid_hash, o.grid, hash,
                    "re-run reduce-model, design-primary and design-controller");
    if (controller->reduced.hash != reduced.hash)
      throw InputError(o.controller + ": /source/reduced/hash_sha256: got \"" +
                       controller->reduced.hash + "\"; expected \"" + reduced.hash +
                       "\", the hash of " + o.reduced + " (give the reduced model the controller "
                       "was designed on, or re-run design-controller with it)");
    if (controller->settings.primary_in_prediction && controller->primary.hash != primary.hash)
      throw InputError(o.controller + ": /source/primary/hash_sha256: got \"" +
                       controller->primary.hash + "\"; expected \"" + primary.hash +
                       "\", the hash of " + o.primary + " (give the primary design the "
                       "controller was designed with, or re-run design-controller with it)");
  }
  for (const auto& [file, edited] : {std::pair{reduced.file, reduced.edited},
                                      std::pair{primary.file, primary.edited},
                                      std::pair{o.controller, controller && controller->edited}})
    if (edited)
      std::fprintf(stderr, "warning: %s was edited after ffr wrote it; used as it is "
                           "(--accept-edited)\n", file.c_str());
  mpc::AnalysisSettings settings = s;
  settings.variation.damping_pu = o.damping;
  settings.variation.inertia_scale = o.inertia;
  const mpc::Analysis a =
      mpc::analyze(grid, primary, reduced, controller ? &*controller : nullptr, settings);
  io::Json doc{{"schema", "ffr.analysis/1"}, {"grid_name", grid.name}};
  io::Json source{{"grid", {{"file", io::record_path(o.grid, o.output)}, {"hash_sha256", hash}}},
                  {"primary", {{"file", io::record_path(o.primary, o.output)}, {"hash_sha256", primary.hash}}},
                  {"reduced", {{"file", io::record_path(o.reduced, o.output)}, {"hash_sha256", reduced.hash}}}};
  if (controller)
    source["controller"] = {{"file", io::record_path(o.controller, o.output)},
                            {"hash_sha256", controller->hash}};
  doc["source"] = source;
  doc.update(mpc::analysis_to_json(a, settings));
  io::write_json_atomic(o.output, doc);
  if (!o.quiet) {
    std::printf("Analysis of the design for grid %s (%s, %s, %s%s%s)\n", grid.name.c_str(),
                o.grid.c_str(), o.primary.c_str(), o.reduced.c_str(),
                controller ? ", " : "", o.controller.c_str());
    std::fputs(mpc::format_analysis(a).c_str(), stdout);
    if (!controller) std::puts("Closed-loop certificate skipped: no --controller");
    std::printf("wrote %s\n", o.output.c_str());
  }
}

}  // namespace

void register_analyze(CLI::App& app) {
  auto opts = std::make_shared<AnalyzeOptions>();
  CLI::App* sub = app.add_subcommand(
      "analyze",
      "Analyse a design: per region the primary loop's gain and phase margins, the closed-loop "
      "eigenvalues with primary control, the sampled-data certificate of the whole loop (and its "
      "worst case over plant variations) and the frequency responses of the full and the reduced "
      "model; writes ffr.analysis/1 JSON (docs/analyze.md).");
  sub->add_option("--grid", opts->grid, "the grid (ffr.grid/1): the full plant")->required();
  sub->add_option("--primary", opts->primary, "primary design (ffr.primary/1 JSON)")->required();
  sub->add_option("--reduced", opts->reduced, "reduced model (ffr.reduced/1 JSON)")->required();
  sub->add_option("--controller", opts->controller,
                  "controller (ffr.controller/1 JSON): the sampled-data certificate");
  sub->add_option("-o,--output", opts->output, "analysis to write (ffr.analysis/1 JSON)")->required();
  sub->add_flag("--variations", opts->settings.variations,
                "certify the closed loop on every plant variation (--damping x --inertia-scale) "
                "and report the worst case");
  sub->add_option("--damping", opts->damping,
                  "the variations' damping D_i of every region, pu (default 0.6,0.7,0.8,0.9,1.0)")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 100.0));
  sub->add_option("--inertia-scale", opts->inertia,
                  "the variations' factors on every unit's inertia (default 0.8,0.9,1.0,1.1,1.2)")
      ->delimiter(',')
      ->check(CLI::Range(0.01, 10.0));
  sub->add_option("--w-min", opts->settings.w_min_rad_s, "lowest frequency, rad/s (default 1e-3)")
      ->check(CLI::Range(1e-9, 1e9));
  sub->add_option("--w-max", opts->settings.w_max_rad_s, "highest frequency, rad/s (default 1e2)")
      ->check(CLI::Range(1e-9, 1e9));
  sub->add_option("--points-per-decade", opts->settings.points_per_decade,
                  "frequency grid density (default 100)")
      ->check(CLI::Range(10, 10000));
  sub->add_flag("--accept-edited", opts->accept_edited,
                "use artifacts whose content no longer matches their recorded payload hash");
  sub->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  sub->callback([opts] { run_analyze(*opts); });
}

}  // namespace ffr::tools
