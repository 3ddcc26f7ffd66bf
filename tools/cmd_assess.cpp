// ffr assess [ASSESSMENT] -o OUTDIR: a grid-code assessment of the frozen designs (docs/assess.md):
// every contingency x controller variant in closed loop, each run judged against the grid code
// and the operating limits; writes assessment.json, assessment.md and assessment.svg.
#include <cstdio>
#include <memory>
#include <thread>

#include "assess/assessment.hpp"
#include "commands.hpp"
#include "io/interrupt.hpp"
#include "io/json_writer.hpp"
#include "io/output_guard.hpp"

namespace ffr::tools {
namespace {

struct AssessOptions {
  std::string file, out, variants;
  assess::Overrides flags;
  bool require_pass = false, quiet = false;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!s.empty()) out.push_back(cur);
  return out;
}

void assess_cmd(AssessOptions& o) {
  io::set_interrupt_outputs(o.out.c_str());
  o.flags.variants = split(o.variants);
  const assess::Assessment a = assess::load_assessment(o.file, o.flags);
  // The folder is checked and locked before the work (a second run into it fails at once).
  io::RunFolder folder("-o", o.out, {"assessment.json", "assessment.md", "assessment.svg"});
  std::vector<std::string> inputs{a.grid_path, a.primary_path};
  if (!a.controller_path.empty()) inputs.push_back(a.controller_path);
  if (!o.file.empty()) inputs.push_back(o.file);
  for (const auto& c : a.contingencies) {
    if (c.from_file) inputs.push_back(c.scenario_path);
    if (!c.controller_path.empty()) inputs.push_back(c.controller_path);
  }
  folder.check_inputs(inputs);
  unsigned hw = std::thread::hardware_concurrency();
  const int threads = a.threads > 0 ? a.threads : (hw == 0 ? 1 : static_cast<int>(hw));
  const auto runs = assess::run_assessment(a, threads, !o.quiet);
  const std::string json = io::checked_json_text(o.out + "/assessment.json", assess::report_json(a, runs), 1);
  folder.commit({{"assessment.json", json},
                 {"assessment.md", assess::report_markdown(a, runs)},
                 {"assessment.svg", assess::report_svg(a, runs)}});
  if (!o.quiet) {
    std::fputs(assess::verdict_table(a, runs).c_str(), stdout);
    std::printf("wrote %s/assessment.json, %s/assessment.md, %s/assessment.svg\n", o.out.c_str(), o.out.c_str(),
                o.out.c_str());
  }
  if (o.require_pass && !assess::required_passed(a, runs)) exit_status() = 1;
}

}  // namespace

void register_assess(CLI::App& app) {
  auto o = std::make_shared<AssessOptions>();
  CLI::App* sub = app.add_subcommand(
      "assess",
      "Grid-code assessment of the frozen designs: each region's dimensioning incident alone and the "
      "listed scenarios, in closed loop for each variant (full = primary + MPC, primary-only, pi-agc); "
      "every run judged (UFLS, over-frequency, RoCoF, recovery, headroom, slew, scheduled power, "
      "tie-lines, QP solves). Writes assessment.json, assessment.md and assessment.svg into OUTDIR. "
      "Exit 0 when the assessment ran, whatever the verdict (with --require-pass: 1 when a required "
      "variant fails a check).");
  sub->add_option("ASSESSMENT", o->file, "assessment (ffr.assessment/1 JSON); optional with --grid and --primary");
  sub->add_option("-o,--output", o->out, "output folder (replaced as a whole)")->required();
  sub->add_option("--grid", o->flags.grid, "grid (ffr.grid/1), overrides the file's");
  sub->add_option("--primary", o->flags.primary, "primary design (ffr.primary/1), overrides the file's");
  sub->add_option("--controller", o->flags.controller, "controller (ffr.controller/1), overrides the file's");
  sub->add_option("--scenario", o->flags.scenarios, "a scenario file to add to the contingencies (repeatable)");
  sub->add_option("--variants", o->variants, "comma-separated: full, primary-only, pi-agc (overrides the file's)");
  sub->add_flag("--no-incidents", o->flags.no_incidents, "leave out the dimensioning incidents");
  sub->add_option("--duration", o->flags.duration_s, "run length (s) instead of the rule (at least the last incident + recovery time)")
      ->check(CLI::Range(1e-3, 86400.0));
  sub->add_option("-j,--threads", o->flags.threads, "worker threads (default: the file's, or the machine's cores)")
      ->check(CLI::Range(1, 1024));
  sub->add_flag("--require-pass", o->require_pass, "exit 1 when a run of a required variant fails a check");
  sub->add_flag("-q,--quiet", o->quiet, "no progress and no table");
  sub->callback([o] { assess_cmd(*o); });
}

}  // namespace ffr::tools
