#include "sim/metrics.hpp"

#include <algorithm>
#include <cmath>

#include "assess/checks.hpp"

namespace ffr::sim {

double interpolate(const std::vector<double>& t, const std::vector<double>& y, double at) {
  if (at <= t.front()) return y.front();
  if (at >= t.back()) return y.back();
  auto it = std::upper_bound(t.begin(), t.end(), at);
  const std::size_t j = static_cast<std::size_t>(it - t.begin());
  const double t0 = t[j - 1], t1 = t[j];
  if (t1 == t0) return y[j];
  return y[j - 1] + (y[j] - y[j - 1]) * (at - t0) / (t1 - t0);
}

RegionMetrics compute_region_metrics(const std::string& name, const std::vector<double>& t,
                                     const std::vector<double>& f, const std::vector<double>& rocof,
                                     const MetricsOptions& o) {
  RegionMetrics m;
  m.name = name;
  m.rocof_window_s = o.rocof_window_s;
  const std::size_t n = t.size();
  const assess::Extrema e = assess::extrema(t, f);
  m.min_deviation_hz = e.min;
  m.min_deviation_time_s = e.min_time_s;
  m.max_deviation_hz = e.max;
  m.max_deviation_time_s = e.max_time_s;
  for (std::size_t k = 0; k < n; ++k) {
    if (std::abs(rocof[k]) > m.max_rocof_hz_per_s) {
      m.max_rocof_hz_per_s = std::abs(rocof[k]);
      m.max_rocof_time_s = t[k];
    }
    if (!m.ufls_crossed && f[k] < o.ufls_deviation_hz) {
      m.ufls_crossed = true;
      m.ufls_time_s = t[k];
    }
    if (t[k] - t.front() >= o.rocof_window_s * (1.0 - 1e-12)) {
      const double back = interpolate(t, f, t[k] - o.rocof_window_s);
      m.max_rocof_window_hz_per_s =
          std::max(m.max_rocof_window_hz_per_s, std::abs(f[k] - back) / o.rocof_window_s);
    }
  }
  m.final_deviation_hz = f.back();
  // The band scales with the largest excursion, below or above nominal.
  const double band = o.settling_band_fraction *
                      std::max(std::abs(m.min_deviation_hz), std::abs(m.max_deviation_hz));
  // Last sample outside the band around the final value; settled from the next sample on.
  std::optional<std::size_t> last_out;
  for (std::size_t k = n; k-- > 0;) {
    if (std::abs(f[k] - m.final_deviation_hz) > band) {
      last_out = k;
      break;
    }
  }
  if (!last_out) {
    m.settling_time_s = t.front();
  } else if (*last_out + 1 < n) {
    const double ts = t[*last_out + 1];
    const double span = t.back() - t.front();
    if (ts - t.front() <= 0.95 * span) m.settling_time_s = ts;
  }
  return m;
}

}  // namespace ffr::sim
