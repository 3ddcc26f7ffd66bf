#pragma once
/// @file checks.hpp
/// Grid-code checks of one region's frequency deviation over a run: under-frequency load
/// shedding, over-frequency, RoCoF over a window, and the return into the recovery band.
/// docs/outputs.md ("Grid-code checks") defines each value, limit and margin.
#include <optional>
#include <string>
#include <vector>

namespace ffr::assess {

struct Limits {                       // from the grid code, deviations from f0
  double ufls_deviation_hz = -0.15;   // negative
  double over_frequency_deviation_hz = 0.15;  // positive
  double rocof_limit_hz_per_s = 1.0;  // judged on |Δf(t) − Δf(t − w)| / w over full windows
  double rocof_window_s = 0.5;        // w
  double recovery_band_hz = 0.05;     // |Δf| <= band
  double recovery_time_s = 60.0;      // after the last incident, back in band and staying there
};

struct Check {
  std::string name;      // "ufls", "over_frequency", "rocof", "recovery"
  bool passed = false;
  double value = 0.0;    // what was measured (min Δf, max Δf, max windowed RoCoF, recovery time)
  double limit = 0.0;    // the requirement, same unit
  double margin = 0.0;   // signed: > 0 passes, < 0 fails, same unit
  std::string unit;      // "Hz", "Hz/s", "s"
  std::optional<double> time_s;  // when the value occurs (first crossing / worst window end)
  std::string detail;    // one line
};

struct RegionAssessment {
  std::string region;
  double min_deviation_hz = 0.0, min_deviation_time_s = 0.0;
  double max_deviation_hz = 0.0, max_deviation_time_s = 0.0;
  std::vector<Check> checks;  // ufls, over_frequency, rocof, recovery, in that order
  bool passed = false;        // all checks passed
};

/// t_s increasing, df_hz the region's Δf (Hz) at t_s; last_incident_s the time of the last
/// incident of the contingency (recovery is counted from it). Throws std::invalid_argument on
/// sizes that differ, fewer than 2 samples, non-increasing t, or a non-finite value; also on
/// limits of the wrong sign, a last incident outside [t_s.front(), t_s.back()] and a run
/// shorter than one RoCoF window (nothing to judge RoCoF on).
/// The lowest and the highest sample of f over t, each at its first occurrence (t and f
/// non-empty, of one length): the minimum and maximum deviation of metrics.json and of assess.
struct Extrema {
  double min = 0.0, min_time_s = 0.0, max = 0.0, max_time_s = 0.0;
};
Extrema extrema(const std::vector<double>& t, const std::vector<double>& f);

RegionAssessment assess_region(const std::string& region, const std::vector<double>& t_s,
                               const std::vector<double>& df_hz, double last_incident_s,
                               const Limits& limits);

}  // namespace ffr::assess
