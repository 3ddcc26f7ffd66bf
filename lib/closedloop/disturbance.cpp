#include "closedloop/disturbance.hpp"

#include <algorithm>
#include <cmath>

namespace ffr::closedloop {

double Piecewise::at(double time) const {
  const auto it = std::upper_bound(t.begin(), t.end(), time);
  if (it == t.begin()) return 0.0;
  return v[static_cast<std::size_t>(it - t.begin() - 1)];
}

void Disturbance::at(double t, Eigen::VectorXd& d) const {
  d.setZero();
  for (const auto& p : parts) d(p.region) += p.at(t);
}

Disturbance build_disturbance(const sim::Scenario& s) {
  Disturbance d;
  for (const auto& e : s.events) {
    Piecewise p;
    p.region = e.region_index;
    p.t = {e.time_s};
    p.v = {e.magnitude_pu};
    d.parts.push_back(p);
    d.change_times.push_back(e.time_s);
    d.detectable_events.emplace_back(e.time_s, e.region_index);
  }
  for (const auto& pr : s.pseudorandom) {
    io::SplitMix64 rng(pr.seed);
    Piecewise p;
    p.region = pr.region_index;
    double t = pr.start_s;
    while (t < pr.end_s) {
      const double m = rng.uniform(pr.magnitude_min_pu, pr.magnitude_max_pu);
      const double dur = rng.uniform(pr.duration_min_s, pr.duration_max_s);
      p.t.push_back(t);
      p.v.push_back(-m);  // a load increase of m
      d.change_times.push_back(t);
      d.detectable_events.emplace_back(t, pr.region_index);
      t += dur;
    }
    if (pr.end_s < s.duration_s) {
      p.t.push_back(pr.end_s);
      p.v.push_back(0.0);
      d.change_times.push_back(pr.end_s);
    }
    d.parts.push_back(p);
  }
  for (const auto& nz : s.noise) {
    io::SplitMix64 rng(nz.seed);
    Piecewise p;
    p.region = nz.region_index;
    const double sd = std::sqrt(nz.variance_pu2);
    const long n = static_cast<long>(std::ceil(s.duration_s / nz.step_s - 1e-9));
    for (long k = 0; k < n; ++k) {
      const double t = static_cast<double>(k) * nz.step_s;
      p.t.push_back(t);
      p.v.push_back(sd * rng.normal());
      d.change_times.push_back(t);
    }
    d.parts.push_back(p);
  }
  for (const auto& pf : s.profiles) {
    Piecewise p;
    p.region = pf.region_index;
    for (std::size_t k = 0; k < pf.t_s.size(); ++k) {
      if (pf.t_s[k] > s.duration_s) break;
      p.t.push_back(std::max(0.0, pf.t_s[k]));
      p.v.push_back(pf.dp_pu[k]);
      d.change_times.push_back(std::max(0.0, pf.t_s[k]));
    }
    d.parts.push_back(p);
  }
  std::sort(d.change_times.begin(), d.change_times.end());
  d.change_times.erase(std::unique(d.change_times.begin(), d.change_times.end()),
                       d.change_times.end());
  std::stable_sort(d.detectable_events.begin(), d.detectable_events.end());
  return d;
}

EventDetector::EventDetector(const sim::ControlSpec& control, const model::Model& model,
                             const Eigen::MatrixXd& plant_B_disturbance,
                             const Disturbance& disturbance)
    : control_(control),
      model_(model),
      plant_B_disturbance_(plant_B_disturbance),
      disturbance_(disturbance),
      rng_(control.reinit_seed) {}

bool EventDetector::apply(double now, double tol, const Eigen::VectorXd& dp,
                          const Eigen::VectorXd& dp_prev, Eigen::Ref<Eigen::VectorXd> dp_hat) {
  if (!control_.reinitialize_on_event) return false;
  bool changed = false;
  if (control_.detector == sim::Detector::kOracle) {
    const auto& events = disturbance_.detectable_events;
    while (next_event_ < events.size() && events[next_event_].first <= now + tol) {
      const int reg = events[next_event_].second;
      const double f = rng_.uniform(control_.reinit_fraction_min, control_.reinit_fraction_max);
      dp_hat(reg) = f * dp(reg);
      changed = true;
      ++next_event_;
    }
  } else {
    for (Eigen::Index j = 0; j < dp_hat.size(); ++j) {
      const auto& reg = model_.regions[static_cast<std::size_t>(j)];
      const double step_est =
          2.0 * reg.inertia_h_s * plant_B_disturbance_.row(reg.frequency_state).dot(dp - dp_prev);
      if (std::abs(step_est) >= control_.detector_threshold_pu) {
        dp_hat(j) += step_est;
        changed = true;
      }
    }
  }
  return changed;
}

}  // namespace ffr::closedloop
