// ffr design-primary GRID -o primary.json: the multistart per-region primary design.
#include <chrono>
#include <cmath>
#include <map>
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/json_writer.hpp"
#include "io/interrupt.hpp"
#include "io/output_guard.hpp"
#include "io/provenance.hpp"
#include "model/grid.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "validators.hpp"

namespace ffr::tools {
namespace {

struct DesignPrimaryOptions {
  std::string grid, output, settings, solver, responses;
  int starts = 0, threads = 0;
  long long seed = -1;
  double ufls_margin = -1.0;
  bool quiet = false, verbose = false;
};

// Per region: the starts finished so far, the best feasible one, the evaluations and time spent.
struct RegionTally {
  int done = 0, evaluations = 0, feasible = 0;
  double best_cost = HUGE_VAL, best_nadir = 0.0, time_s = 0.0;
};

void run(const DesignPrimaryOptions& o) {
  io::check_output_file("-o", o.output, {o.grid, o.settings});
  if (!o.responses.empty()) {
    io::check_output_file("--responses", o.responses, {o.grid, o.settings});
    if (io::same_file(o.output, o.responses) || o.output == o.responses)
      throw InputError("--responses " + o.responses + ": is the -o file too; expected two different files");
  }
  io::set_interrupt_outputs(o.responses.empty() ? o.output.c_str()
                                                 : (o.output + " and " + o.responses).c_str());
  primary::DesignSettings s;
  if (!o.settings.empty()) primary::load_design_settings(o.settings, s);
  if (o.starts > 0) s.starts = o.starts;
  if (o.seed >= 0) s.seed = static_cast<std::uint64_t>(o.seed);
  if (o.threads > 0) s.threads = o.threads;
  if (!o.solver.empty())
    s.backend = o.solver == "ipopt" ? primary::Backend::kIpopt : primary::Backend::kNlopt;
  if (o.ufls_margin >= 0.0) {
    s.nadir_constraint = true;
    s.nadir_margin_hz = o.ufls_margin;
  }
  const model::Grid grid = model::load_grid(o.grid);
  const auto t0 = std::chrono::steady_clock::now();
  primary::StartProgress progress;
  std::map<std::string, RegionTally> tally;  // guarded by design_primary's progress lock
  if (!o.quiet) {
    const bool verbose = o.verbose;
    progress = [verbose, &tally](const std::string& region, int index, int n,
                                 const primary::StartRecord& r) {
      if (verbose) {
        std::fprintf(
            stderr,
            "design-primary: %-10s start %2d/%d  cost %.6e  nadir %+.4f Hz  %s, %d evals, %.0f ms\n",
            region.c_str(), index + 1, n, r.cost, r.nadir_hz, r.status.c_str(), r.evaluations,
            1e3 * r.time_s);
      }
      RegionTally& t = tally[region];
      ++t.done;
      t.evaluations += r.evaluations;
      t.time_s += r.time_s;
      if (r.feasible) {
        ++t.feasible;
        if (r.cost < t.best_cost) {
          t.best_cost = r.cost;
          t.best_nadir = r.nadir_hz;
        }
      }
      if (t.done == n) {
        std::fprintf(stderr,
                     "design-primary: %-10s %d starts (%d feasible), best cost %.6e, nadir "
                     "%+.4f Hz, %d evals, %.0f ms\n",
                     region.c_str(), n, t.feasible, t.best_cost, t.best_nadir, t.evaluations,
                     1e3 * t.time_s);
      }
    };
  }
  const primary::PrimaryDesign d = primary::design_primary(grid, s, progress);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string responses =
      o.responses.empty() ? ""
                          : io::checked_table_text(o.responses, [&] { return primary::isolated_responses_csv(grid, d); });
  primary::PrimaryArtifact artifact = primary::to_artifact(d);
  artifact.file = o.output;  // the grid's path is recorded relative to the artifact's folder
  if (artifact.record && artifact.record->contains("source")) {  // and so is the settings file's
    io::Json record = *artifact.record;
    io::Json& settings = record["source"]["settings_file"];
    if (settings.is_string()) settings = io::record_path(settings.get<std::string>(), o.output);
    artifact.record = std::make_shared<const io::Json>(std::move(record));
  }
  const std::string text = io::checked_json_text(o.output, primary::to_json(artifact), 1);
  {
    const io::InterruptDeferral hold;  // the responses and primary.json land together
    if (!o.responses.empty()) io::write_file_atomic(o.responses, responses);
    io::write_file_atomic(o.output, text);
  }
  if (!o.quiet) {
    std::printf("Grid %s: primary design, %d starts per region, %s%s, %.2f s\n", grid.name.c_str(),
                s.starts, s.backend == primary::Backend::kNlopt ? "NLopt SLSQP" : "Ipopt",
                !s.nadir_constraint ? ""
                : s.nadir_model == primary::NadirModel::kInterconnected
                    ? (s.nadir_event == primary::NadirEvent::kDesignStep
                           ? ", interconnected nadirs (each region's design step) >= UFLS + margin"
                           : ", interconnected nadirs (each region's dimensioning incident) >= "
                             "UFLS + margin")
                : s.nadir_event == primary::NadirEvent::kDesignStep
                    ? ", isolated design-step nadir >= UFLS + margin"
                    : ", isolated dimensioning-incident nadir >= UFLS + margin",
                wall);
    std::fputs(primary::format_primary_table(d).c_str(), stdout);
    std::printf("wrote %s\n", o.output.c_str());
  }
}

}  // namespace

void register_design_primary(CLI::App& app) {
  auto opts = std::make_shared<DesignPrimaryOptions>();
  CLI::App* sub = app.add_subcommand(
      "design-primary",
      "Optimise the droop/VSM primary controller of every region (region isolated, multistart "
      "NLopt or Ipopt) and print the optimum beside the reference (paper Table III).");
  sub->add_option("GRID", opts->grid, "grid description (ffr.grid/1 JSON)")->required();
  sub->add_option("-o,--output", opts->output, "primary design to write (ffr.primary/1 JSON)")
      ->required();
  sub->add_option("--settings", opts->settings, "design settings (ffr.primary-design/1 JSON)");
  sub->add_option("--starts", opts->starts, "random starts per region (default 20)")
      ->check(CLI::Range(1, 100000));
  sub->add_option("--seed", opts->seed, "seed of the random starts (default 1)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--solver", opts->solver, "local solver: nlopt (SLSQP, default) or ipopt")
      ->check(CLI::IsMember({"nlopt", "ipopt"}));
  sub->add_option("--threads", opts->threads, "worker threads (default 2; ipopt runs on one)")
      ->check(CLI::Range(1, 256));
  sub->add_option("--ufls-margin", opts->ufls_margin,
                  "constrain the isolated nadir (for the settings' nadir_constraint.event, default each "
                  "region's dimensioning incident) to >= UFLS + this margin (Hz)")
      ->check(nonnegative_finite());
  sub->add_option("--responses", opts->responses,
                  "also write the isolated responses with and without IBR support (CSV, Fig. 5)");
  sub->add_flag("-q,--quiet", opts->quiet, "no progress and no table");
  sub->add_flag("-v,--verbose", opts->verbose,
                "one progress line per start (default: one per region)");
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
