#pragma once
/// @file metrics.hpp
/// Frequency-response metrics of one region's trajectory (docs/outputs.md defines each one).
#include <optional>
#include <string>
#include <vector>

namespace ffr::sim {

struct RegionMetrics {
  std::string name;
  double min_deviation_hz = 0.0;  ///< min_k Δf_k, Hz (the nadir of an under-frequency event)
  double min_deviation_time_s = 0.0;  ///< first sample attaining it
  double max_deviation_hz = 0.0;      ///< max_k Δf_k, Hz (the peak of an over-frequency event)
  double max_deviation_time_s = 0.0;  ///< first sample attaining it
  double max_rocof_hz_per_s = 0.0;  ///< max |dΔf/dt|, instantaneous (exact model derivative)
  double max_rocof_time_s = 0.0;
  double max_rocof_window_hz_per_s = 0.0;  ///< max |Δf(t) - Δf(t - w)| / w over full windows
  double rocof_window_s = 0.5;
  double final_deviation_hz = 0.0;        ///< Δf at the end of the run
  std::optional<double> settling_time_s;  ///< from t = 0 until Δf enters and stays within
                                          ///< band·max(|min|, |max|) of its final value; empty
                                          ///< if still outside in the last 5 % of the run
  bool ufls_crossed = false;              ///< Δf went below the UFLS deviation
  std::optional<double> ufls_time_s;      ///< first sample below it
};

struct MetricsOptions {
  double rocof_window_s = 0.5;
  double settling_band_fraction = 0.02;
  double ufls_deviation_hz = -0.15;
};

/// @param t_s         sample times, increasing
/// @param df_hz       Δf at the samples, Hz
/// @param rocof_hz_s  dΔf/dt at the samples, Hz/s
RegionMetrics compute_region_metrics(const std::string& name, const std::vector<double>& t_s,
                                     const std::vector<double>& df_hz,
                                     const std::vector<double>& rocof_hz_s,
                                     const MetricsOptions& options);

/// Linear interpolation of (t, y) at `at` (clamped to the ends).
double interpolate(const std::vector<double>& t, const std::vector<double>& y, double at);

}  // namespace ffr::sim
