#pragma once
/// @file study.hpp
/// Studies `ffr.study/1` (docs/study.md): a parameter sweep over any scenario or grid field, or
/// a Monte Carlo contingency study, each case run with every variant (a base scenario: e.g. the
/// full architecture, PI-AGC, primary only). Cases are planned deterministically (case i's seed
/// is derived from the study seed and i, so a shard rerun alone gives the same bytes), grouped
/// in shards, and their results merged into one table and a summary.
#include <cstdint>
#include <string>
#include <vector>

#include "closedloop/closed_loop.hpp"
#include "io/json_reader.hpp"

namespace ffr::study {

struct Variant {
  std::string name;
  std::string scenario_path;  ///< resolved against the study file's folder
  io::Json scenario;          ///< the parsed base scenario
};

/// One sweep axis: every target (a JSON pointer into the scenario, or into the grid through the
/// scenario's grid_set) takes the same value, for each value in turn.
struct Axis {
  std::string name;
  std::vector<std::pair<std::string, std::string>> targets;  ///< (scenario|grid, pointer)
  std::vector<io::Json> values;
};

struct MonteCarlo {
  std::vector<std::string> regions;  ///< empty: every region of the grid
  double magnitude_min_pu = 0.01, magnitude_max_pu = 0.03;
  double time_min_s = 0.0, time_max_s = 4.0;  ///< event time (the SCADA phase varies with it)
  double second_event_probability = 0.0;
  double second_delay_min_s = 2.0, second_delay_max_s = 10.0;
  bool reinitialize = true;  ///< the seeded oracle re-initialises the estimate on each event
};

struct Study {
  std::string name, file, hash;
  enum class Kind { kSweep, kMonteCarlo } kind = Kind::kSweep;
  std::vector<Variant> variants;
  std::vector<Axis> axes;
  MonteCarlo monte_carlo;
  int count = 0;  ///< Monte Carlo cases
  std::uint64_t seed = 1;
  int shard_size = 10;
  std::vector<std::string> region_names;  ///< of the first variant's grid
};

Study load_study(const std::string& path);

/// One planned case.
struct Case {
  int index = 0;
  std::uint64_t seed = 0;
  std::vector<std::string> labels, values;  ///< the case's columns (axis values or the events)
  /// The edits applied to every variant's scenario document: (JSON pointer, value).
  std::vector<std::pair<std::string, io::Json>> scenario_edits;
};

/// The number of cases, without planning them (a sweep's product, a Monte Carlo count).
std::size_t num_cases(const Study& study);
/// Case i alone (each case depends only on the study and its index): a shard, or the first
/// cases `study plan` prints, never needs the whole list (docs/study.md, "Limits").
Case plan_case(const Study& study, std::size_t i);
/// Cases [first, last) (clamped to the study's cases).
std::vector<Case> plan(const Study& study, std::size_t first, std::size_t last);
/// Every case.
std::vector<Case> plan(const Study& study);
int num_shards(const Study& study, std::size_t num_cases);
/// The cases [first, last) of shard k of a study of n cases.
std::pair<std::size_t, std::size_t> shard_range(const Study& study, std::size_t n, int shard);

/// The per-variant result row of a case (one line of cases.csv).
struct CaseRow {
  int case_index = 0;
  std::string variant;
  std::vector<std::string> values;  ///< the case's columns
  std::string worst_region;
  double worst_min_deviation_hz = 0.0;  ///< the lowest regional min Δf (of worst_region), Hz
  double worst_max_deviation_hz = 0.0;  ///< the highest regional max Δf, Hz
  double max_rocof_hz_per_s = 0.0, effort = 0.0, effort_squared = 0.0;
  double settling_time_s = -1.0;  ///< of the worst region; < 0: not settled
  bool above_ufls = true;
  bool scheduled = false, headroom = false, slew = false, tie = false;
  int failed_qp_solves = 0;
};

/// Runs cases [first, last) with every variant on `threads` threads (results in case order).
std::vector<CaseRow> run_cases(const Study& study, const std::vector<Case>& cases,
                               std::size_t first, std::size_t last, int threads);

/// The header of cases.csv and of every shard file (the case columns from the study itself).
std::string rows_csv_header(const Study& study);
std::string rows_csv_header(const Study& study, const std::vector<Case>& cases);
std::string rows_csv(const std::vector<CaseRow>& rows);
/// Parses rows written by rows_csv (a shard file), checking the header; InputError otherwise.
std::vector<CaseRow> parse_rows_csv(const std::string& text, const std::string& origin,
                                    std::string* header);

/// Shard files (docs/study.md, "Shard files"): the header, the rows of cases [first, last) with
/// every variant, and a footer line
///   #ffr-shard study=HASH shard=K cases=FIRST-LAST rows=N sha256=HASH
/// with the study's hash, the shard, its cases, the row count and the SHA-256 of every byte
/// before the footer. A file cut short has no footer; an edited value changes the hash; a file
/// of another study, shard or sharding names other values.
std::string shard_text(const Study& study, int shard, std::size_t first, std::size_t last,
                       const std::vector<CaseRow>& rows);
/// Reads and checks the shard file `path` against the footer, the study's header and the
/// cases and variants it must hold, in order; InputError naming the file and what is wrong.
std::vector<CaseRow> read_shard(const Study& study, int shard, std::size_t first, std::size_t last,
                                const std::string& path);

/// The summary over every case: per variant the share above UFLS, min deviation, settling and effort
/// distributions and the violation counts (markdown text and JSON).
std::string summary_markdown(const Study& study, const std::vector<CaseRow>& rows);
io::Json summary_json(const Study& study, const std::vector<CaseRow>& rows);

/// Merges out_dir/shards/*.csv into out_dir/cases.csv, summary.md and summary.json. Throws
/// InputError naming the missing cases if a shard is missing or invalid (read_shard): a partial
/// summary is never written.
void collect(const Study& study, const std::string& out_dir);

}  // namespace ffr::study
