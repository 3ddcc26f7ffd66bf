// ffr assess [ASSESSMENT] -o OUTDIR: a grid-code assessment of the frozen designs (docs/assess.md):
// every contingency x controller variant in closed loop, each run judged against the grid code
// and the operating limits; writes assessment.json, assessment.md and assessment.svg.
#include <cstdio>
#include <memory>

#include "assess/assessment.hpp"
#include "assess/assessment_folder.hpp"
#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/interrupt.hpp"
#include "io/json_writer.hpp"
#include "io/output_guard.hpp"

namespace ffr::tools {
namespace {

struct AssessOptions {
  std::string file, out, variants;
  assess::Overrides flags;
  bool require_pass = false, quiet = false;
  // --backend slurm and the folder commands (docs/assess.md, "On a Slurm cluster")
  std::string backend, partition, time_limit, dir;
  int cpus_per_task = 1, shard_size = 1, shard = -1, threads = 0;
  bool dry_run = false;
  CLI::App* app = nullptr;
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

// The verdict table, the files written and --require-pass's exit status.
void finish(const AssessOptions& o, const assess::Assessment& a, const std::vector<assess::RunVerdict>& runs,
            const std::string& out) {
  if (!o.quiet) {
    std::fputs(assess::verdict_table(a, runs).c_str(), stdout);
    std::printf("wrote %s/assessment.json, %s/assessment.md, %s/assessment.svg\n", out.c_str(), out.c_str(),
                out.c_str());
  }
  if (o.require_pass && !assess::required_passed(a, runs)) exit_status() = 1;
}

void submit_slurm(AssessOptions& o) {
  io::check_output_folder("-o", o.out);
  io::set_interrupt_outputs(o.out.c_str());
  assess::FolderOptions f;
  f.shard_size = o.shard_size;
  f.slurm.partition = o.partition;
  f.slurm.time_limit = o.time_limit;
  f.slurm.cpus_per_task = o.cpus_per_task;
  f.slurm.ffr_executable = self_executable();
  f.dry_run = o.dry_run;
  f.quiet = o.quiet;
  const assess::AssessmentFolder folder = assess::submit_assessment(o.file, o.flags, o.out, f);
  if (o.quiet) return;
  if (o.dry_run)
    std::printf("wrote %s/plan.json and %s/slurm/assess.sbatch (not submitted: --dry-run)\n", folder.dir.c_str(),
                folder.dir.c_str());
  else
    std::printf("submitted %d shards of assessment %s to Slurm; follow with: ffr assess status %s, then: ffr assess collect %s\n",
                folder.shards, folder.assessment.name.c_str(), folder.dir.c_str(), folder.dir.c_str());
}

void assess_cmd(AssessOptions& o) {
  if (!o.app->get_subcommands().empty()) return;  // a folder command ran
  if (o.out.empty()) throw InputError("-o: an output folder is required (ffr assess ASSESSMENT -o OUTDIR)");
  o.flags.variants = split(o.variants);
  const assess::Assessment a = assess::load_assessment(o.file, o.flags);
  if ((o.backend.empty() ? a.backend : o.backend) == "slurm") {
    submit_slurm(o);
    return;
  }
  io::set_interrupt_outputs(o.out.c_str());
  // The folder is checked and locked before the work (a second run into it fails at once).
  io::RunFolder folder("-o", o.out, {"assessment.json", "assessment.md", "assessment.svg"});
  folder.check_inputs(assess::assessment_inputs(a));
  const int threads = a.threads > 0 ? a.threads : machine_threads();
  const auto runs = assess::run_assessment(a, threads, !o.quiet);
  const std::string json = io::checked_json_text(o.out + "/assessment.json", assess::report_json(a, runs), 1);
  folder.commit({{"assessment.json", json},
                 {"assessment.md", assess::report_markdown(a, runs)},
                 {"assessment.svg", assess::report_svg(a, runs)}});
  finish(o, a, runs, o.out);
}

void assess_run_shard_cmd(const AssessOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const assess::AssessmentFolder f = assess::open_assessment_folder(o.dir);
  assess::run_assessment_shard(f, o.shard, o.threads > 0 ? o.threads : 1, !o.quiet);
  if (!o.quiet) std::printf("wrote %s\n", f.shard_file(o.shard).c_str());
}

void assess_status_cmd(const AssessOptions& o) {
  const assess::AssessmentFolder f = assess::open_assessment_folder(o.dir);
  const auto shards = assess::assessment_status(f);
  std::printf("%s", assess::format_assessment_status(f, shards).c_str());
  exit_status() = study::status_exit_code(shards);
}

void assess_resubmit_cmd(const AssessOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const assess::AssessmentFolder f = assess::open_assessment_folder(o.dir);
  const auto shards = assess::resubmit_assessment(f, o.quiet);
  if (!o.quiet)
    std::fputs(study::resubmit_report("assessment " + f.assessment.name, "ffr assess status", f.dir, shards, false)
                   .c_str(), stdout);
}

void assess_collect_cmd(const AssessOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const assess::AssessmentFolder f = assess::open_assessment_folder(o.dir);
  const auto runs = assess::collect_runs(f);
  const assess::Assessment& a = f.assessment;
  const std::string json = io::checked_json_text(f.dir + "/assessment.json", assess::report_json(a, runs), 1);
  {
    // The three files together: an interrupt waits until all are in place.
    const io::InterruptDeferral hold;
    io::write_file_atomic(f.dir + "/assessment.md", assess::report_markdown(a, runs));
    io::write_file_atomic(f.dir + "/assessment.svg", assess::report_svg(a, runs));
    io::write_file_atomic(f.dir + "/assessment.json", json);
  }
  finish(o, a, runs, f.dir);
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
  o->app = sub;
  sub->add_option("-o,--output", o->out, "output folder (replaced as a whole; with --backend slurm: the assessment folder, created)");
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
  sub->add_option("--backend", o->backend, "local (this machine's threads) or slurm (a job array; then status, collect); default: the file's, else local")
      ->check(CLI::IsMember({"local", "slurm"}));
  sub->add_option("--shard-size", o->shard_size, "slurm: contingencies per array task (default 1)")
      ->check(CLI::Range(1, 1000000));
  sub->add_option("--partition", o->partition, "slurm: partition (default: the cluster's)");
  sub->add_option("--time", o->time_limit, "slurm: time limit per task, sbatch syntax (e.g. 10:00)");
  sub->add_option("--cpus-per-task", o->cpus_per_task, "slurm: CPUs (and worker threads) per task (default 1)")
      ->check(CLI::Range(1, 1024));
  sub->add_flag("--dry-run", o->dry_run, "slurm: write plan.json and the sbatch script, do not submit");
  sub->callback([o] { assess_cmd(*o); });

  CLI::App* s = sub->add_subcommand("run-shard", "Run one shard of the assessment planned in DIR (what each Slurm array task runs).");
  s->add_option("--shard", o->shard, "shard index")->required();
  s->add_option("-o,--output", o->dir, "assessment folder")->required();
  s->add_option("-j,--threads", o->threads, "worker threads (default 1)")->check(CLI::Range(1, 1024));
  s->add_flag("-q,--quiet", o->quiet, "print nothing on success");
  s->callback([o] { assess_run_shard_cmd(*o); });
  CLI::App* t = sub->add_subcommand(
      "status", "Every shard's state (done, pending, running, FAILED, CANCELLED, TIMEOUT, missing). "
                "Exit 0: complete; 3: still pending or running; 4: some shard failed or is missing.");
  t->add_option("DIR", o->dir, "assessment folder")->required();
  t->callback([o] { assess_status_cmd(*o); });
  CLI::App* b = sub->add_subcommand("resubmit", "Rerun only the failed, cancelled, timed-out or missing shards of DIR.");
  b->add_option("DIR", o->dir, "assessment folder")->required();
  b->add_flag("-q,--quiet", o->quiet, "print nothing on success");
  b->callback([o] { assess_resubmit_cmd(*o); });
  CLI::App* c = sub->add_subcommand(
      "collect", "Judge DIR's shard files: write assessment.json, .md and .svg into DIR (refused while any is missing).");
  c->add_option("DIR", o->dir, "assessment folder")->required();
  c->add_flag("--require-pass", o->require_pass, "exit 1 when a run of a required variant fails a check");
  c->add_flag("-q,--quiet", o->quiet, "no table");
  c->callback([o] { assess_collect_cmd(*o); });
}

}  // namespace ffr::tools
