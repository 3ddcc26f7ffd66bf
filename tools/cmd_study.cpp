// ffr study plan|submit|run|run-shard|status|resubmit|collect: sweeps and Monte Carlo studies (docs/study.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/interrupt.hpp"
#include "io/output_guard.hpp"
#include "io/json_reader.hpp"
#include "study/backend.hpp"
#include "study/study.hpp"

namespace ffr::tools {
namespace {

struct StudyOptions {
  std::string study, dir;
  int shard = -1;
  int threads = 0;
  bool quiet = false;
  std::string backend = "local", partition, time_limit;
  int cpus_per_task = 1, shard_size = 0;
  bool dry_run = false;
};

void plan_cmd(const StudyOptions& o) {
  const study::Study st = study::load_study(o.study);
  // The count without the cases: each case is planned on its own (by its index), so a study of
  // 1e7 cases is counted at once and only the first cases shown are planned.
  const std::size_t n = study::num_cases(st);
  std::printf("Study %s: %zu cases x %zu variants = %zu runs, %d shards of %d cases (seed %llu)\n",
              st.name.c_str(), n, st.variants.size(), n * st.variants.size(),
              study::num_shards(st, n), st.shard_size, static_cast<unsigned long long>(st.seed));
  const auto cases = study::plan(st, 0, 5);
  for (const auto& c : cases) {
    std::string line = "  case " + std::to_string(c.index) + ":";
    for (std::size_t k = 0; k < c.labels.size(); ++k)
      if (!c.values[k].empty()) line += " " + c.labels[k] + "=" + c.values[k];
    std::printf("%s\n", line.c_str());
  }
  if (n > cases.size()) std::printf("  ... (%zu more)\n", n - cases.size());
}

std::string read_all(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::string s;
  char b[65536];
  std::size_t n;
  while (f && (n = std::fread(b, 1, sizeof b, f)) > 0) s.append(b, n);
  if (f) std::fclose(f);
  return s;
}

void print_summary(const study::StudyFolder& f, bool quiet) {
  if (quiet) return;
  std::printf("%s", study::summary_markdown(
                        f.study, study::parse_rows_csv(read_all(f.dir + "/cases.csv"),
                                                       f.dir + "/cases.csv", nullptr))
                        .c_str());
  std::printf("wrote %s/cases.csv, %s/summary.md, %s/summary.json\n", f.dir.c_str(), f.dir.c_str(),
              f.dir.c_str());
}

study::SubmitOptions submit_options(const StudyOptions& o) {
  study::SubmitOptions s;
  s.backend = o.backend;
  s.threads = o.threads > 0 ? o.threads : machine_threads();
  s.shard_size = o.shard_size;
  s.slurm.partition = o.partition;
  s.slurm.time_limit = o.time_limit;
  s.slurm.cpus_per_task = o.cpus_per_task;
  if (o.backend == "slurm") s.slurm.ffr_executable = self_executable();
  s.dry_run = o.dry_run;
  s.quiet = o.quiet;
  return s;
}

void run_cmd(const StudyOptions& o) {
  io::check_output_folder("-o", o.dir);
  io::set_interrupt_outputs(o.dir.c_str());
  StudyOptions local = o;
  local.backend = "local";
  print_summary(study::submit(o.study, o.dir, submit_options(local), /*overwrite=*/true), o.quiet);
}

void submit_cmd(const StudyOptions& o) {
  io::check_output_folder("-o", o.dir);
  io::set_interrupt_outputs(o.dir.c_str());
  const study::StudyFolder f = study::submit(o.study, o.dir, submit_options(o), /*overwrite=*/false);
  if (o.backend == "local") {
    print_summary(f, o.quiet);
  } else if (!o.quiet) {
    if (o.dry_run)
      std::printf("wrote %s/plan.json and %s/slurm/study.sbatch (not submitted: --dry-run)\n",
                  f.dir.c_str(), f.dir.c_str());
    else
      std::printf("submitted %d shards of study %s to Slurm; follow with: ffr study status %s\n",
                  f.shards, f.study.name.c_str(), f.dir.c_str());
  }
}

void run_shard_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  std::error_code ec;
  if (!std::filesystem::is_regular_file(o.dir + "/plan.json", ec)) {
    if (o.study.empty())
      throw InputError(o.dir + ": no plan.json: give the STUDY file, or submit the study first");
    // A shard run alone into a new folder: plan it there (local), without running the rest.
    StudyOptions local = o;
    local.backend = "local";
    local.dry_run = true;
    (void)study::submit(o.study, o.dir, submit_options(local), /*overwrite=*/false);
  }
  const study::StudyFolder f = study::open_study_folder(o.dir);
  if (!o.study.empty() && study::load_study(o.study).hash != f.study.hash)
    throw InputError(o.study + ": is not the study planned in " + o.dir + "/plan.json (" + f.study.file + ")");
  study::run_shard(f, o.shard, o.threads > 0 ? o.threads : 1);
  if (!o.quiet)
    std::printf("wrote %s (cases %zu-%zu)\n", f.shard_file(o.shard).c_str(), f.first_case(o.shard),
                f.end_case(o.shard) - 1);
}

void status_cmd(const StudyOptions& o) {
  const study::StudyFolder f = study::open_study_folder(o.dir);
  const auto shards = study::status(f);
  std::printf("%s", study::format_status(f, shards).c_str());
  exit_status() = study::status_exit_code(shards);
}

void resubmit_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const study::StudyFolder f = study::open_study_folder(o.dir);
  const auto shards = study::resubmit(f, o.threads > 0 ? o.threads : machine_threads(), o.quiet);
  if (!o.quiet)
    std::fputs(study::resubmit_report("study " + f.study.name, "ffr study status", f.dir, shards,
                                      f.backend == "local").c_str(), stdout);
}

void collect_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const study::StudyFolder f = study::open_study_folder(o.dir);
  study::collect(f.study, f.dir);
  if (!o.quiet) std::printf("wrote %s/cases.csv, %s/summary.md, %s/summary.json\n", o.dir.c_str(),
                            o.dir.c_str(), o.dir.c_str());
}

}  // namespace

int machine_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

std::string self_executable() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw RuntimeError("cannot find the path of the running ffr (/proc/self/exe): " + ec.message());
  return p.string();
}

void register_study(CLI::App& app) {
  auto opts = std::make_shared<StudyOptions>();
  CLI::App* sub = app.add_subcommand(
      "study", "Sweeps and Monte Carlo studies (ffr.study/1): plan, submit (local or Slurm), run, run-shard, status, resubmit, collect.");
  sub->require_subcommand(1);
  CLI::App* p = sub->add_subcommand("plan", "Expand STUDY into its cases and print their number.");
  p->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  p->callback([opts] { plan_cmd(*opts); });
  CLI::App* u = sub->add_subcommand(
      "submit", "Plan STUDY into a new folder DIR and run it: on this machine (local, then collect) or as a Slurm job array.");
  u->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  u->add_option("-o,--output", opts->dir, "study folder (created; must not hold a study already)")->required();
  u->add_option("--backend", opts->backend, "local (default) or slurm")->check(CLI::IsMember({"local", "slurm"}));
  u->add_option("-j,--threads", opts->threads, "local: worker threads (default: the machine's cores)")
      ->check(CLI::Range(1, 1024));
  u->add_option("--shard-size", opts->shard_size, "cases per shard (default: the study's shard_size)")
      ->check(CLI::Range(1, 1000000));
  u->add_option("--partition", opts->partition, "slurm: partition (default: the cluster's)");
  u->add_option("--time", opts->time_limit, "slurm: time limit per task, sbatch syntax (e.g. 10:00)");
  u->add_option("--cpus-per-task", opts->cpus_per_task, "slurm: CPUs (and worker threads) per task (default 1)")
      ->check(CLI::Range(1, 1024));
  u->add_flag("--dry-run", opts->dry_run, "slurm: write plan.json and the sbatch script, do not submit");
  u->add_flag("-q,--quiet", opts->quiet, "no progress and no summary");
  u->callback([opts] { submit_cmd(*opts); });
  CLI::App* r = sub->add_subcommand(
      "run", "Run every case of STUDY on this machine's cores into DIR (replacing what is there), then collect.");
  r->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  r->add_option("-o,--output", opts->dir, "study folder (created if missing)")->required();
  r->add_option("-j,--threads", opts->threads, "worker threads (default: the machine's cores)")
      ->check(CLI::Range(1, 1024));
  r->add_flag("-q,--quiet", opts->quiet, "no progress and no summary");
  r->callback([opts] { run_cmd(*opts); });
  CLI::App* s = sub->add_subcommand(
      "run-shard", "Run one shard of the study planned in DIR (what each Slurm array task runs).");
  s->add_option("STUDY", opts->study, "study file (optional when DIR holds plan.json)");
  s->add_option("--shard", opts->shard, "shard index")->required();
  s->add_option("-o,--output", opts->dir, "study folder")->required();
  s->add_option("-j,--threads", opts->threads, "worker threads (default 1)")->check(CLI::Range(1, 1024));
  s->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  s->callback([opts] { run_shard_cmd(*opts); });
  CLI::App* t = sub->add_subcommand(
      "status", "Every shard's state (done, pending, running, FAILED, CANCELLED, TIMEOUT, missing). "
                "Exit 0: complete; 3: still pending or running; 4: some shard failed or is missing.");
  t->add_option("DIR", opts->dir, "study folder")->required();
  t->callback([opts] { status_cmd(*opts); });
  CLI::App* b = sub->add_subcommand(
      "resubmit", "Rerun only the failed, cancelled, timed-out or missing shards of DIR (same backend).");
  b->add_option("DIR", opts->dir, "study folder")->required();
  b->add_option("-j,--threads", opts->threads, "local: worker threads (default: the machine's cores)")
      ->check(CLI::Range(1, 1024));
  b->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  b->callback([opts] { resubmit_cmd(*opts); });
  CLI::App* c = sub->add_subcommand(
      "collect", "Merge DIR's shard files into cases.csv, summary.md and summary.json (refused while any is missing).");
  c->add_option("DIR", opts->dir, "study folder")->required();
  c->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  c->callback([opts] { collect_cmd(*opts); });
}

}  // namespace ffr::tools
