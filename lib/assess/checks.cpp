#include "assess/checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace ffr::assess {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

Check make_check(std::string name, std::string unit, double limit) {
  Check c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.limit = limit;
  return c;
}

[[noreturn]] void bad(const std::string& what) {
  throw std::invalid_argument("assess_region: " + what);
}

void validate(const std::string& region, const std::vector<double>& t,
              const std::vector<double>& f, double last_incident_s, const Limits& l) {
  const std::string r = "region '" + region + "': ";
  if (t.size() != f.size())
    bad(r + "t_s has " + std::to_string(t.size()) + " samples and df_hz " +
        std::to_string(f.size()) + "; expected the same number");
  if (t.size() < 2) bad(r + "got " + std::to_string(t.size()) + " samples; expected at least 2");
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k]) || !std::isfinite(f[k]))
      bad(r + "sample " + std::to_string(k) + " (t = " + num(t[k]) + " s, df = " + num(f[k]) +
          " Hz) is not finite");
    if (k > 0 && !(t[k] > t[k - 1]))
      bad(r + "t_s[" + std::to_string(k) + "] = " + num(t[k]) + " s after t_s[" +
          std::to_string(k - 1) + "] = " + num(t[k - 1]) + " s; expected increasing times");
  }
  auto require = [&](bool ok, const char* name, double v, const char* expected) {
    if (!ok) bad(std::string(name) + " = " + num(v) + "; expected " + expected);
  };
  require(std::isfinite(l.ufls_deviation_hz) && l.ufls_deviation_hz < 0,
          "ufls_deviation_hz", l.ufls_deviation_hz, "a finite number < 0 (Hz)");
  require(std::isfinite(l.over_frequency_deviation_hz) && l.over_frequency_deviation_hz > 0,
          "over_frequency_deviation_hz", l.over_frequency_deviation_hz, "a finite number > 0 (Hz)");
  require(std::isfinite(l.rocof_limit_hz_per_s) && l.rocof_limit_hz_per_s > 0,
          "rocof_limit_hz_per_s", l.rocof_limit_hz_per_s, "a finite number > 0 (Hz/s)");
  require(std::isfinite(l.rocof_window_s) && l.rocof_window_s > 0, "rocof_window_s",
          l.rocof_window_s, "a finite number > 0 (s)");
  require(std::isfinite(l.recovery_band_hz) && l.recovery_band_hz > 0, "recovery_band_hz",
          l.recovery_band_hz, "a finite number > 0 (Hz)");
  require(std::isfinite(l.recovery_time_s) && l.recovery_time_s > 0, "recovery_time_s",
          l.recovery_time_s, "a finite number > 0 (s)");
  if (!std::isfinite(last_incident_s) || last_incident_s < t.front() || last_incident_s > t.back())
    bad(r + "last_incident_s = " + num(last_incident_s) + "; expected a time in the run [" +
        num(t.front()) + ", " + num(t.back()) + "] s");
  if (t.back() - t.front() < l.rocof_window_s * (1.0 - 1e-12))
    bad(r + "the run lasts " + num(t.back() - t.front()) + " s, shorter than the RoCoF window " +
        num(l.rocof_window_s) + " s; expected at least one full window");
}

/// Time at which the segment from (t0, f0) to (t1, f1) reaches `level` (f0 and f1 on either
/// side of it, or f1 on it).
double crossing(double t0, double f0, double t1, double f1, double level) {
  if (f1 == f0) return t1;
  return t0 + (level - f0) / (f1 - f0) * (t1 - t0);
}

/// Δf at `at` by linear interpolation; `j` is a cursor (the first index with t[j] >= at is
/// searched from it onwards), so increasing queries cost O(n) in all.
double interpolate_from(const std::vector<double>& t, const std::vector<double>& f, double at,
                        std::size_t& j) {
  if (at <= t.front()) return f.front();
  if (at >= t.back()) return f.back();
  while (t[j] < at) ++j;  // t[j - 1] < at <= t[j], j >= 1
  return f[j - 1] + (f[j] - f[j - 1]) * (at - t[j - 1]) / (t[j] - t[j - 1]);
}

Check level_check(const char* name, bool below, const std::vector<double>& t,
                  const std::vector<double>& f, double extreme, double extreme_time,
                  double limit) {
  Check c = make_check(name, "Hz", limit);
  c.value = extreme;
  c.margin = below ? extreme - limit : limit - extreme;
  c.passed = c.margin >= 0.0;
  const std::string what = below ? "the UFLS deviation " : "the over-frequency deviation ";
  const std::string ext = below ? "min" : "max";
  if (c.passed) {
    c.time_s = extreme_time;
    c.detail = ext + " Δf " + num(extreme) + " Hz at " + num(extreme_time) + " s stays " +
               (below ? "above " : "below ") + what + num(limit) + " Hz by " + num(c.margin) +
               " Hz";
    return c;
  }
  for (std::size_t k = 0; k < t.size(); ++k) {
    const bool out = below ? f[k] < limit : f[k] > limit;
    if (!out) continue;
    c.time_s = k == 0 ? t[0] : crossing(t[k - 1], f[k - 1], t[k], f[k], limit);
    break;
  }
  c.detail = std::string(below ? "below " : "above ") + what + num(limit) + " Hz from " +
             num(*c.time_s) + " s; " + ext + " Δf " + num(extreme) + " Hz at " +
             num(extreme_time) + " s";
  return c;
}

Check rocof_check(const std::vector<double>& t, const std::vector<double>& f, const Limits& l) {
  Check c = make_check("rocof", "Hz/s", l.rocof_limit_hz_per_s);
  const double w = l.rocof_window_s;
  std::size_t cursor = 1;
  double worst = -1.0, worst_end = t.front();
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (t[k] - t.front() < w * (1.0 - 1e-12)) continue;  // the window straddles the start
    const double back = interpolate_from(t, f, t[k] - w, cursor);
    const double r = std::abs(f[k] - back) / w;
    if (r > worst) {
      worst = r;
      worst_end = t[k];
    }
  }
  c.value = worst;  // validate() made sure there is at least one full window
  c.time_s = worst_end;
  c.margin = c.limit - c.value;
  c.passed = c.margin >= 0.0;
  c.detail = "max |Δf(t) - Δf(t - " + num(w) + " s)| / " + num(w) + " s = " + num(c.value) +
             " Hz/s over the window ending at " + num(worst_end) + " s; limit " + num(c.limit) +
             " Hz/s";
  return c;
}

Check recovery_check(const std::vector<double>& t, const std::vector<double>& f,
                     double t_inc, const Limits& l) {
  Check c = make_check("recovery", "s", l.recovery_time_s);
  const double band = l.recovery_band_hz;
  const double required_by = t_inc + l.recovery_time_s;
  const double end = t.back();
  const std::string band_text = "the ±" + num(band) + " Hz band";
  // The piecewise-linear Δf on [t_inc, end]: its value at t_inc, then the later samples.
  std::vector<double> pt{t_inc}, pf;
  std::size_t cursor = 1;
  pf.push_back(interpolate_from(t, f, t_inc, cursor));
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (t[k] > t_inc) {
      pt.push_back(t[k]);
      pf.push_back(f[k]);
    }
  }
  const std::size_t n = pt.size();
  if (std::abs(pf[n - 1]) > band) {
    c.value = end - t_inc;  // a lower bound of the recovery time
    c.margin = std::min(c.limit - c.value, 0.0);
    c.passed = false;
    c.detail = "not back in " + band_text + " by the run's end (" + num(end) +
               " s); required by " + num(required_by) + " s";
    return c;
  }
  // Last point outside the band; back in from the crossing after it.
  double back_in = t_inc;
  for (std::size_t j = n - 1; j-- > 0;) {
    if (std::abs(pf[j]) > band) {
      const double level = pf[j] > 0 ? band : -band;
      back_in = crossing(pt[j], pf[j], pt[j + 1], pf[j + 1], level);
      break;
    }
  }
  c.value = back_in - t_inc;
  c.time_s = back_in;
  c.margin = c.limit - c.value;
  c.passed = c.margin >= 0.0;
  const std::string after = num(c.value) + " s after the last incident at " + num(t_inc) + " s";
  if (end < required_by) {
    c.detail = "in band from " + num(back_in) + " s to the run's end (" + num(end) + " s), " +
               after + "; the run ends before the required " + num(required_by) +
               " s, so staying in band is shown only to its end";
  } else {
    c.detail = "back in " + band_text + " at " + num(back_in) + " s, " + after +
               "; required by " + num(required_by) + " s";
  }
  return c;
}

}  // namespace

Extrema extrema(const std::vector<double>& t, const std::vector<double>& f) {
  Extrema e;
  e.min = e.max = f.front();
  e.min_time_s = e.max_time_s = t.front();
  for (std::size_t k = 1; k < t.size(); ++k) {
    if (f[k] < e.min) {
      e.min = f[k];
      e.min_time_s = t[k];
    }
    if (f[k] > e.max) {
      e.max = f[k];
      e.max_time_s = t[k];
    }
  }
  return e;
}

RegionAssessment assess_region(const std::string& region, const std::vector<double>& t,
                               const std::vector<double>& f, double last_incident_s,
                               const Limits& limits) {
  validate(region, t, f, last_incident_s, limits);
  RegionAssessment a;
  a.region = region;
  const Extrema e = extrema(t, f);
  a.min_deviation_hz = e.min;
  a.min_deviation_time_s = e.min_time_s;
  a.max_deviation_hz = e.max;
  a.max_deviation_time_s = e.max_time_s;
  a.checks.push_back(level_check("ufls", true, t, f, a.min_deviation_hz, a.min_deviation_time_s,
                                 limits.ufls_deviation_hz));
  a.checks.push_back(level_check("over_frequency", false, t, f, a.max_deviation_hz,
                                 a.max_deviation_time_s, limits.over_frequency_deviation_hz));
  a.checks.push_back(rocof_check(t, f, limits));
  a.checks.push_back(recovery_check(t, f, last_incident_s, limits));
  a.passed = true;
  for (const Check& c : a.checks) a.passed = a.passed && c.passed;
  return a;
}

}  // namespace ffr::assess
