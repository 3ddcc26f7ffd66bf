#include "sim/open_loop.hpp"

#include <algorithm>
#include <cmath>

#include "io/errors.hpp"

namespace ffr::sim {

double metrics_step_s(const Scenario& scenario) {
  const double out = scenario.output.step_s;
  return out / std::ceil(out / kMaxMetricsStepS - 1e-9);
}

std::vector<double> sample_times(const Scenario& scenario) {
  const double step = metrics_step_s(scenario), end = scenario.duration_s;
  const double tol = 1e-9 * step;
  std::vector<double> events;
  for (const auto& e : scenario.events) events.push_back(e.time_s);
  std::vector<double> t;
  const long k_max = static_cast<long>(std::floor(end / step + 1e-9));
  for (long k = 0; k <= k_max; ++k) {
    double tk = std::min(static_cast<double>(k) * step, end);
    for (double te : events) {
      if (std::abs(tk - te) <= tol) tk = te;
    }
    t.push_back(tk);
  }
  if (end - t.back() > tol) t.push_back(end);
  t.insert(t.end(), events.begin(), events.end());
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  return t;
}

std::vector<bool> output_rows(const Scenario& scenario, const std::vector<double>& t) {
  std::vector<bool> rows(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double q = t[k] / scenario.output.step_s;
    bool on = std::abs(q - std::round(q)) <= 1e-9 * std::max(1.0, q) || k + 1 == t.size();
    for (const auto& e : scenario.events) on = on || e.time_s == t[k];
    rows[k] = on;
  }
  return rows;
}

OpenLoopResult simulate_open_loop(const model::Model& model, const Scenario& scenario,
                                  const ProgressFn& progress) {
  const int n = model.num_states(), nr = model.num_regions();
  const std::vector<double> t = sample_times(scenario);
  OpenLoopResult result;
  Timeseries& ts = result.series;
  ts.t_s = t;
  ts.in_output = output_rows(scenario, t);
  const Eigen::Index ns = static_cast<Eigen::Index>(t.size());
  ts.outputs.resize(ns, model.C.rows());
  ts.frequency_rate.resize(ns, nr);
  ts.disturbance.resize(ns, nr);

  std::vector<double> event_times;
  for (const auto& e : scenario.events) {
    if (e.region_index < 0 || e.region_index >= nr) {
      throw InputError(scenario.source_file + ": " + e.pointer +
                       ": event region not resolved against the grid");
    }
    event_times.push_back(e.time_s);
  }
  auto next_break = [&](double now) {
    for (double te : event_times) {
      if (te > now) return te;
    }
    return scenario.duration_s;
  };

  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd dp = Eigen::VectorXd::Zero(nr);
  LinearCvode cvode(model.A, scenario.integrator);
  std::size_t next_event = 0;
  bool first = true;
  for (Eigen::Index k = 0; k < ns; ++k) {
    const double tk = t[static_cast<std::size_t>(k)];
    if (!first) {
      try {
        x = cvode.advance(tk);
      } catch (const NumericalError& e) {
        const long j = cvode.failed_state();
        throw NumericalError(
            "simulate: " + std::string(e.what()) +
            (j >= 0 ? " = X[" + std::to_string(j) + "] \"" +
                          model.state_names[static_cast<std::size_t>(j)] + "\""
                    : std::string()) +
            " (" + scenario.source_file +
            "); the run is stopped and nothing is written (raise integrator.max_num_steps or "
            "check the grid's stability)");
      }
    }
    bool changed = first;
    while (next_event < scenario.events.size() && scenario.events[next_event].time_s <= tk) {
      const StepEvent& e = scenario.events[next_event++];
      dp(e.region_index) += e.magnitude_pu;
      changed = true;
    }
    if (changed) {
      cvode.reset(tk, x, model.B_disturbance * dp, std::max(next_break(tk), tk));
      first = false;
    }
    ts.outputs.row(k) = (model.C * x).transpose();
    const Eigen::VectorXd xdot = model.A * x + model.B_disturbance * dp;
    for (int i = 0; i < nr; ++i) {
      ts.frequency_rate(k, i) = xdot(model.regions[static_cast<std::size_t>(i)].frequency_state);
    }
    ts.disturbance.row(k) = dp.transpose();
    if (progress) progress(tk, scenario.duration_s);
  }
  result.stats = cvode.stats();
  return result;
}

}  // namespace ffr::sim
