#include "study/backend.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/interrupt.hpp"
#include "io/json_reader.hpp"
#include "io/json_writer.hpp"
#include "sim/scenario.hpp"

namespace ffr::study {
namespace {

using io::Json;
using io::JsonView;
namespace fs = std::filesystem;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool is_file(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

// The study hash and shard size recorded in dir/plan.json ("hash/size"), "" if there is none
// or it cannot be read.
std::string previous_plan_key(const std::string& dir) {
  if (!is_file(dir + "/plan.json")) return "";
  const Json j = Json::parse(read_text(dir + "/plan.json"), nullptr, false);
  if (!j.is_object() || !j.contains("study_hash_sha256") || !j["study_hash_sha256"].is_string() ||
      !j.contains("shard_size") || !j["shard_size"].is_number_integer())
    return "";
  return j["study_hash_sha256"].get<std::string>() + "/" + std::to_string(j["shard_size"].get<long long>());
}

std::string absolute(const std::string& path) { return fs::absolute(path).lexically_normal().string(); }

/// The files every case of the study reads, each once: the variants' scenarios, grids,
/// primary and controller artifacts and profiles, with their hashes now.
std::vector<std::pair<std::string, std::string>> input_hashes(const Study& st) {
  std::vector<std::pair<std::string, std::string>> out;
  std::set<std::string> seen;
  auto add = [&](const std::string& path) {
    if (path.empty()) return;
    const std::string p = absolute(path);
    if (seen.insert(p).second) out.emplace_back(p, io::file_hash(p));
  };
  closedloop::ArtifactCache cache;
  for (const auto& v : st.variants) {
    add(v.scenario_path);
    const sim::Scenario sc = sim::load_scenario_document(v.scenario, v.scenario_path);
    add(sc.grid_path);
    add(sc.control.primary_path);
    add(sc.control.controller_path);
    // Loading the run checks now, before anything is queued, that the artifacts exist, parse
    // and belong together.
    (void)closedloop::load_run(sc, &cache);
  }
  return out;
}

/// Runs argv (no shell) and returns its exit status with stdout and stderr merged.
int run_program(const std::vector<std::string>& argv, std::string* output) {
  std::string cmd;
  for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + shell_quote(a);
  cmd += " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) throw RuntimeError("could not run " + argv[0]);
  char buf[4096];
  std::size_t n;
  output->clear();
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output->append(buf, n);
  const int rc = ::pclose(p);
  if (rc == -1) return -1;
  if (WIFEXITED(rc)) return WEXITSTATUS(rc);
  return 128 + (WIFSIGNALED(rc) ? WTERMSIG(rc) : 0);
}

std::string first_line(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
  const auto k = t.rfind('\n');
  return k == std::string::npos ? t : t.substr(k + 1);
}

std::string range_list(const std::vector<int>& shards) {
  // "0-3" or "1,3,5-7": sbatch --array syntax.
  std::string out;
  for (std::size_t i = 0; i < shards.size();) {
    std::size_t j = i;
    while (j + 1 < shards.size() && shards[j + 1] == shards[j] + 1) ++j;
    if (!out.empty()) out += ",";
    out += std::to_string(shards[i]);
    if (j > i) out += "-" + std::to_string(shards[j]);
    i = j + 1;
  }
  return out;
}

void write_plan(const Study& st, const std::string& dir, const SubmitOptions& o,
                const std::vector<std::pair<std::string, std::string>>& inputs, std::size_t cases) {
  Json in = Json::array();
  for (const auto& [path, hash] : inputs) in.push_back({{"file", path}, {"hash_sha256", hash}});
  Json plan{{"schema", "ffr.study-plan/1"},
            {"study_file", absolute(st.file)},
            {"study_hash_sha256", st.hash},
            {"cases", cases},
            {"variants", st.variants.size()},
            {"shard_size", st.shard_size},
            {"shards", num_shards(st, cases)},
            {"backend", o.backend},
            {"inputs", in}};
  if (o.backend == "slurm") {
    plan["slurm"] = {{"partition", o.slurm.partition},
                     {"time", o.slurm.time_limit},
                     {"cpus_per_task", o.slurm.cpus_per_task},
                     {"ffr", o.slurm.ffr_executable}};
  }
  io::write_json_atomic(dir + "/plan.json", plan);
}

// ---------------------------------------------------------------------------------------------
// Local backend: this machine's threads, one shard after another.

class LocalBackend final : public Backend {
 public:
  explicit LocalBackend(int threads) : threads_(std::max(1, threads)) {}
  void submit(const StudyFolder& f, const std::vector<int>& shards, bool quiet) override {
    std::size_t done = 0;
    for (int k : shards) {
      run_shard(f, k, threads_);
      ++done;
      if (!quiet)
        std::fprintf(stderr, "study %s: shard %d (cases %zu-%zu) done, %zu of %zu\n",
                     f.study.name.c_str(), k, f.first_case(k), f.end_case(k) - 1, done,
                     shards.size());
    }
  }
  std::map<int, ShardStatus> query(const StudyFolder&) override { return {}; }

 private:
  int threads_;
};

// ---------------------------------------------------------------------------------------------
// Slurm backend: a job array of shards, submitted with sbatch, queried with squeue and sacct.

JobArray study_array(const StudyFolder& f) {
  JobArray a;
  a.dir = f.dir;
  a.job_name = "ffr-" + f.study.name;
  a.script_file = "study.sbatch";
  a.comment = "Written by ffr study submit: one array task per shard of study '" + f.study.name + "'\n(" +
              std::to_string(f.num_cases) + " cases in " + std::to_string(f.shards) + " shards of " +
              std::to_string(f.study.shard_size) +
              "). The array index is the shard; ffr study resubmit passes --array itself.";
  a.tasks = f.shards;
  a.slurm = f.slurm;
  a.command = shell_quote(f.slurm.ffr_executable) + " study run-shard --shard \"$SLURM_ARRAY_TASK_ID\" -j " +
              std::to_string(f.slurm.cpus_per_task) + " -o " + shell_quote(f.dir);
  return a;
}

std::string jobs_path(const std::string& dir) { return dir + "/slurm/jobs.json"; }

Json read_jobs(const std::string& dir) {
  if (!is_file(jobs_path(dir))) return Json::array();
  Json j = io::parse_json_file(jobs_path(dir));
  if (!j.is_array()) throw InputError(jobs_path(dir) + ": expected an array of submissions");
  return j;
}

ShardState slurm_state(const std::string& s) {
  if (s == "PENDING" || s == "CONFIGURING" || s == "REQUEUED" || s == "RESIZING" ||
      s == "SUSPENDED" || s == "REQUEUE_HOLD" || s == "REQUEUE_FED")
    return ShardState::kPending;
  if (s == "RUNNING" || s == "COMPLETING" || s == "STAGE_OUT" || s == "SIGNALING")
    return ShardState::kRunning;
  if (s == "CANCELLED" || s == "PREEMPTED" || s == "REVOKED") return ShardState::kCancelled;
  if (s == "TIMEOUT" || s == "DEADLINE") return ShardState::kTimeout;
  if (s == "COMPLETED") return ShardState::kDone;
  return ShardState::kFailed;  // FAILED, NODE_FAIL, OUT_OF_MEMORY, BOOT_FAIL, ...
}

/// Parses "12_3" or "12_[0-2,5]" (an unexpanded pending array) into array indices.
std::vector<int> array_indices(const std::string& id, const std::string& job) {
  std::vector<int> out;
  if (id.rfind(job + "_", 0) != 0) return out;
  std::string rest = id.substr(job.size() + 1);
  if (!rest.empty() && rest.front() == '[') {
    rest = rest.substr(1, rest.find_first_of("]%") - 1);
  }
  std::stringstream ss(rest);
  std::string part;
  while (std::getline(ss, part, ',')) {
    try {
      const auto dash = part.find('-');
      const int a = std::stoi(part.substr(0, dash));
      const int b = dash == std::string::npos ? a : std::stoi(part.substr(dash + 1));
      for (int k = a; k <= b; ++k) out.push_back(k);
    } catch (const std::exception&) {
      return {};
    }
  }
  return out;
}

/// Runs a Slurm query printing "id|state|third" lines and calls fn(id, state, third) for each
/// line with a state; nothing if the command fails (e.g. accounting disabled, job purged).
template <class Fn>
void for_each_record(const std::vector<std::string>& argv, Fn&& fn) {
  std::string text;
  if (run_program(argv, &text) != 0) return;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) {
    std::stringstream ls(line);
    std::string id, state, third;
    std::getline(ls, id, '|');
    std::getline(ls, state, '|');
    std::getline(ls, third, '|');
    if (!state.empty()) fn(id, state, third);
  }
}

class SlurmBackend final : public Backend {
 public:
  void submit(const StudyFolder& f, const std::vector<int>& shards, bool quiet) override {
    const std::string job = submit_job_array(study_array(f), shards);
    if (!quiet)
      std::fprintf(stderr, "study %s: submitted Slurm job %s, array %s (%zu shard%s)\n",
                   f.study.name.c_str(), job.c_str(), range_list(shards).c_str(), shards.size(),
                   shards.size() == 1 ? "" : "s");
  }
  std::map<int, ShardStatus> query(const StudyFolder& f) override { return query_job_array(f.dir); }
};

}  // namespace

std::string sbatch_script(const JobArray& a) {
  const std::string logs = a.dir + "/slurm/logs";
  std::string s = "#!/bin/bash\n";
  std::stringstream comment(a.comment);
  for (std::string line; std::getline(comment, line);) s += "# " + line + "\n";
  s += "#SBATCH --job-name=" + a.job_name + "\n";
  s += "#SBATCH --output=" + logs + "/shard-%a.job-%A.out\n";
  s += "#SBATCH --array=0-" + std::to_string(a.tasks - 1) + "\n";
  s += "#SBATCH --ntasks=1\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(a.slurm.cpus_per_task) + "\n";
  if (!a.slurm.time_limit.empty()) s += "#SBATCH --time=" + a.slurm.time_limit + "\n";
  if (!a.slurm.partition.empty()) s += "#SBATCH --partition=" + a.slurm.partition + "\n";
  s += "exec " + a.command + "\n";
  return s;
}

void write_sbatch_script(const JobArray& a) {
  io::ensure_directory(a.dir + "/slurm");
  io::ensure_directory(a.dir + "/slurm/logs");
  io::write_file_atomic(a.dir + "/slurm/" + a.script_file, sbatch_script(a));
}

std::string submit_job_array(const JobArray& a, const std::vector<int>& tasks) {
  const std::string script = a.dir + "/slurm/" + a.script_file;
  if (!is_file(script)) write_sbatch_script(a);
  const std::string array = range_list(tasks);
  std::string out;
  const int rc = run_program({"sbatch", "--parsable", "--array=" + array, script}, &out);
  if (rc != 0) {
    throw RuntimeError("sbatch " + script + " --array=" + array + " failed (exit " + std::to_string(rc) + "): " +
                       (out.empty() ? std::string("no output") : first_line(out)) +
                       (rc == 127 ? " (is sbatch on PATH? this must run where Slurm is; or use --backend local)" : ""));
  }
  std::string job = first_line(last_line(out));
  job = job.substr(0, job.find(';'));
  if (job.empty() || job.find_first_not_of("0123456789") != std::string::npos)
    throw RuntimeError("sbatch --parsable printed '" + first_line(out) + "'; expected a job id");
  Json jobs = read_jobs(a.dir);
  jobs.push_back({{"job_id", job}, {"shards", tasks}, {"array", array}});
  io::write_json_atomic(jobs_path(a.dir), jobs);
  return job;
}

std::map<int, ShardStatus> query_job_array(const std::string& dir) {
  std::map<int, ShardStatus> out;
  const Json jobs = read_jobs(dir);
  // Later submissions override earlier ones for the shards they contain.
  for (const auto& sub : jobs) {
    const std::string job = sub.value("job_id", "");
    if (job.empty()) continue;
    std::map<int, ShardStatus> seen;
    auto record = [&](const std::string& id, const std::string& state_text, const std::string& reason) {
      std::string state = state_text.substr(0, state_text.find(' '));  // "CANCELLED by 0"
      for (int k : array_indices(id, job)) {
        ShardStatus s;
        s.shard = k;
        s.job = job + "_" + std::to_string(k);
        s.state = slurm_state(state);
        s.detail = state + (reason.empty() || reason == "None" ? "" : " (" + reason + ")");
        seen[k] = s;
      }
    };
    // Accounting first (it keeps finished tasks); it is off on many small clusters.
    for_each_record({"sacct", "-n", "-P", "-X", "-j", job, "-o", "JobID,State,ExitCode"},
                    [&](const std::string& id, const std::string& state, const std::string& code) {
                      record(id, state, code == "0:0" || code.empty() ? "" : "exit " + code);
                    });
    // The controller's view: live tasks, and finished ones until MinJobAge.
    for_each_record({"squeue", "-h", "-r", "-t", "all", "-j", job, "-o", "%i|%T|%r"}, record);
    for (const auto& [k, s] : seen) out[k] = s;
  }
  return out;
}

ShardStatus task_status(const std::string& dir, int k, const std::string& result_file, const std::string& invalid,
                        const std::string& error_file, const std::map<int, ShardStatus>& sched) {
  ShardStatus s;
  s.shard = k;
  const auto q = sched.find(k);
  if (q != sched.end()) s.job = q->second.job;
  if (is_file(result_file) && invalid.empty()) {
    s.state = ShardState::kDone;
    s.detail = fs::relative(result_file, dir).string();
  } else if (q != sched.end() &&
             (q->second.state == ShardState::kPending || q->second.state == ShardState::kRunning)) {
    s.state = q->second.state;
    s.detail = q->second.detail;
  } else if (!invalid.empty()) {
    s.state = ShardState::kFailed;
    s.detail = "invalid shard file: " + invalid;
  } else if (is_file(error_file)) {
    s.state = ShardState::kFailed;
    s.detail = first_line(read_text(error_file));
  } else if (q != sched.end()) {
    s.state = q->second.state == ShardState::kDone ? ShardState::kFailed : q->second.state;
    s.detail = q->second.state == ShardState::kDone ? "the task ended without writing its shard file"
                                                    : q->second.detail;
    // The task's log usually says why (e.g. Slurm's "CANCELLED AT ..." line).
    const std::string log = dir + "/slurm/logs/shard-" + std::to_string(k) + ".job-" +
                            q->second.job.substr(0, q->second.job.find('_')) + ".out";
    if (is_file(log)) {
      const std::string tail = last_line(read_text(log));
      if (!tail.empty()) s.detail += ": " + tail;
    }
  } else {
    s.state = ShardState::kMissing;
    s.detail = "no shard file and no task known to the scheduler";
  }
  return s;
}

std::size_t StudyFolder::first_case(int shard) const { return shard_range(study, num_cases, shard).first; }
std::size_t StudyFolder::end_case(int shard) const { return shard_range(study, num_cases, shard).second; }
std::vector<Case> StudyFolder::shard_cases(int shard) const {
  return plan(study, first_case(shard), end_case(shard));
}
std::string shard_path(const std::string& dir, int shard, const char* ext) {
  char name[64];
  std::snprintf(name, sizeof name, "/shards/shard-%05d.%s", shard, ext);
  return dir + name;
}
std::string StudyFolder::shard_file(int shard) const { return shard_path(dir, shard, "csv"); }
std::string StudyFolder::error_file(int shard) const { return shard_path(dir, shard, "error"); }

std::string resubmit_report(const std::string& what, const std::string& status_command, const std::string& dir,
                            const std::vector<int>& shards, bool collected) {
  if (shards.empty()) return "nothing to resubmit: every shard of " + dir + " is done, pending or running\n";
  std::string list;
  for (int k : shards) list += (list.empty() ? "" : ", ") + std::to_string(k);
  return "resubmitted " + std::to_string(shards.size()) + " shard" + (shards.size() == 1 ? "" : "s") + " (" + list +
         ") of " + what + (collected ? " and collected" : "; follow with: " + status_command + " " + dir) + "\n";
}

int status_exit_code(const std::vector<ShardStatus>& shards) {
  bool live = false, lost = false;
  for (const auto& s : shards) {
    const bool l = s.state == ShardState::kPending || s.state == ShardState::kRunning;
    live = live || l;
    lost = lost || (!l && s.state != ShardState::kDone);
  }
  return live ? 3 : lost ? 4 : 0;
}

long parse_max_array_size(const std::string& text) {
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq);
    while (!key.empty() && key.back() == ' ') key.pop_back();
    if (key != "MaxArraySize") continue;
    try {
      const long v = std::stol(line.substr(eq + 1));
      return v > 0 ? v : 0;
    } catch (const std::exception&) {
      return 0;
    }
  }
  return 0;
}

long slurm_max_array_size() {
  std::string out;
  if (run_program({"scontrol", "show", "config"}, &out) != 0) return 0;
  return parse_max_array_size(out);
}

void check_array_size(const ArrayItems& w, int max_index, long limit, const std::string& dir) {
  if (limit <= 0 || max_index < limit) return;
  const std::size_t n = w.count;
  const int shards = static_cast<int>((n + static_cast<std::size_t>(w.shard_size) - 1) / static_cast<std::size_t>(w.shard_size));
  const std::size_t fit = (n + static_cast<std::size_t>(limit) - 1) / static_cast<std::size_t>(limit);
  std::string msg = w.kind + " " + w.name + ": " + std::to_string(shards) + " shards of " +
                    std::to_string(w.shard_size) + " " + w.items + " need Slurm array indices up to " +
                    std::to_string(max_index) + "; the cluster's MaxArraySize is " + std::to_string(limit) +
                    " (indices 0-" + std::to_string(limit - 1) + ", scontrol show config): ";
  if (dir.empty())
    msg += "use --shard-size " + std::to_string(fit) + " or more (at most " + std::to_string(limit) +
           " shards for " + std::to_string(n) + " " + w.items + "), or ask for a larger MaxArraySize; nothing was submitted";
  else
    msg += dir + " cannot be run on this cluster as planned: submit the " + w.kind + " again into a new folder with --shard-size " +
           std::to_string(fit) + " or more; nothing was submitted";
  throw InputError(msg);
}

void check_array_size(const Study& st, std::size_t n, int max_index, long limit, const std::string& dir) {
  check_array_size(ArrayItems{"study", st.name, "cases", st.shard_size, n}, max_index, limit, dir);
}

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,+@%") ==
                        std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

const char* shard_state_name(ShardState s) {
  switch (s) {
    case ShardState::kDone: return "done";
    case ShardState::kPending: return "pending";
    case ShardState::kRunning: return "running";
    case ShardState::kFailed: return "FAILED";
    case ShardState::kCancelled: return "CANCELLED";
    case ShardState::kTimeout: return "TIMEOUT";
    case ShardState::kMissing: return "missing";
  }
  return "?";
}

std::unique_ptr<Backend> make_backend(const std::string& name, int threads) {
  if (name == "local") return std::make_unique<LocalBackend>(threads);
  if (name == "slurm") return std::make_unique<SlurmBackend>();
  throw InputError("--backend: got '" + name + "'; expected local or slurm");
}

StudyFolder open_study_folder(const std::string& dir_in) {
  const std::string dir = dir_in.size() > 1 && dir_in.back() == '/' ? dir_in.substr(0, dir_in.size() - 1) : dir_in;
  const std::string plan_path = dir + "/plan.json";
  if (!is_file(plan_path))
    throw InputError(dir + ": no plan.json: not a study folder (make one with ffr study submit STUDY -o " + dir + ")");
  const Json plan_doc = io::parse_json_file(plan_path);
  const JsonView root(plan_doc, plan_path);
  StudyFolder f;
  f.dir = dir;
  const std::string file = root.string("study_file", "the study file");
  f.study = load_study(file);
  if (f.study.hash != root.string("study_hash_sha256", "a hash")) {
    throw InputError(plan_path + ": /study_hash_sha256: " + file +
                     " changed since the study was submitted; its shards would not match: submit it again into a new folder");
  }
  f.study.shard_size = static_cast<int>(root.integer_or("shard_size", f.study.shard_size, 1, 1000000));
  f.backend = root.choice_or("backend", "local", {"local", "slurm"});
  if (const auto in = root.find("inputs")) {
    in->expect_array();
    for (std::size_t i = 0; i < in->size(); ++i) {
      const JsonView e = in->element(i);
      const std::string path = e.string("file", "a file");
      const std::string want = e.string("hash_sha256", "a hash");
      if (!is_file(path))
        throw InputError(plan_path + ": " + e.pointer() + "/file: " + path +
                         " is gone since the study was submitted; restore it or submit the study again");
      const std::string got = io::file_hash(path);
      if (got != want)
        throw InputError(plan_path + ": " + e.pointer() + "/hash_sha256: " + path + " changed since the study was submitted (" +
                         want + ", now " + got + "); its shards would not match: submit the study again into a new folder");
    }
  }
  if (const auto s = root.find("slurm")) {
    f.slurm.partition = s->string_or("partition", "", "a partition name");
    f.slurm.time_limit = s->string_or("time", "", "an sbatch time limit");
    f.slurm.cpus_per_task = static_cast<int>(s->integer_or("cpus_per_task", 1, 1, 1024));
    f.slurm.ffr_executable = s->string("ffr", "the ffr executable");
  }
  f.num_cases = num_cases(f.study);
  f.shards = num_shards(f.study, f.num_cases);
  return f;
}

StudyFolder submit(const std::string& study_path, const std::string& dir, const SubmitOptions& o,
                   bool overwrite) {
  Study st = load_study(study_path);
  if (o.shard_size > 0) st.shard_size = o.shard_size;
  auto backend = make_backend(o.backend, o.threads);
  if (!overwrite && is_file(dir + "/plan.json")) {
    throw InputError(dir + ": already holds a submitted study (plan.json): use ffr study status, resubmit or collect " +
                     dir + " (resubmit also completes a submission that failed), or submit into a new folder");
  }
  if (o.backend == "slurm" && o.slurm.ffr_executable.empty())
    throw InputError("the Slurm backend needs the path of the ffr executable");
  const std::size_t ncases = num_cases(st);
  if (o.backend == "slurm") {
    // Before anything is written or queued: an array above the cluster's MaxArraySize would be
    // refused by sbatch only after the folder is made.
    const long limit = o.max_array_size >= 0 ? o.max_array_size : slurm_max_array_size();
    check_array_size(st, ncases, num_shards(st, ncases) - 1, limit, "");
  }
  const auto inputs = input_hashes(st);
  io::ensure_directory(dir);
  io::ensure_directory(dir + "/shards");
  // A folder planned for this very study (same hash and shard size) keeps its shards and summary
  // while the shards are re-run (they come out byte-identical), so an interrupted re-run leaves
  // it as it was. A folder of another study (or another version or sharding of this one) loses
  // its summary and shards before the new plan is written: interrupted, it is an incomplete
  // study that collect names as such, never an old summary beside a new plan
  // (docs/hardening.md).
  if (previous_plan_key(dir) != st.hash + "/" + std::to_string(st.shard_size)) {
    const io::InterruptDeferral hold;
    io::remove_file_if_exists(dir + "/summary.json");
    io::remove_file_if_exists(dir + "/summary.md");
    io::remove_file_if_exists(dir + "/cases.csv");
    std::vector<std::string> stale;
    for (const auto& entry : fs::directory_iterator(dir + "/shards")) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("shard-", 0) == 0) stale.push_back(entry.path().string());
    }
    for (const auto& p : stale) io::remove_file_if_exists(p);
  }
  write_plan(st, dir, o, inputs, ncases);
  StudyFolder f = open_study_folder(dir);
  f.slurm = o.slurm;
  std::vector<int> all(static_cast<std::size_t>(f.shards));
  for (int k = 0; k < f.shards; ++k) all[static_cast<std::size_t>(k)] = k;
  if (o.dry_run) {
    if (o.backend == "slurm") write_sbatch_script(study_array(f));
    return f;
  }
  backend->submit(f, all, o.quiet);
  if (o.backend == "local") collect(f.study, f.dir);
  return f;
}

void run_shard(const StudyFolder& f, int shard, int threads) {
  if (shard < 0 || shard >= f.shards) {
    throw InputError("--shard: got " + std::to_string(shard) + "; expected a shard in [0, " +
                     std::to_string(f.shards - 1) + "] of " + f.dir);
  }
  const std::size_t a = f.first_case(shard), b = f.end_case(shard);
  try {
    const std::vector<Case> cases = f.shard_cases(shard);
    const auto rows = run_cases(f.study, cases, 0, cases.size(), threads);
    const std::string text = io::checked_table_text(
        f.shard_file(shard), [&] { return shard_text(f.study, shard, a, b, rows); });
    io::ensure_directory(f.dir + "/shards");
    io::write_file_atomic(f.shard_file(shard), text);
    std::error_code ec;
    fs::remove(f.error_file(shard), ec);
  } catch (const std::exception& e) {
    io::ensure_directory(f.dir + "/shards");
    io::write_file_atomic(f.error_file(shard), std::string(e.what()) + "\n");
    throw;
  }
}

std::vector<ShardStatus> status(const StudyFolder& f) {
  auto sched = make_backend(f.backend, 1)->query(f);
  std::vector<ShardStatus> out;
  for (int k = 0; k < f.shards; ++k) {
    // A shard file is done only if it passes its checks (footer, hash, cases): a truncated,
    // empty, edited or foreign file is a failed shard, to resubmit.
    std::string invalid;
    if (is_file(f.shard_file(k))) {
      try {
        (void)read_shard(f.study, k, f.first_case(k), f.end_case(k), f.shard_file(k));
      } catch (const InputError& e) {
        invalid = e.what();
        if (invalid.rfind(f.dir + "/", 0) == 0) invalid = invalid.substr(f.dir.size() + 1);
        const auto paren = invalid.find(" (a truncated, edited or foreign shard file");
        if (paren != std::string::npos) invalid = invalid.substr(0, paren);
      }
    }
    out.push_back(task_status(f.dir, k, f.shard_file(k), invalid, f.error_file(k), sched));
  }
  return out;
}

std::string format_status(const StudyFolder& f, const std::vector<ShardStatus>& shards) {
  std::size_t done = 0, live = 0;
  std::vector<std::string> missing_cases;
  std::string body;
  for (const auto& s : shards) {
    char head[160];
    std::snprintf(head, sizeof head, "  shard %d (cases %zu-%zu): %s", s.shard, f.first_case(s.shard),
                  f.end_case(s.shard) - 1, shard_state_name(s.state));
    body += head;
    if (!s.job.empty()) body += " [job " + s.job + "]";
    if (!s.detail.empty()) body += ": " + s.detail;
    body += "\n";
    if (s.state == ShardState::kDone) ++done;
    else if (s.state == ShardState::kPending || s.state == ShardState::kRunning) ++live;
    else missing_cases.push_back(std::to_string(f.first_case(s.shard)) + "-" + std::to_string(f.end_case(s.shard) - 1));
  }
  std::string out = "Study " + f.study.name + " in " + f.dir + " (" + f.backend + "): " +
                    std::to_string(f.num_cases) + " cases x " + std::to_string(f.study.variants.size()) +
                    " variants in " + std::to_string(f.shards) + " shards: " + std::to_string(done) +
                    " done, " + std::to_string(live) + " pending or running, " +
                    std::to_string(missing_cases.size()) + " failed or missing\n" + body;
  if (!missing_cases.empty()) {
    std::string list;
    for (const auto& m : missing_cases) list += (list.empty() ? "" : ", ") + m;
    out += "cases without results: " + list + "; rerun them with: ffr study resubmit " + f.dir + "\n";
  } else if (live == 0) {
    out += "complete: merge with: ffr study collect " + f.dir + "\n";
  }
  return out;
}

std::vector<int> resubmit(const StudyFolder& f, int threads, bool quiet) {
  std::vector<int> todo;
  for (const auto& s : status(f))
    if (s.state != ShardState::kDone && s.state != ShardState::kPending && s.state != ShardState::kRunning)
      todo.push_back(s.shard);
  if (todo.empty()) return todo;
  if (f.backend == "slurm") check_array_size(f.study, f.num_cases, todo.back(), slurm_max_array_size(), f.dir);
  for (int k : todo) {
    std::error_code ec;
    fs::remove(f.error_file(k), ec);
    // An invalid shard file is kept beside, for inspection, not merged: the rerun writes anew.
    if (is_file(f.shard_file(k))) fs::rename(f.shard_file(k), f.shard_file(k) + ".rejected", ec);
  }
  make_backend(f.backend, threads)->submit(f, todo, quiet);
  if (f.backend == "local") collect(f.study, f.dir);
  return todo;
}

}  // namespace ffr::study
