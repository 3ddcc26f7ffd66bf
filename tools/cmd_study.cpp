// ffr study plan|run|run-shard|collect: sweeps and Monte Carlo studies (docs/study.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/interrupt.hpp"
#include "io/json_reader.hpp"
#include "study/study.hpp"

namespace ffr::tools {
namespace {

struct StudyOptions {
  std::string study, dir;
  int shard = -1;
  int threads = 0;
  bool quiet = false;
};

int default_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

void plan_cmd(const StudyOptions& o) {
  const study::Study st = study::load_study(o.study);
  const auto cases = study::plan(st);
  std::printf("Study %s: %zu cases x %zu variants = %zu runs, %d shards of %d cases (seed %llu)\n",
              st.name.c_str(), cases.size(), st.variants.size(), cases.size() * st.variants.size(),
              study::num_shards(st, cases.size()), st.shard_size,
              static_cast<unsigned long long>(st.seed));
  const std::size_t show = std::min<std::size_t>(cases.size(), 5);
  for (std::size_t i = 0; i < show; ++i) {
    std::string line = "  case " + std::to_string(cases[i].index) + ":";
    for (std::size_t k = 0; k < cases[i].labels.size(); ++k)
      if (!cases[i].values[k].empty()) line += " " + cases[i].labels[k] + "=" + cases[i].values[k];
    std::printf("%s\n", line.c_str());
  }
  if (cases.size() > show) std::printf("  ... (%zu more)\n", cases.size() - show);
}

void run_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const study::Study st = study::load_study(o.study);
  study::run_local(st, o.dir, o.threads > 0 ? o.threads : default_threads(), o.quiet);
  if (!o.quiet) {
    std::printf("%s", study::summary_markdown(st, study::parse_rows_csv(
                                                          [&] {
                                                            std::FILE* f = std::fopen((o.dir + "/cases.csv").c_str(), "rb");
                                                            std::string s;
                                                            char b[65536];
                                                            std::size_t n;
                                                            while (f && (n = std::fread(b, 1, sizeof b, f)) > 0) s.append(b, n);
                                                            if (f) std::fclose(f);
                                                            return s;
                                                          }(),
                                                          o.dir + "/cases.csv", nullptr))
                          .c_str());
    std::printf("wrote %s/cases.csv, %s/summary.md, %s/summary.json\n", o.dir.c_str(),
                o.dir.c_str(), o.dir.c_str());
  }
}

void run_shard_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const study::Study st = study::load_study(o.study);
  const auto cases = study::plan(st);
  const int shards = study::num_shards(st, cases.size());
  if (o.shard < 0 || o.shard >= shards) {
    throw InputError("--shard: got " + std::to_string(o.shard) + "; expected a shard in [0, " +
                     std::to_string(shards - 1) + "] of " + o.study);
  }
  const std::size_t a = static_cast<std::size_t>(o.shard) * static_cast<std::size_t>(st.shard_size);
  const std::size_t b = std::min(cases.size(), a + static_cast<std::size_t>(st.shard_size));
  const auto rows = study::run_cases(st, cases, a, b, o.threads > 0 ? o.threads : 1);
  io::ensure_directory(o.dir + "/shards");
  char name[64];
  std::snprintf(name, sizeof name, "/shards/shard-%05d.csv", o.shard);
  io::write_file_atomic(o.dir + name, study::rows_csv_header(st, cases) + "\n" + study::rows_csv(rows));
  if (!o.quiet) std::printf("wrote %s%s (cases %zu-%zu)\n", o.dir.c_str(), name, a, b - 1);
}

void collect_cmd(const StudyOptions& o) {
  io::set_interrupt_outputs(o.dir.c_str());
  const io::Json plan = io::parse_json_file(o.dir + "/plan.json");
  io::JsonView root(plan, o.dir + "/plan.json");
  const std::string file = root.string("study_file", "the study file");
  const study::Study st = study::load_study(file);
  if (st.hash != root.string("study_hash_fnv1a64", "a hash")) {
    throw InputError(o.dir + "/plan.json: /study_hash_fnv1a64: " + file +
                     " changed since the study was planned (re-run it into a new folder)");
  }
  study::collect(st, o.dir);
  if (!o.quiet) std::printf("wrote %s/cases.csv, %s/summary.md, %s/summary.json\n", o.dir.c_str(),
                            o.dir.c_str(), o.dir.c_str());
}

}  // namespace

void register_study(CLI::App& app) {
  auto opts = std::make_shared<StudyOptions>();
  CLI::App* sub = app.add_subcommand(
      "study", "Sweeps and Monte Carlo studies (ffr.study/1): plan, run, run-shard, collect.");
  sub->require_subcommand(1);
  CLI::App* p = sub->add_subcommand("plan", "Expand STUDY into its cases and print their number.");
  p->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  p->callback([opts] { plan_cmd(*opts); });
  CLI::App* r = sub->add_subcommand(
      "run", "Run every case of STUDY on this machine's cores, then collect (the local backend).");
  r->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  r->add_option("-o,--output", opts->dir, "study folder (created if missing)")->required();
  r->add_option("-j,--threads", opts->threads, "worker threads (default: the machine's cores)")
      ->check(CLI::Range(1, 1024));
  r->add_flag("-q,--quiet", opts->quiet, "no progress and no summary");
  r->callback([opts] { run_cmd(*opts); });
  CLI::App* s = sub->add_subcommand("run-shard", "Run one shard of STUDY into DIR/shards.");
  s->add_option("STUDY", opts->study, "study (ffr.study/1 JSON)")->required();
  s->add_option("--shard", opts->shard, "shard index")->required();
  s->add_option("-o,--output", opts->dir, "study folder")->required();
  s->add_option("-j,--threads", opts->threads, "worker threads (default 1)")->check(CLI::Range(1, 1024));
  s->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  s->callback([opts] { run_shard_cmd(*opts); });
  CLI::App* c = sub->add_subcommand(
      "collect", "Merge DIR's shard files into cases.csv, summary.md and summary.json.");
  c->add_option("DIR", opts->dir, "study folder")->required();
  c->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  c->callback([opts] { collect_cmd(*opts); });
}

}  // namespace ffr::tools
