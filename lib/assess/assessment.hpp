#pragma once
/// @file assessment.hpp
/// `ffr assess` (docs/assess.md): a grid-code assessment of frozen designs. A contingency set
/// (by default each region's dimensioning incident alone, ΔP = −incident at t = 0, plus listed
/// scenario files) is run in closed loop on the full-order plant for each controller variant
/// (full architecture = primary + MPC, primary only, PI-AGC), and every run is judged against the
/// grid code (assess/checks.hpp: UFLS, over-frequency, RoCoF over the code's window, recovery
/// into the band) and the operating limits (headroom, slew, scheduled power, tie-lines, QP
/// solves). A run that diverges, is refused at set-up or fails a QP solve is FAILED, never passed.
#include <string>
#include <vector>

#include "assess/checks.hpp"
#include "io/json_reader.hpp"

namespace ffr::assess {

enum class Mode { kFull, kPrimaryOnly, kPiAgc };

struct Variant {
  std::string name;
  Mode mode = Mode::kFull;
  io::Json agc;           ///< the scenario's control/agc block (PI-AGC); null: the defaults
  bool required = false;  ///< --require-pass judges the required variants
};

struct Contingency {
  std::string name, source;  ///< source: "dimensioning incident of REGION" or the scenario file
  io::Json scenario;         ///< the scenario document (paths absolute), before the variant's control
  /// The scenario file (a listed scenario), or what messages about a generated incident name
  /// (every path in `scenario` is absolute).
  std::string scenario_path;
  bool from_file = false;  ///< a listed scenario file
  double last_incident_s = 0.0;  ///< the last step event: the recovery clock starts there
  double duration_s = 0.0;
  std::string controller_path;  ///< this contingency's controller ("": the assessment's)
};

struct Assessment {
  std::string name, file, hash;
  std::string grid_path, primary_path, controller_path;  ///< absolute; controller may be empty
  std::vector<Variant> variants;
  std::vector<Contingency> contingencies;
  Limits limits;
  std::string limits_source;
  double first_instant_s = 1.0;
  int threads = 0;  ///< 0: the machine's cores
  std::string backend = "local";
};

/// What the command line adds to or overrides in the assessment file (empty: the file's).
struct Overrides {
  std::string grid, primary, controller;
  std::vector<std::string> scenarios;  ///< appended to the file's
  std::vector<std::string> variants;   ///< names among full, primary-only, pi-agc
  double duration_s = 0.0;             ///< 0: the rule
  bool no_incidents = false;
  int threads = 0;
};

/// Loads `path` (ffr.assessment/1; "" for flags alone) and the flags, builds the contingency set
/// and checks that the artifacts load and belong together. InputError (file, pointer, value,
/// expectation) on bad input.
Assessment load_assessment(const std::string& path, const Overrides& flags);

/// One run: contingency × variant.
struct RunVerdict {
  std::string contingency, variant;
  bool ran = false;      ///< the run completed (not diverged, not refused)
  std::string failure;   ///< why it did not complete (ran = false)
  std::vector<RegionAssessment> regions;
  std::vector<Check> constraints;  ///< headroom, slew, scheduled power per region; tie-lines; QP
  int mpc_solves = 0, failed_qp_solves = 0;
  bool passed = false;   ///< ran, and every check passed
  io::Json scenario;     ///< the scenario document the run was (the same run by ffr simulate)
  /// The worst region's Δf (Hz), thinned to at most ~800 points, for the figure.
  std::vector<double> trace_t_s, trace_df_hz;
  std::string trace_region;
};

/// Runs every contingency × variant on `threads` threads (results in that order).
std::vector<RunVerdict> run_assessment(const Assessment& a, int threads, bool progress);
/// The same for the contingencies [first, last) alone (a shard of an assessment folder).
std::vector<RunVerdict> run_assessment(const Assessment& a, int threads, bool progress, std::size_t first,
                                       std::size_t last);

/// One run as the runs[] entries of assessment.json; with `with_trace` also its contingency and
/// its figure trace (a shard file of an assessment folder: docs/assess.md).
io::Json run_json(const RunVerdict& r, bool with_trace);
/// The inverse of run_json(r, true); InputError naming `origin` if `j` is not one.
RunVerdict run_from_json(const io::Json& j, const std::string& origin);
/// The files an assessment reads (the file itself, the grid, the artifacts, listed scenarios
/// and their controllers), each once, absolute.
std::vector<std::string> assessment_inputs(const Assessment& a);

io::Json report_json(const Assessment& a, const std::vector<RunVerdict>& runs);
std::string report_markdown(const Assessment& a, const std::vector<RunVerdict>& runs);
std::string report_svg(const Assessment& a, const std::vector<RunVerdict>& runs);
/// The verdict table the terminal prints (contingency × variant).
std::string verdict_table(const Assessment& a, const std::vector<RunVerdict>& runs);
/// Every run of a required variant passed.
bool required_passed(const Assessment& a, const std::vector<RunVerdict>& runs);

}  // namespace ffr::assess
