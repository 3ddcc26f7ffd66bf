// Metrics on signals whose values are known in closed form.
#include "sim/metrics.hpp"

#include <catch2/catch.hpp>
#include <cmath>

using namespace ffr::sim;

TEST_CASE("min, max, RoCoF, settling and UFLS of a damped response", "[sim][metrics]") {
  // f(t) = -0.2 t e^{1 - t}: minimum -0.2 at t = 1, maximum 0 at t = 0; f'(t) = -0.2 (1 - t) e^{1 - t}, max |f'| at
  // t = 0 (0.2 e) among t >= 0... and at t = 2 a local max of f' of 0.2 e^{-1}.
  std::vector<double> t, f, r;
  for (int k = 0; k <= 4000; ++k) {
    const double tk = k * 0.01;
    t.push_back(tk);
    f.push_back(-0.2 * tk * std::exp(1 - tk));
    r.push_back(-0.2 * (1 - tk) * std::exp(1 - tk));
  }
  MetricsOptions o;
  o.rocof_window_s = 0.5;
  o.settling_band_fraction = 0.02;
  o.ufls_deviation_hz = -0.15;
  const RegionMetrics m = compute_region_metrics("R", t, f, r, o);
  CHECK(m.min_deviation_hz == Approx(-0.2).epsilon(1e-12));
  CHECK(m.min_deviation_time_s == Approx(1.0));
  CHECK(m.max_deviation_hz == 0.0);  // f <= 0, equal to 0 only at t = 0
  CHECK(m.max_deviation_time_s == 0.0);
  CHECK(m.max_rocof_hz_per_s == Approx(0.2 * std::exp(1.0)).epsilon(1e-12));
  CHECK(m.max_rocof_time_s == 0.0);
  // Window average over [0, 0.5]: |f(0.5) - f(0)| / 0.5 = 0.2 e^{0.5}; it is the largest
  // (the mean of |f'| over the first window).
  CHECK(m.max_rocof_window_hz_per_s == Approx(0.2 * 0.5 * std::exp(0.5) / 0.5).epsilon(1e-12));
  // Settling: |f - f(40)| <= 0.004 from the last crossing on; f(40) ~ -1e-15. Solve
  // 0.2 t e^{1-t} = 0.004 for t > 1 by bisection (independent of the implementation).
  double lo = 2, hi = 20;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.2 * mid * std::exp(1 - mid) > 0.004 ? lo : hi) = mid;
  }
  REQUIRE(m.settling_time_s.has_value());
  CHECK(*m.settling_time_s == Approx(lo).margin(0.011));  // within one sample
  CHECK(m.ufls_crossed);
  // First sample below -0.15: solve 0.2 t e^{1-t} = 0.15 for t < 1.
  lo = 0, hi = 1;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.2 * mid * std::exp(1 - mid) < 0.15 ? lo : hi) = mid;
  }
  CHECK(*m.ufls_time_s == Approx(hi).margin(0.011));
}

TEST_CASE("a signal still moving at the end has no settling time", "[sim][metrics]") {
  std::vector<double> t, f, r;
  for (int k = 0; k <= 100; ++k) {
    t.push_back(k * 0.1);
    f.push_back(-0.01 * k * 0.1);  // a ramp: never settles
    r.push_back(-0.01);
  }
  const RegionMetrics m = compute_region_metrics("R", t, f, r, MetricsOptions{});
  CHECK_FALSE(m.settling_time_s.has_value());
  CHECK_FALSE(m.ufls_crossed);
  CHECK(m.max_rocof_window_hz_per_s == Approx(0.01).epsilon(1e-12));
}

TEST_CASE("min and max deviation of a first-order region and of a damped oscillator",
          "[sim][metrics]") {
  // The signals of tests/assess/checks_test.cpp. (1) One region without governors after a loss:
  // Δf = (ΔP/D)(1 − e^{−t/τ}), ΔP/D = −0.2 Hz, τ = 2H/D = 4 s: decreasing, so the minimum is the
  // last sample and the maximum the first (0 at t = 0).
  {
    std::vector<double> t, f, r;
    for (int k = 0; k <= 6000; ++k) {
      t.push_back(0.01 * k);
      f.push_back(-0.2 * (1 - std::exp(-t.back() / 4.0)));
      r.push_back(-0.2 / 4.0 * std::exp(-t.back() / 4.0));
    }
    const RegionMetrics m = compute_region_metrics("R", t, f, r, MetricsOptions{});
    CHECK(m.min_deviation_hz == Approx(-0.2 * (1 - std::exp(-15.0))).margin(1e-15));
    CHECK(m.min_deviation_time_s == Approx(60.0));
    CHECK(m.max_deviation_hz == 0.0);
    CHECK(m.max_deviation_time_s == 0.0);
    // Mirrored (a generation surplus): the same numbers with the roles swapped.
    for (double& x : f) x = -x;
    for (double& x : r) x = -x;
    const RegionMetrics p = compute_region_metrics("R", t, f, r, MetricsOptions{});
    CHECK(p.max_deviation_hz == Approx(0.2 * (1 - std::exp(-15.0))).margin(1e-15));
    CHECK(p.max_deviation_time_s == Approx(60.0));
    CHECK(p.min_deviation_hz == 0.0);
  }
  // (2) Δf = −a e^{−ζωt} sin(ω_d t) at 1 ms: extremes at t_n = (arccos ζ + nπ)/ω_d of size
  // a √(1 − ζ²) e^{−ζω t_n}; the minimum is n = 0, the maximum n = 1. Sampling tolerance: the
  // time within dt, the value within a ω² dt²/8 (|f''| <= a ω²).
  const double a = 0.2, zeta = 0.2, omega = 1.5, dt = 1e-3;
  const double wd = omega * std::sqrt(1 - zeta * zeta), sigma = zeta * omega;
  std::vector<double> t, f, r;
  for (int k = 0; k <= 40000; ++k) {
    const double tk = k * dt;
    t.push_back(tk);
    f.push_back(-a * std::exp(-sigma * tk) * std::sin(wd * tk));
    r.push_back(-a * std::exp(-sigma * tk) * (wd * std::cos(wd * tk) - sigma * std::sin(wd * tk)));
  }
  const RegionMetrics m = compute_region_metrics("R", t, f, r, MetricsOptions{});
  auto tn = [&](int n) { return (std::acos(zeta) + n * std::acos(-1.0)) / wd; };
  auto size = [&](int n) { return a * std::sqrt(1 - zeta * zeta) * std::exp(-sigma * tn(n)); };
  const double tol = a * omega * omega * dt * dt / 8;
  CHECK(m.min_deviation_hz == Approx(-size(0)).margin(tol));
  CHECK(m.min_deviation_time_s == Approx(tn(0)).margin(dt));
  CHECK(m.max_deviation_hz == Approx(size(1)).margin(tol));
  CHECK(m.max_deviation_time_s == Approx(tn(1)).margin(dt));
}
