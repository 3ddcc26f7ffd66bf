// ffr reduce-model GRID -o reduced.json: per-region minimal realisation and balanced truncation,
// assembled with the tie-lines (paper Sec. IV-C).
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/json_writer.hpp"
#include "io/interrupt.hpp"
#include "io/output_guard.hpp"
#include "model/grid.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"
#include "validators.hpp"

namespace ffr::tools {
namespace {

struct ReduceModelOptions {
  std::string grid, output, settings, responses_dir;
  int order = 0;
  double energy = 0.0, hinf_bound = 0.0, minreal_tolerance = 0.0;
  bool quiet = false;
};

void run(const ReduceModelOptions& o) {
  io::check_output_file("-o", o.output, {o.grid, o.settings});
  if (!o.responses_dir.empty()) io::check_output_folder("--responses", o.responses_dir);
  io::set_interrupt_outputs(o.responses_dir.empty() ? o.output.c_str()
                                                     : (o.output + " and " + o.responses_dir).c_str());
  reduce::ReductionOptions options;
  if (!o.settings.empty()) reduce::load_reduction_settings(o.settings, options);
  if (o.order > 0) {
    options.rule = reduce::OrderRule::kFixed;
    options.order = o.order;
  }
  if (o.energy > 0.0) {
    options.rule = reduce::OrderRule::kEnergy;
    options.energy = o.energy;
  }
  if (o.hinf_bound > 0.0) {
    options.rule = reduce::OrderRule::kHinfBound;
    options.hinf_bound = o.hinf_bound;
  }
  if (o.minreal_tolerance > 0.0) options.minimal.tolerance = o.minreal_tolerance;
  const model::Grid grid = model::load_grid(o.grid);
  const reduce::ReducedModel rm = reduce::reduce_model(grid, options);
  std::vector<std::pair<std::string, std::string>> responses;
  if (!o.responses_dir.empty()) {
    for (const auto& r : rm.regions) {
      const std::string path = o.responses_dir + "/step_" + r.name + ".csv";
      responses.emplace_back(path, io::checked_table_text(path, [&] {
                               return reduce::step_responses_csv(r, options, grid.f0_hz);
                             }));
    }
  }
  reduce::ReducedArtifact artifact = reduce::to_artifact(rm);
  artifact.file = o.output;  // the grid's path is recorded relative to the artifact's folder
  const std::string text = io::checked_json_text(o.output, reduce::to_json(artifact), 1);
  {
    const io::InterruptDeferral hold;  // the responses and reduced.json land together
    if (!o.responses_dir.empty()) io::ensure_directory(o.responses_dir);
    for (const auto& [path, csv] : responses) io::write_file_atomic(path, csv);
    io::write_file_atomic(o.output, text);
  }
  if (!o.quiet) {
    std::printf("Grid %s: per-region minimal realisation (tolerance %g) and balanced truncation\n",
                grid.name.c_str(), options.minimal.tolerance);
    std::fputs(reduce::format_reduction_table(rm).c_str(), stdout);
    std::printf("wrote %s\n", o.output.c_str());
  }
}

}  // namespace

void register_reduce_model(CLI::App& app) {
  auto opts = std::make_shared<ReduceModelOptions>();
  CLI::App* sub = app.add_subcommand(
      "reduce-model",
      "Reduce every region's single-area model (minimal realisation, then balanced truncation) and "
      "assemble the reduced model with the tie-lines; print the per-region table.");
  sub->add_option("GRID", opts->grid, "grid description (ffr.grid/1 JSON)")->required();
  sub->add_option("-o,--output", opts->output, "reduced model to write (ffr.reduced/1 JSON)")
      ->required();
  sub->add_option("--settings", opts->settings, "reduction settings (ffr.reduction/1 JSON)");
  auto* order =
      sub->add_option("--order", opts->order, "fixed order r_i in every region (default 3)")
          ->check(CLI::Range(1, 100000));
  auto* energy =
      sub->add_option("--energy", opts->energy, "smallest r_i with rho(r) >= E, E in (0, 1]")
          ->check(positive_finite() & CLI::Range(1e-12, 1.0));
  auto* bound = sub->add_option("--hinf-bound", opts->hinf_bound,
                                "smallest r_i with 2 sum of neglected HSVs <= X (pu/pu)")
                    ->check(positive_finite());
  order->excludes(energy)->excludes(bound);
  energy->excludes(bound);
  sub->add_option("--minreal-tol", opts->minreal_tolerance,
                  "minimal-realisation rank tolerance (default 1e-8)")
      ->check(positive_finite() & CLI::Range(1e-300, 0.999));
  sub->add_option("--responses", opts->responses_dir,
                  "also write each region's step responses (full and r = 1..n_min) as CSV here");
  sub->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
