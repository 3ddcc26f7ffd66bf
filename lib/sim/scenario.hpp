#pragma once
/// @file scenario.hpp
/// The scenario description `ffr.scenario/1` (docs/scenario.md): which grid, which events, how
/// long, the integrator tolerances and the output options.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "io/json_reader.hpp"
#include "sim/cvode_integrator.hpp"

namespace ffr::sim {

/// A step in the power imbalance of one region: ΔP_region += magnitude_pu at time_s.
/// magnitude_pu is generation minus load, pu of the region base: a load increase is negative.
struct StepEvent {
  std::string region;
  int region_index = -1;  ///< resolved against the grid by the caller
  double time_s = 0.0;
  double magnitude_pu = 0.0;
  std::string pointer;  ///< JSON pointer of the event in the scenario file, for messages
};

struct OutputOptions {
  double step_s = 0.01;                  ///< sample period of timeseries.csv
  double rocof_window_s = 0.5;           ///< averaging window of the grid-code RoCoF
  double settling_band_fraction = 0.02;  ///< settling band, fraction of |nadir|
};

/// Multilevel pseudorandom load steps in one region (paper Sec. VI): from start_s, the level
/// ΔP = −m is held for a duration d, m ~ U(magnitude range), d ~ U(duration range), seeded.
struct PseudorandomSpec {
  std::string region;
  int region_index = -1;
  double start_s = 0.0, end_s = 0.0;  ///< end_s: the level returns to 0 (default: the run end)
  double magnitude_min_pu = 0.0, magnitude_max_pu = 0.04;
  double duration_min_s = 2.0, duration_max_s = 8.0;
  std::uint64_t seed = 1;
  std::string pointer;
};

/// Gaussian load noise in one region: ΔP += n_k on [k step, (k+1) step), n_k ~ N(0, variance).
struct NoiseSpec {
  std::string region;
  int region_index = -1;
  double variance_pu2 = 0.0;
  double step_s = 0.1;
  std::uint64_t seed = 1;
  std::string pointer;
};

/// A CSV profile of ΔP for one region: columns t_s, dp_pu, held from each time to the next.
struct ProfileSpec {
  std::string region, file;
  int region_index = -1;
  std::vector<double> t_s, dp_pu;
  std::string pointer;
};

/// One assignment to the grid document before it is parsed (a sweep over any grid field):
/// the value at JSON pointer `pointer` is replaced by `value` (it must exist).
struct GridSet {
  std::string pointer;
  io::Json value;
  /// Where the value came from, for messages: "s.json: /grid_set/0/value", or what a study's
  /// edit names ("study.json: /sweep/axes/0/values/2").
  std::string source;
  /// The origin note of the entry itself ("" in the scenario's own grid_set).
  std::string entry_note;
};

/// The shortest PI-AGC dispatch period (s): the metrics grid step of a run (kMaxMetricsStepS), so
/// that the dispatches never outnumber the samples (real AGC cycles are 2-6 s).
inline constexpr double kMinAgcPeriodS = 0.01;

enum class Secondary { kNone, kMpc, kPiAgc };
enum class Propagator { kZeroOrderHold, kCvode };
enum class Detector { kOracle, kRocof };

// ---- Remark 3 hand-over (Remark 3) ------------------------------------------------------------
/// The deadband on primary regulation (`control.deadband`, docs/closed_loop.md §6): the primary
/// filters' input is e_i = −Δf_i while region i is engaged (step type) or e_i = −(Δf_i − s b)
/// (non-step: continuous at the band edge, s the sign of Δf_i), and 0 while it is not. A region
/// disengages when |Δf_i| falls to b and re-engages when |Δf_i| reaches b + h, no sooner than
/// `min_dwell_s` after it disengaged.
struct DeadbandSpec {
  bool present = false;
  bool step = true;            ///< "type": "step" (the Remark's) or "non_step"
  double band_hz = 0.0;        ///< b, the half-width
  double hysteresis_hz = 0.0;  ///< h: re-engagement at |Δf| = b + h
  double min_dwell_s = 0.0;    ///< shortest time disengaged before re-engaging
};
/// The supervisor that hands the final recovery to the MPC (`control.handover`): at a SCADA
/// instant, after some |Δf_i| has exceeded b + margin, once every |Δf_i| ≤ b + margin at
/// `confirm_instants` consecutive instants, primary regulation is switched off everywhere
/// (its output moved into the MPC setpoint, bumpless) and the MPC continues with `controller`,
/// designed without primary in its prediction.
struct HandoverSpec {
  bool present = false;
  std::string controller_path;  ///< ffr.controller/1 with primary_in_prediction false
  double margin_hz = 0.0;
  int confirm_instants = 1;
};

/// The closed-loop part of a scenario (docs/scenario.md §5); absent: the open-loop run.
struct ControlSpec {
  bool present = false;
  bool primary = false;
  std::string primary_path;     ///< ffr.primary/1, resolved against the scenario's folder
  Secondary secondary = Secondary::kNone;
  std::string controller_path;  ///< ffr.controller/1 (MPC; and the limits for the metrics)
  double first_instant_s = 1.0; ///< first SCADA instant (MPC solve or AGC dispatch)
  double agc_period_s = 4.0;
  double agc_integral_gain = 0.1;  ///< K_I, 1/s (when !agc_gain_rule)
  /// K_I,i from the gain rule (closedloop/pi_agc.hpp): `integral_gain_per_s` absent or "rule".
  bool agc_gain_rule = true;
  /// Run an AGC loop whose sampled-data spectral radius is above 1 (`agc.allow_unstable`).
  bool agc_allow_unstable = false;
  std::string backend = "goldfarb-idnani";
  /// ΔP̂(0) per region (region name -> pu), the rest 0.
  std::vector<std::pair<std::string, double>> initial_disturbance;
  std::string initial_disturbance_pointer;
  bool reinitialize_on_event = false;
  Detector detector = Detector::kOracle;  ///< oracle (seeded fraction) or the RoCoF jump
  double detector_threshold_pu = 0.005;     ///< smallest step the RoCoF detector acts on
  double reinit_fraction_min = 0.8, reinit_fraction_max = 0.9;
  std::uint64_t reinit_seed = 1;
  Propagator propagator = Propagator::kZeroOrderHold;
  double effort_window_s = 30.0;
  DeadbandSpec deadband;  ///< Remark 3 hand-over
  HandoverSpec handover;  ///< Remark 3 hand-over
};

struct Scenario {
  std::string name;
  std::string source_file;
  std::string source_hash;
  std::string grid_path;  ///< resolved relative to the scenario file's folder
  double duration_s = 30.0;
  std::vector<StepEvent> events;  ///< sorted by time
  IntegratorOptions integrator;
  OutputOptions output;
  std::vector<PseudorandomSpec> pseudorandom;
  std::vector<NoiseSpec> noise;
  std::vector<ProfileSpec> profiles;
  std::vector<GridSet> grid_set;
  ControlSpec control;
};

/// Loads and validates a scenario file (event regions are checked against the grid by
/// resolve_events). Throws InputError naming file, pointer, value and expectation.
Scenario load_scenario(const std::string& path);
/// The same from a document (a study's edited copy of a scenario): relative paths resolve
/// against `path`'s folder and messages name `path`; the hash is that of the document's text.
/// `origins` (may be null) names where edited values came from (io::Origins): complaints about
/// them, and about the grid values a grid_set entry of theirs sets, name it.
Scenario load_scenario_document(const io::Json& doc, const std::string& path,
                                const io::Origins* origins = nullptr);

/// Reads a profile's CSV (header t_s,dp_pu; increasing times; |dp| <= 1).
void read_profile_csv(ProfileSpec& profile);

/// The grid document with the scenario's grid_set applied (throws InputError naming the
/// scenario's pointer if a target does not exist). When `origins` is given, each value set is
/// added to it with its source, for model::parse_grid's messages.
io::Json patched_grid_document(const Scenario& scenario, io::Origins* origins = nullptr);

/// Sets each event's region_index from `region_names`; throws InputError naming the scenario
/// file, the event's pointer and the known regions if a region is unknown.
void resolve_events(Scenario& scenario, const std::vector<std::string>& region_names);

}  // namespace ffr::sim
