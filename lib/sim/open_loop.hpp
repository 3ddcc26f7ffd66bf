#pragma once
/// @file open_loop.hpp
/// Open-loop simulation (no IBR support, u = 0) of the full-order model under step events,
/// integrated by CVODE and re-initialised at every event (paper Sec. III-C, Fig. 2).
#include <Eigen/Dense>
#include <functional>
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

/// Runs the scenario on the model (the scenario's events must be resolved). Throws
/// NumericalError if CVODE fails.
OpenLoopResult simulate_open_loop(const model::Model& model, const Scenario& scenario,
                                  const ProgressFn& progress = {});

}  // namespace ffr::sim
