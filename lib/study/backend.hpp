#pragma once
/// @file backend.hpp
/// Where a study's shards run (docs/study.md, "Backends"). A study folder holds plan.json,
/// written once when the study is submitted: the study file and its hash, the shard size, the
/// hash of every input the cases read (variant scenarios, grid, primary.json, controller.json,
/// made once before submission and shared by every task) and the backend's settings. The
/// shards write shards/shard-NNNNN.csv atomically (or shards/shard-NNNNN.error with the failing
/// case and its message); collect merges them into the same summary files whichever backend
/// ran them.
///
/// Backends: "local" runs the shards on this machine's threads at once; "slurm" writes an sbatch
/// script for a job array (one array task per shard) and submits it with `sbatch --parsable`,
/// recording the job ids in slurm/jobs.json; status then asks squeue and sacct. ffr has no
/// scheduler of its own.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "study/study.hpp"

namespace ffr::study {

struct SlurmOptions {
  std::string partition;       ///< empty: the cluster's default partition
  std::string time_limit;      ///< sbatch --time (e.g. "10:00"); empty: the partition's default
  int cpus_per_task = 1;       ///< also the worker threads of each task
  std::string ffr_executable;  ///< absolute path of the ffr the tasks run (a shared filesystem)
};

struct SubmitOptions {
  std::string backend = "local";  ///< local | slurm
  int threads = 1;                ///< local backend: worker threads
  int shard_size = 0;             ///< 0: the study file's
  SlurmOptions slurm;
  bool dry_run = false;  ///< slurm: write the script and plan, do not call sbatch
  bool quiet = false;
  /// slurm: the cluster's MaxArraySize (array indices 0 to MaxArraySize - 1); -1: read it from
  /// `scontrol show config`; 0: unknown, not checked.
  long max_array_size = -1;
};

/// MaxArraySize from the text `scontrol show config` prints ("MaxArraySize = 1001"); 0 if the
/// text has none.
long parse_max_array_size(const std::string& scontrol_show_config);
/// The cluster's MaxArraySize by `scontrol show config`; 0 if scontrol cannot tell.
long slurm_max_array_size();
/// Refuses (InputError, nothing submitted) an array whose highest index, `max_index`, is not
/// below the cluster's MaxArraySize `limit` (0: no check), naming the shards, the limit and the
/// shard size that would fit.
void check_array_size(const Study& study, std::size_t num_cases, int max_index, long limit,
                      const std::string& what);
/// What a job array holds, for check_array_size's message ("study NAME: 8 shards of 5 cases").
struct ArrayItems {
  std::string kind;   ///< "study", "assessment": also "submit the KIND again"
  std::string name;
  std::string items;  ///< "cases", "contingencies"
  int shard_size = 1;
  std::size_t count = 0;
};
void check_array_size(const ArrayItems& what, int max_index, long limit, const std::string& dir);

/// An opened study folder: the study as planned (the shard size of plan.json), its number of
/// cases (each shard plans its own: a folder of 1e7 cases opens at once), and the backend
/// recorded at submission.
struct StudyFolder {
  std::string dir;
  std::string backend;
  Study study;
  std::size_t num_cases = 0;
  int shards = 0;
  SlurmOptions slurm;

  std::vector<Case> shard_cases(int shard) const;  ///< the cases of the shard, planned now

  std::size_t first_case(int shard) const;
  std::size_t end_case(int shard) const;  ///< one past the last case of the shard
  std::string shard_file(int shard) const;
  std::string error_file(int shard) const;
};

/// Opens DIR/plan.json and checks that the study file and every recorded input still have
/// the hashes they had at submission (InputError naming the file and what to do otherwise).
StudyFolder open_study_folder(const std::string& dir);

enum class ShardState { kDone, kPending, kRunning, kFailed, kCancelled, kTimeout, kMissing };
const char* shard_state_name(ShardState s);

struct ShardStatus {
  int shard = 0;
  ShardState state = ShardState::kMissing;
  std::string job;     ///< the scheduler's id of the task (e.g. "12_3"); empty if none
  std::string detail;  ///< the output file, the error, or the scheduler's reason
};

/// DIR/shards/shard-NNNNN.EXT: a shard's file (csv, json, error).
std::string shard_path(const std::string& dir, int shard, const char* ext);
/// The exit status of `status`: 0 complete, 3 some shard pending or running, 4 else (failed or
/// missing shards).
int status_exit_code(const std::vector<ShardStatus>& shards);
/// What `resubmit` prints: the shards resubmitted (or that there was nothing to do), then that
/// they were collected (local) or the status command to follow them with.
std::string resubmit_report(const std::string& what, const std::string& status_command, const std::string& dir,
                            const std::vector<int>& shards, bool collected);

/// A Slurm job array kept in DIR/slurm/: the script (DIR/slurm/SCRIPT), every submission
/// (DIR/slurm/jobs.json) and each task's log (DIR/slurm/logs/shard-K.job-J.out). The plumbing of
/// the slurm backend, shared by ffr study and ffr assess: one array task per shard.
struct JobArray {
  std::string dir;
  std::string job_name;     ///< sbatch --job-name
  std::string script_file;  ///< the script's name in DIR/slurm/
  std::string comment;      ///< lines written as "# ..." after the shebang
  int tasks = 0;            ///< the array 0 to tasks - 1
  SlurmOptions slurm;
  std::string command;      ///< what each task execs; "$SLURM_ARRAY_TASK_ID" is the shard
};
std::string sbatch_script(const JobArray& a);
/// Writes the script (and DIR/slurm/logs).
void write_sbatch_script(const JobArray& a);
/// Submits the array tasks `tasks` with `sbatch --parsable` (writing the script first if it is
/// missing), records the submission in jobs.json and returns the job id. RuntimeError if sbatch
/// fails or prints no job id.
std::string submit_job_array(const JobArray& a, const std::vector<int>& tasks);
/// What sacct and squeue know of every task of every submission recorded in DIR/slurm/jobs.json
/// (later submissions override earlier ones).
std::map<int, ShardStatus> query_job_array(const std::string& dir);
/// Shard k's state: done if `result_file` exists and `invalid` is empty (the owner's reason why
/// the file is not acceptable); else pending/running as the scheduler says; else failed with
/// the invalid file, the `error_file`, or the scheduler's state and the task's log; else missing.
ShardStatus task_status(const std::string& dir, int k, const std::string& result_file, const std::string& invalid,
                        const std::string& error_file, const std::map<int, ShardStatus>& sched);

/// One backend. query() returns what the scheduler knows of each shard (by shard index);
/// the shard files are read by status(), not by the backend.
class Backend {
 public:
  virtual ~Backend() = default;
  virtual void submit(const StudyFolder& folder, const std::vector<int>& shards, bool quiet) = 0;
  virtual std::map<int, ShardStatus> query(const StudyFolder& folder) = 0;
};

/// "local" (threads: worker threads) or "slurm". InputError for any other name.
std::unique_ptr<Backend> make_backend(const std::string& name, int threads);

/// Plans STUDY into the new folder DIR (refused if DIR already holds a plan, unless
/// `overwrite`), checks that every variant's artifacts load, writes plan.json and submits every
/// shard. The local backend then collects; the Slurm backend returns once sbatch accepted the
/// array.
StudyFolder submit(const std::string& study_path, const std::string& dir, const SubmitOptions& o,
                   bool overwrite);

/// Runs one shard in-process: writes its shard file atomically, or on failure its .error file
/// (the failing case, variant and message) and rethrows.
void run_shard(const StudyFolder& folder, int shard, int threads);

/// Every shard's state: done if its file exists; otherwise what the backend says (pending,
/// running, cancelled, timed out, failed), the shard's .error file, or missing.
std::vector<ShardStatus> status(const StudyFolder& folder);
std::string format_status(const StudyFolder& folder, const std::vector<ShardStatus>& shards);

/// Resubmits the shards that are failed, cancelled, timed out or missing (not those pending or
/// running); returns them (empty: nothing to do). The local backend runs them and collects.
std::vector<int> resubmit(const StudyFolder& folder, int threads, bool quiet);

/// Quotes `s` for a POSIX shell (single quotes).
std::string shell_quote(const std::string& s);

}  // namespace ffr::study
