#include "assess/assessment_folder.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/interrupt.hpp"
#include "io/json_reader.hpp"
#include "io/json_writer.hpp"

namespace ffr::assess {
namespace {

using io::Json;
using io::JsonView;
namespace fs = std::filesystem;

bool regular_file(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

std::string absolute_path(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

std::string strip_slash(const std::string& d) {
  return d.size() > 1 && d.back() == '/' ? d.substr(0, d.size() - 1) : d;
}

int shard_count(std::size_t n, int size) {
  return static_cast<int>((n + static_cast<std::size_t>(size) - 1) / static_cast<std::size_t>(size));
}

Json names_of(const Assessment& a, std::size_t first, std::size_t last) {
  Json out = Json::array();
  for (std::size_t c = first; c < last; ++c) out.push_back(a.contingencies[c].name);
  return out;
}

Json variant_names(const Assessment& a) {
  Json out = Json::array();
  for (const auto& v : a.variants) out.push_back(v.name);
  return out;
}

Json flags_json(const Overrides& f) {
  return Json{{"grid", f.grid}, {"primary", f.primary}, {"controller", f.controller},
              {"scenarios", f.scenarios}, {"variants", f.variants}, {"duration_s", f.duration_s},
              {"no_incidents", f.no_incidents}};
}

// The flags as given, their paths made absolute: the tasks reload the assessment elsewhere.
Overrides absolute_flags(Overrides f) {
  for (std::string* p : {&f.grid, &f.primary, &f.controller})
    if (!p->empty()) *p = absolute_path(*p);
  for (auto& s : f.scenarios) s = absolute_path(s);
  return f;
}

// Why the shard file at `path` is not shard k of the folder ("" if it is), and its runs.
std::string read_shard_file(const AssessmentFolder& f, int k, std::vector<RunVerdict>* runs) {
  const std::string path = f.shard_file(k);
  Json doc;
  try {
    doc = io::parse_json_file(path);
  } catch (const InputError&) {
    return "not valid JSON (cut short?)";
  }
  const Assessment& a = f.assessment;
  if (!doc.is_object() || doc.value("schema", "") != "ffr.assessment-shard/1") return "not an ffr.assessment-shard/1 file";
  if (doc.value("assessment_hash_sha256", "") != a.hash) return "written for another assessment file";
  if (!doc.contains("shard") || doc["shard"] != k) return "written for another shard";
  if (!doc.contains("contingencies") || doc["contingencies"] != names_of(a, f.first(k), f.end(k)))
    return "holds other contingencies than the shard's";
  if (!doc.contains("variants") || doc["variants"] != variant_names(a)) return "holds other variants than planned";
  if (!doc.contains("runs") || !doc["runs"].is_array()) return "has no runs";
  if (doc.value("runs_sha256", "") != io::sha256_hex(doc["runs"].dump())) return "its runs do not match their hash (edited?)";
  const std::size_t nv = a.variants.size();
  if (doc["runs"].size() != (f.end(k) - f.first(k)) * nv) return "holds the wrong number of runs";
  std::vector<RunVerdict> out;
  try {
    for (std::size_t i = 0; i < doc["runs"].size(); ++i) {
      out.push_back(run_from_json(doc["runs"][i], path));
      const Contingency& c = a.contingencies[f.first(k) + i / nv];
      if (out.back().contingency != c.name || out.back().variant != a.variants[i % nv].name)
        return "run " + std::to_string(i) + " is not " + c.name + " x " + a.variants[i % nv].name;
    }
  } catch (const InputError& e) {
    return e.what();
  }
  if (runs) *runs = std::move(out);
  return "";
}

}  // namespace

std::size_t AssessmentFolder::first(int shard) const {
  return std::min(assessment.contingencies.size(), static_cast<std::size_t>(shard) * static_cast<std::size_t>(shard_size));
}
std::size_t AssessmentFolder::end(int shard) const { return first(shard + 1); }
std::string AssessmentFolder::shard_file(int shard) const { return study::shard_path(dir, shard, "json"); }
std::string AssessmentFolder::error_file(int shard) const { return study::shard_path(dir, shard, "error"); }

study::JobArray AssessmentFolder::job_array() const {
  study::JobArray j;
  j.dir = dir;
  j.job_name = "ffr-assess-" + assessment.name;
  j.script_file = "assess.sbatch";
  j.comment = "Written by ffr assess --backend slurm: one array task per shard of assessment '" + assessment.name +
              "'\n(" + std::to_string(assessment.contingencies.size()) + " contingencies x " +
              std::to_string(assessment.variants.size()) + " variants in " + std::to_string(shards) +
              " shards of " + std::to_string(shard_size) +
              " contingencies). The array index is the shard; ffr assess resubmit passes --array itself.";
  j.tasks = shards;
  j.slurm = slurm;
  j.command = study::shell_quote(slurm.ffr_executable) + " assess run-shard --shard \"$SLURM_ARRAY_TASK_ID\" -j " +
              std::to_string(slurm.cpus_per_task) + " -o " + study::shell_quote(dir);
  return j;
}

AssessmentFolder submit_assessment(const std::string& path, const Overrides& flags_in, const std::string& dir_in,
                                   const FolderOptions& o) {
  const std::string dir = strip_slash(dir_in);
  if (regular_file(dir + "/plan.json"))
    throw InputError(dir + ": already holds a planned assessment (plan.json): use ffr assess status, resubmit or collect " +
                     dir + ", or plan into a new folder");
  if (o.slurm.ffr_executable.empty()) throw InputError("the Slurm backend needs the path of the ffr executable");
  const Overrides flags = absolute_flags(flags_in);
  const Assessment a = load_assessment(path, flags);
  const std::size_t n = a.contingencies.size();
  const int shards = shard_count(n, o.shard_size);
  // Before anything is written or queued (as ffr study submit).
  const long limit = o.max_array_size >= 0 ? o.max_array_size : study::slurm_max_array_size();
  study::check_array_size(study::ArrayItems{"assessment", a.name, "contingencies", o.shard_size, n}, shards - 1,
                          limit, "");
  Json inputs = Json::array();
  for (const auto& p : assessment_inputs(a)) inputs.push_back({{"file", p}, {"hash_sha256", io::file_hash(p)}});
  const Json plan{{"schema", "ffr.assessment-plan/1"},
                  {"assessment", {{"name", a.name}, {"file", a.file}, {"hash_sha256", a.hash}}},
                  {"flags", flags_json(flags)},
                  {"contingencies", names_of(a, 0, n)},
                  {"variants", variant_names(a)},
                  {"shard_size", o.shard_size},
                  {"shards", shards},
                  {"backend", "slurm"},
                  {"inputs", inputs},
                  {"slurm", {{"partition", o.slurm.partition}, {"time", o.slurm.time_limit},
                             {"cpus_per_task", o.slurm.cpus_per_task}, {"ffr", o.slurm.ffr_executable}}}};
  io::ensure_directory(dir);
  io::ensure_directory(dir + "/shards");
  io::write_json_atomic(dir + "/plan.json", plan);
  AssessmentFolder f = open_assessment_folder(dir);
  if (o.dry_run) {
    study::write_sbatch_script(f.job_array());
    return f;
  }
  std::vector<int> all(static_cast<std::size_t>(f.shards));
  for (int k = 0; k < f.shards; ++k) all[static_cast<std::size_t>(k)] = k;
  const std::string job = study::submit_job_array(f.job_array(), all);
  if (!o.quiet)
    std::fprintf(stderr, "assess %s: submitted Slurm job %s, array 0-%d (%d shard%s)\n", a.name.c_str(), job.c_str(),
                 f.shards - 1, f.shards, f.shards == 1 ? "" : "s");
  return f;
}

AssessmentFolder open_assessment_folder(const std::string& dir_in) {
  AssessmentFolder f;
  f.dir = strip_slash(dir_in);
  f.plan_file = f.dir + "/plan.json";
  if (!regular_file(f.plan_file))
    throw InputError(f.dir + ": no plan.json: not an assessment folder (plan one with ffr assess ASSESSMENT --backend slurm -o " +
                     f.dir + ")");
  const Json doc = io::parse_json_file(f.plan_file);
  const JsonView root(doc, f.plan_file);
  if (root.string("schema", "\"ffr.assessment-plan/1\"") != "ffr.assessment-plan/1")
    root.at("schema", "").fail("\"ffr.assessment-plan/1\" (this is not an assessment folder)");
  const JsonView asv = root.at("assessment", "the assessment");
  const std::string file = asv.string("file", "the assessment file (\"\" for flags alone)");
  const JsonView fl = root.at("flags", "the command-line flags");
  f.flags.grid = fl.string("grid", "a path");
  f.flags.primary = fl.string("primary", "a path");
  f.flags.controller = fl.string("controller", "a path");
  for (const auto* key : {"scenarios", "variants"}) {
    const JsonView arr = fl.at(key, "an array of strings");
    arr.expect_array();
    for (std::size_t i = 0; i < arr.size(); ++i)
      (std::string(key) == "scenarios" ? f.flags.scenarios : f.flags.variants)
          .push_back(arr.element(i).as_string("a string"));
  }
  f.flags.duration_s = fl.number("duration_s", io::Range::closed(0.0, 86400.0), "s");
  f.flags.no_incidents = fl.boolean_or("no_incidents", false);
  // The inputs first: a changed file is named as such, not as whatever it now breaks.
  const JsonView in = root.at("inputs", "the inputs");
  in.expect_array();
  for (std::size_t i = 0; i < in.size(); ++i) {
    const JsonView e = in.element(i);
    const std::string path = e.string("file", "a file");
    const std::string want = e.string("hash_sha256", "a hash");
    if (!regular_file(path))
      throw InputError(f.plan_file + ": " + e.pointer() + "/file: " + path +
                       " is gone since the assessment was planned; restore it or plan the assessment again");
    const std::string got = io::file_hash(path);
    if (got != want)
      throw InputError(f.plan_file + ": " + e.pointer() + "/hash_sha256: " + path + " changed since the assessment was planned (" +
                       want + ", now " + got + "); its shards would not match: plan the assessment again into a new folder");
  }
  f.assessment = load_assessment(file, f.flags);
  if (f.assessment.hash != asv.string("hash_sha256", "a hash"))
    asv.at("hash_sha256", "").fail_message(file + " changed since the assessment was planned: plan it again into a new folder");
  const std::size_t n = f.assessment.contingencies.size();
  if (root.at("contingencies", "").json() != names_of(f.assessment, 0, n))
    root.at("contingencies", "").fail_message("the assessment now has other contingencies: plan it again into a new folder");
  if (root.at("variants", "").json() != variant_names(f.assessment))
    root.at("variants", "").fail_message("the assessment now has other variants: plan it again into a new folder");
  f.shard_size = static_cast<int>(root.integer_or("shard_size", 1, 1, 1000000));
  f.shards = shard_count(n, f.shard_size);
  const JsonView s = root.at("slurm", "the Slurm settings");
  f.slurm.partition = s.string_or("partition", "", "a partition name");
  f.slurm.time_limit = s.string_or("time", "", "an sbatch time limit");
  f.slurm.cpus_per_task = static_cast<int>(s.integer_or("cpus_per_task", 1, 1, 1024));
  f.slurm.ffr_executable = s.string("ffr", "the ffr executable");
  return f;
}

void run_assessment_shard(const AssessmentFolder& f, int k, int threads, bool progress) {
  if (k < 0 || k >= f.shards)
    throw InputError("--shard: got " + std::to_string(k) + "; expected a shard in [0, " + std::to_string(f.shards - 1) +
                     "] of " + f.dir);
  try {
    const auto runs = run_assessment(f.assessment, threads, progress, f.first(k), f.end(k));
    Json rs = Json::array();
    for (const auto& r : runs) rs.push_back(run_json(r, true));
    const Json doc{{"schema", "ffr.assessment-shard/1"},
                   {"assessment_hash_sha256", f.assessment.hash},
                   {"shard", k},
                   {"contingencies", names_of(f.assessment, f.first(k), f.end(k))},
                   {"variants", variant_names(f.assessment)},
                   {"runs_sha256", io::sha256_hex(rs.dump())},
                   {"runs", rs}};
    const std::string text = io::checked_json_text(f.shard_file(k), doc, 1);
    io::ensure_directory(f.dir + "/shards");
    io::write_file_atomic(f.shard_file(k), text);
    io::remove_file_if_exists(f.error_file(k));
  } catch (const std::exception& e) {
    io::ensure_directory(f.dir + "/shards");
    io::write_file_atomic(f.error_file(k), std::string(e.what()) + "\n");
    throw;
  }
}

std::vector<study::ShardStatus> assessment_status(const AssessmentFolder& f) {
  const auto sched = study::query_job_array(f.dir);
  std::vector<study::ShardStatus> out;
  for (int k = 0; k < f.shards; ++k) {
    const std::string invalid = regular_file(f.shard_file(k)) ? read_shard_file(f, k, nullptr) : "";
    out.push_back(study::task_status(f.dir, k, f.shard_file(k),
                                     invalid.empty() ? "" : fs::relative(f.shard_file(k), f.dir).string() + ": " + invalid,
                                     f.error_file(k), sched));
  }
  return out;
}

std::string format_assessment_status(const AssessmentFolder& f, const std::vector<study::ShardStatus>& shards) {
  std::size_t done = 0, live = 0;
  std::string body, missing;
  for (const auto& s : shards) {
    std::string names;
    for (std::size_t c = f.first(s.shard); c < f.end(s.shard); ++c)
      names += (names.empty() ? "" : ", ") + f.assessment.contingencies[c].name;
    body += "  shard " + std::to_string(s.shard) + " (" + names + "): " + study::shard_state_name(s.state);
    if (!s.job.empty()) body += " [job " + s.job + "]";
    if (!s.detail.empty()) body += ": " + s.detail;
    body += "\n";
    if (s.state == study::ShardState::kDone) ++done;
    else if (s.state == study::ShardState::kPending || s.state == study::ShardState::kRunning) ++live;
    else missing += (missing.empty() ? "" : ", ") + names;
  }
  std::string out = "Assessment " + f.assessment.name + " in " + f.dir + " (slurm): " +
                    std::to_string(f.assessment.contingencies.size()) + " contingencies x " +
                    std::to_string(f.assessment.variants.size()) + " variants in " + std::to_string(f.shards) +
                    " shards: " + std::to_string(done) + " done, " + std::to_string(live) + " pending or running, " +
                    std::to_string(shards.size() - done - live) + " failed or missing\n" + body;
  if (!missing.empty())
    out += "contingencies without results: " + missing + "; rerun them with: ffr assess resubmit " + f.dir + "\n";
  else if (live == 0)
    out += "complete: judge with: ffr assess collect " + f.dir + "\n";
  return out;
}

std::vector<int> resubmit_assessment(const AssessmentFolder& f, bool quiet) {
  std::vector<int> todo;
  for (const auto& s : assessment_status(f))
    if (s.state != study::ShardState::kDone && s.state != study::ShardState::kPending &&
        s.state != study::ShardState::kRunning)
      todo.push_back(s.shard);
  if (todo.empty()) return todo;
  study::check_array_size(study::ArrayItems{"assessment", f.assessment.name, "contingencies", f.shard_size,
                                            f.assessment.contingencies.size()},
                          todo.back(), study::slurm_max_array_size(), f.dir);
  for (int k : todo) {
    io::remove_file_if_exists(f.error_file(k));
    // An invalid shard file is kept beside, for inspection; the rerun writes anew.
    std::error_code ec;
    if (regular_file(f.shard_file(k))) fs::rename(f.shard_file(k), f.shard_file(k) + ".rejected", ec);
  }
  const std::string job = study::submit_job_array(f.job_array(), todo);
  if (!quiet)
    std::fprintf(stderr, "assess %s: submitted Slurm job %s for %zu shard%s\n", f.assessment.name.c_str(), job.c_str(),
                 todo.size(), todo.size() == 1 ? "" : "s");
  return todo;
}

std::vector<RunVerdict> collect_runs(const AssessmentFolder& f) {
  std::vector<RunVerdict> all;
  std::string missing;
  for (int k = 0; k < f.shards; ++k) {
    std::vector<RunVerdict> runs;
    const std::string why = regular_file(f.shard_file(k)) ? read_shard_file(f, k, &runs) : "missing";
    if (!why.empty()) {
      for (std::size_t c = f.first(k); c < f.end(k); ++c)
        missing += (missing.empty() ? "" : ", ") + f.assessment.contingencies[c].name;
      missing += " (shard " + std::to_string(k) + ": " + why + ")";
      continue;
    }
    for (auto& r : runs) all.push_back(std::move(r));
  }
  if (!missing.empty())
    throw InputError(f.dir + ": contingencies without results: " + missing +
                     "; nothing was written: see ffr assess status " + f.dir + " and rerun them with ffr assess resubmit " + f.dir);
  return all;
}

}  // namespace ffr::assess
