#pragma once
/// @file assessment_folder.hpp
/// `ffr assess --backend slurm` (docs/assess.md, "On a Slurm cluster"): an assessment planned
/// into a folder and run as a Slurm job array through the study machinery's job-array plumbing
/// (study/backend.hpp), one array task per shard of contingencies (each with every variant).
///
///   DIR/plan.json                 ffr.assessment-plan/1: the assessment file and its hash, the
///                                 command-line flags, the contingencies and variants, the shard
///                                 size, the hash of every input, the Slurm settings
///   DIR/shards/shard-NNNNN.json   ffr.assessment-shard/1: the shard's runs (run_json with the
///                                 trace), written atomically, with an SHA-256 of the runs;
///                                 or shard-NNNNN.error with the failure
///   DIR/slurm/                    assess.sbatch, jobs.json, logs/
///   DIR/assessment.{json,md,svg}  written by collect once every shard is in: the same bytes
///                                 as `ffr assess` on local threads
#include <string>
#include <vector>

#include "assess/assessment.hpp"
#include "study/backend.hpp"

namespace ffr::assess {

struct FolderOptions {
  int shard_size = 1;  ///< contingencies per array task
  study::SlurmOptions slurm;
  bool dry_run = false;  ///< write the plan and the script, do not call sbatch
  bool quiet = false;
  long max_array_size = -1;  ///< as study::SubmitOptions
};

struct AssessmentFolder {
  std::string dir, plan_file;
  Assessment assessment;
  Overrides flags;  ///< the flags the assessment was planned with (paths absolute)
  int shard_size = 1, shards = 0;
  study::SlurmOptions slurm;

  std::size_t first(int shard) const;  ///< the shard's first contingency
  std::size_t end(int shard) const;    ///< one past its last
  std::string shard_file(int shard) const;
  std::string error_file(int shard) const;
  study::JobArray job_array() const;
};

/// Plans the assessment (`path`, `flags`: as load_assessment) into the new folder DIR (refused if
/// DIR holds a plan already) and submits every shard to Slurm (unless dry_run).
AssessmentFolder submit_assessment(const std::string& path, const Overrides& flags, const std::string& dir,
                                   const FolderOptions& o);
/// Opens DIR/plan.json: reloads the assessment with the recorded flags and checks that every
/// input still has its recorded hash and that the contingencies and variants are those planned
/// (InputError naming the file and what to do otherwise).
AssessmentFolder open_assessment_folder(const std::string& dir);
/// Runs shard k in-process and writes its shard file (or, failing, its .error file and rethrows).
void run_assessment_shard(const AssessmentFolder& f, int shard, int threads, bool progress);
/// Every shard's state (done only if its shard file passes its checks).
std::vector<study::ShardStatus> assessment_status(const AssessmentFolder& f);
std::string format_assessment_status(const AssessmentFolder& f, const std::vector<study::ShardStatus>& s);
/// Resubmits the shards that failed, were cancelled or timed out, or are missing; returns them.
std::vector<int> resubmit_assessment(const AssessmentFolder& f, bool quiet);
/// Every run, in contingency × variant order, from the shard files. InputError naming the
/// contingencies without results (and the resubmit command) if any shard is missing or invalid.
std::vector<RunVerdict> collect_runs(const AssessmentFolder& f);

}  // namespace ffr::assess
