#pragma once
/// @file open_loop.hpp
/// Open-loop simulation (no IBR support, u = 0) of the full-order model under step events,
/// integrated by CVODE and re-initialised at every event (paper Sec. III-C, Fig. 2).
#include <Eigen/Dense>
#include <functional>
#include <string>
#include <vector>

#include "model/model_builder.hpp"
#include "sim/cvode_integrator.hpp"
#include "sim/scenario.hpp"

namespace ffr::sim {

/// Metrics are computed on samples at most this far apart, whatever the output step.
inline constexpr double kMaxMetricsStepS = 0.01;

struct Timeseries {
  std::vector<double> t_s;         ///< sample times: a grid of at most kMaxMetricsStepS containing
                                   ///< the output grid, plus every event time and the end
  std::vector<bool> in_output;     ///< samples written to timeseries.csv (output grid, events, end)
  Eigen::MatrixXd outputs;         ///< num_samples x num_outputs: y = C x (pu)
  Eigen::MatrixXd frequency_rate;  ///< num_samples x num_regions: dΔf_i/dt = (A x + B_d ΔP)_i,
                                   ///< exact (pu/s), just after any event at that time
  Eigen::MatrixXd disturbance;     ///< num_samples x num_regions: ΔP in force (pu)
};

struct OpenLoopResult {
  Timeseries series;
  IntegratorStats stats;
};

/// The bounds of a state that a run can physically reach (docs/hardening.md §6). A linear loop
/// that leaves them has diverged: the run is stopped (NumericalError) and nothing is written.
///  - a region's frequency deviation: |Δf| <= f0/2 (0.5 pu); no grid runs at half its frequency
///    (UFLS acts within 1-2 Hz, generators trip within a few Hz);
///  - every other state of the plant, the primary filters and the observer: |x| <= 1e6 (in the
///    state's unit, pu or pu-scaled), six orders of magnitude above the largest disturbance a
///    scenario can apply (1 pu): a state that far out grows without bound.
/// Non-finite values are divergence too.
inline constexpr double kMaxFrequencyDeviationPu = 0.5;
inline constexpr double kMaxStateMagnitude = 1e6;

/// The first state beyond its bound: `state` (-1: none), the region when it is a region's Δf.
struct Divergence {
  Eigen::Index state = -1;
  int region = -1;
  double value = 0.0;
  explicit operator bool() const { return state >= 0; }
};

/// Checks x: the regions' Δf (x(frequency_states[i]), pu) against kMaxFrequencyDeviationPu,
/// then x's first `bounded` entries against kMaxStateMagnitude, then every entry for finiteness.
/// A non-finite entry is reported before a finite one beyond its bound.
Divergence find_divergence(const Eigen::Ref<const Eigen::VectorXd>& x,
                           const std::vector<int>& frequency_states, Eigen::Index bounded);

/// The message of a divergence: "the state <state> ... is <value> at t = <t> s, beyond <bound>:
/// <cause>" (the caller adds the scenario and what to check). `state` is the state's
/// description (e.g. `X[0] "Central.df"`), `region` the region's name (Δf states).
std::string describe_divergence(const Divergence& d, const std::string& state,
                                const std::string& region, double f0_hz, double t_s);

/// Called with (t reached, t_end) as the run advances.
using ProgressFn = std::function<void(double, double)>;

/// The metrics grid step: output.step_s divided into the fewest equal parts no longer than
/// kMaxMetricsStepS, so that the output grid is part of it.
double metrics_step_s(const Scenario& scenario);

/// Sample times: k·metrics_step_s for k = 0.. up to duration, the duration itself, and every
/// event time (a grid point within 1e-9 step of an event is replaced by the event time).
std::vector<double> sample_times(const Scenario& scenario);

/// Which of the samples `t` are written to timeseries.csv: those on the output grid
/// (output.step_s, within 1e-9 relative), the event times and the last sample.
std::vector<bool> output_rows(const Scenario& scenario, const std::vector<double>& t);

/// The memory a run of `samples` samples holds at most (the default limit of `simulate`,
/// `--max-memory-gb`): beyond it the run is refused before anything is allocated.
inline constexpr double kDefaultMaxRunMemoryGb = 2.0;

/// The number of samples of sample_times(scenario), counted without forming them.
double count_samples(const Scenario& scenario);

/// Throws InputError if a run of `samples` samples of `bytes_per_sample` bytes each (and
/// `extra_bytes`) exceeds `max_memory_gb`; the message names the scenario, the samples, the
/// memory, the limit and the fix.
void check_run_memory(const Scenario& scenario, double samples, double bytes_per_sample,
                      double extra_bytes, double max_memory_gb, const std::string& what);

/// Runs the scenario on the model (the scenario's events must be resolved). Throws
/// InputError if the run would exceed `max_memory_gb` (before allocating), NumericalError if
/// CVODE fails or the state leaves the bounds above (kMaxFrequencyDeviationPu,
/// kMaxStateMagnitude).
OpenLoopResult simulate_open_loop(const model::Model& model, const Scenario& scenario,
                                  const ProgressFn& progress = {},
                                  double max_memory_gb = kDefaultMaxRunMemoryGb);

}  // namespace ffr::sim
