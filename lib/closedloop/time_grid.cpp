#include "closedloop/time_grid.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "sim/open_loop.hpp"

namespace ffr::closedloop {
namespace {

// first + j period for j = 0.. while within the duration (the last clamped onto it).
std::vector<double> instants(double first, double period, double duration) {
  std::vector<double> out;
  for (long j = 0;; ++j) {
    const double t = first + static_cast<double>(j) * period;
    if (t > duration + 1e-9) break;
    out.push_back(std::min(t, duration));
  }
  return out;
}

}  // namespace

TimeGrid make_time_grid(const sim::Scenario& s, const Disturbance& dist, double scada_period_s,
                        double move_period_s) {
  TimeGrid g;
  const double first = s.control.first_instant_s;
  if (scada_period_s > 0.0) {
    g.scada = instants(first, scada_period_s, s.duration_s);
    g.moves = move_period_s > 0.0 ? instants(first, move_period_s, s.duration_s) : g.scada;
  }
  std::vector<double>& t = g.t;
  t = sim::sample_times(s);
  const double step = sim::metrics_step_s(s);
  g.tolerance = 1e-9 * step;
  // Each breakpoint snaps the first sample at or after te - tolerance onto itself if that sample
  // is within the tolerance, else is inserted: the samples are the metrics grid (t, sorted) and
  // the breakpoints inserted so far (a set), so that this takes O(n log n), not one vector
  // insertion per breakpoint.
  std::set<double> added;
  auto add = [&](double te) {
    const auto it = std::lower_bound(t.begin(), t.end(), te - g.tolerance);
    const auto jt = added.lower_bound(te - g.tolerance);
    const bool from_grid = it != t.end() && (jt == added.end() || *it <= *jt);
    if (from_grid && std::abs(*it - te) <= g.tolerance) {
      *it = te;
    } else if (!from_grid && jt != added.end() && std::abs(*jt - te) <= g.tolerance) {
      added.erase(jt);
      added.insert(te);
    } else if (te <= s.duration_s) {
      added.insert(te);
    }
  };
  for (double te : dist.change_times) add(te);
  for (double te : g.moves) add(te);
  t.insert(t.end(), added.begin(), added.end());
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  auto snap = [&](std::vector<double>& v) {
    for (double& x : v) {
      const auto it = std::lower_bound(t.begin(), t.end(), x - g.tolerance);
      if (it != t.end() && std::abs(*it - x) <= g.tolerance) x = *it;
    }
  };
  snap(g.scada);
  snap(g.moves);
  g.in_output = sim::output_rows(s, t);
  return g;
}

}  // namespace ffr::closedloop
