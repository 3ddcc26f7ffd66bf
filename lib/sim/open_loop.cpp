#include "sim/open_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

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

Divergence find_divergence(const Eigen::Ref<const Eigen::VectorXd>& x,
                           const std::vector<int>& frequency_states, Eigen::Index bounded) {
  Divergence d;
  for (Eigen::Index j = 0; j < x.size(); ++j)
    if (!std::isfinite(x(j))) {
      d.state = j;
      d.value = x(j);
      for (std::size_t i = 0; i < frequency_states.size(); ++i)
        if (frequency_states[i] == j) d.region = static_cast<int>(i);
      return d;
    }
  for (std::size_t i = 0; i < frequency_states.size(); ++i) {
    const Eigen::Index j = frequency_states[i];
    if (std::abs(x(j)) > kMaxFrequencyDeviationPu) {
      d.state = j;
      d.region = static_cast<int>(i);
      d.value = x(j);
      return d;
    }
  }
  for (Eigen::Index j = 0; j < std::min(bounded, x.size()); ++j)
    if (std::abs(x(j)) > kMaxStateMagnitude) {
      d.state = j;
      d.value = x(j);
      return d;
    }
  return d;
}

std::string describe_divergence(const Divergence& d, const std::string& state,
                                const std::string& region, double f0_hz, double t_s) {
  std::string out = "the state " + state;
  if (d.region >= 0) out += " (the frequency deviation of region \"" + region + "\")";
  out += " is " + format_number(d.value);
  if (!std::isfinite(d.value)) return out + " at t = " + format_number(t_s) + " s";
  if (d.region >= 0) {
    char hz[64];
    std::snprintf(hz, sizeof hz, "%.4g", d.value * f0_hz);
    return out + " pu (" + hz + " Hz) at t = " + format_number(t_s) + " s, beyond |df| <= " +
           format_number(kMaxFrequencyDeviationPu) + " pu (half of f0 = " +
           format_number(f0_hz) + " Hz, a frequency no grid reaches): the run diverged";
  }
  return out + " at t = " + format_number(t_s) + " s, beyond |x| <= " +
         format_number(kMaxStateMagnitude) +
         " (six orders of magnitude above the largest disturbance, 1 pu): the run diverged";
}

double count_samples(const Scenario& scenario) {
  const double step = metrics_step_s(scenario);
  return std::floor(scenario.duration_s / step + 1e-9) + 2.0 +
         static_cast<double>(scenario.events.size());
}

void check_run_memory(const Scenario& scenario, double samples, double bytes_per_sample,
                      double extra_bytes, double max_memory_gb, const std::string& what) {
  const double bytes = samples * bytes_per_sample + extra_bytes;
  if (bytes <= max_memory_gb * 1e9) return;
  char line[512];
  std::snprintf(line, sizeof line,
                ": the run would hold %.3g samples (%s) of %.0f bytes each, %.3g GB in all; "
                "the limit is %s GB (fewer samples: a shorter duration_s or longer periods; "
                "or raise the limit with --max-memory-gb)",
                samples, what.c_str(), bytes_per_sample, bytes / 1e9,
                format_number(max_memory_gb).c_str());
  throw InputError(scenario.source_file + line);
}

OpenLoopResult simulate_open_loop(const model::Model& model, const Scenario& scenario,
                                  const ProgressFn& progress, double max_memory_gb) {
  const int n = model.num_states(), nr = model.num_regions();
  {
    // outputs, frequency rate and disturbance per sample, the times and the output flags, and
    // timeseries.csv's text (about 16 characters a number).
    const double cols = model.C.rows() + 2.0 * nr + 2.0;
    char what[160];
    std::snprintf(what, sizeof what, "%s s on a %s s metrics grid",
                  format_number(scenario.duration_s).c_str(),
                  format_number(metrics_step_s(scenario)).c_str());
    check_run_memory(scenario, count_samples(scenario), 8.0 * cols + 16.0 * cols, 0.0,
                     max_memory_gb, what);
  }
  std::vector<int> frequency_states;
  for (const auto& r : model.regions) frequency_states.push_back(r.frequency_state);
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
    if (const Divergence d = find_divergence(x, frequency_states, n)) {
      const std::size_t j = static_cast<std::size_t>(d.state);
      throw NumericalError(
          "simulate: " +
          describe_divergence(d, "X[" + std::to_string(d.state) + "] \"" + model.state_names[j] + "\"",
                              d.region >= 0 ? model.regions[static_cast<std::size_t>(d.region)].name
                                            : std::string(),
                              model.f0_hz, tk) +
          " (" + scenario.source_file +
          "); the run is stopped and nothing is written (an unstable grid: check the grid's "
          "parameters)");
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
