// Grid-code checks on responses known in closed form: a first-order region after a step, a damped
// second-order response, their mirror images, and refused inputs.
#include "assess/checks.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

using namespace ffr::assess;

namespace {

struct Signal {
  std::vector<double> t, f;
};

Signal sample(const std::function<double(double)>& f, double t_end, double dt) {
  Signal s;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k <= n; ++k) {
    s.t.push_back(k * dt);
    s.f.push_back(f(k * dt));
  }
  return s;
}

const Check& check(const RegionAssessment& a, const std::string& name) {
  for (const Check& c : a.checks)
    if (c.name == name) return c;
  FAIL("no check " << name);
  throw std::logic_error("unreachable");
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// One region without governors: 2H dΔf/dt = ΔP − D Δf, so Δf(t) = (ΔP/D)(1 − e^{−t/τ}),
// τ = 2H/D. H = 3 s, D = 1.5 pu/pu, ΔP = −0.005 pu at f0 = 60 Hz: ΔP/D = −0.2 Hz, τ = 4 s.
constexpr double kH = 3.0, kD = 1.5, kF0 = 60.0, kDeltaP = -0.005;
constexpr double kTau = 2 * kH / kD;
constexpr double kSteady = kDeltaP / kD * kF0;  // −0.2 Hz
constexpr double kDt = 0.01, kEnd = 60.0;
const double kPi = std::acos(-1.0);

double first_order(double t) { return kSteady * (1 - std::exp(-t / kTau)); }

}  // namespace

TEST_CASE("checks of a single first-order region after a loss", "[assess][checks]") {
  const Signal s = sample(first_order, kEnd, kDt);
  Limits l;  // UFLS −0.15 Hz, over-frequency +0.15 Hz, 1 Hz/s over 0.5 s, ±0.05 Hz in 60 s
  l.recovery_time_s = 30.0;
  const RegionAssessment a = assess_region("R", s.t, s.f, 0.0, l);
  REQUIRE(a.checks.size() == 4);
  CHECK(a.checks[0].name == "ufls");
  CHECK(a.checks[1].name == "over_frequency");
  CHECK(a.checks[2].name == "rocof");
  CHECK(a.checks[3].name == "recovery");

  // Minimum: approached at the end, −ΔP/D (1 − e^{−T/τ}); strictly decreasing, so the last
  // sample. Round-off only (1e-15 Hz); and within 0.2 e^{−15} of −ΔP/D itself.
  CHECK(a.min_deviation_hz == Approx(first_order(kEnd)).margin(1e-15));
  CHECK(a.min_deviation_hz == Approx(kSteady).margin(0.2 * std::exp(-kEnd / kTau) * 1.001));
  CHECK(a.min_deviation_time_s == Approx(kEnd));
  CHECK(a.max_deviation_hz == 0.0);
  CHECK(a.max_deviation_time_s == 0.0);

  // UFLS crossed at t_c = −τ ln(1 − 0.15/0.2). Tolerance: the crossing is interpolated
  // linearly; the error is at most |f''| dt²/8 / |f'| = dt²/(8τ) ≈ 3e-6 s, so 1e-5 s.
  const Check& ufls = check(a, "ufls");
  CHECK_FALSE(ufls.passed);
  CHECK(ufls.unit == "Hz");
  CHECK(ufls.value == Approx(a.min_deviation_hz).margin(0));
  CHECK(ufls.limit == -0.15);
  CHECK(ufls.margin == Approx(a.min_deviation_hz + 0.15).margin(1e-15));
  CHECK(ufls.margin < 0);
  REQUIRE(ufls.time_s.has_value());
  CHECK(*ufls.time_s == Approx(-kTau * std::log(1 - 0.15 / 0.2)).margin(1e-5));
  CHECK(contains(ufls.detail, "below the UFLS deviation"));

  const Check& over = check(a, "over_frequency");
  CHECK(over.passed);
  CHECK(over.margin == Approx(0.15).margin(1e-15));

  // Windowed RoCoF: |f'| decreases, so the largest window mean is the first full one, [0, w]:
  // |Δf(w) − Δf(0)| / w = (ΔP/D)(1 − e^{−w/τ}) / w. The window end is a sample and its start the
  // first sample: round-off only (relative 1e-12).
  const double w = l.rocof_window_s;
  const Check& rocof = check(a, "rocof");
  CHECK(rocof.unit == "Hz/s");
  CHECK(rocof.value == Approx(std::abs(kSteady) * (1 - std::exp(-w / kTau)) / w).epsilon(1e-12));
  REQUIRE(rocof.time_s.has_value());
  CHECK(*rocof.time_s == Approx(w).margin(1e-12));
  CHECK(rocof.passed);
  CHECK(rocof.margin == Approx(1.0 - rocof.value).margin(1e-15));

  // Recovery: the band (0.05 Hz) is inside the steady deviation (0.2 Hz): never back.
  const Check& rec = check(a, "recovery");
  CHECK_FALSE(rec.passed);
  CHECK(rec.unit == "s");
  CHECK(rec.value == Approx(kEnd));  // what the run shows: at least its remaining time
  CHECK(rec.margin == Approx(30.0 - kEnd));
  CHECK_FALSE(rec.time_s.has_value());
  CHECK(contains(rec.detail, "not back in the ±0.05 Hz band by the run's end (60 s)"));
  CHECK(contains(rec.detail, "required by 30 s"));
  CHECK_FALSE(a.passed);

  // A tighter RoCoF limit fails by exactly the difference; a band wider than the steady
  // deviation is never left: recovered at the incident itself.
  l.rocof_limit_hz_per_s = 0.04;
  l.recovery_band_hz = 0.25;
  const RegionAssessment b = assess_region("R", s.t, s.f, 0.0, l);
  CHECK_FALSE(check(b, "rocof").passed);
  CHECK(check(b, "rocof").margin == Approx(0.04 - rocof.value).margin(1e-15));
  CHECK(check(b, "recovery").passed);
  CHECK(check(b, "recovery").value == 0.0);
  CHECK(*check(b, "recovery").time_s == 0.0);
}

TEST_CASE("checks of a damped second-order response", "[assess][checks]") {
  // Δf(t) = −a e^{−ζωt} sin(ω_d t), ω_d = ω √(1 − ζ²). Troughs and peaks where
  // tan(ω_d t) = ω_d / (ζω): t_n = (arccos ζ + nπ)/ω_d, |Δf(t_n)| = a √(1 − ζ²) e^{−ζω t_n};
  // the deepest is n = 0 (a minimum), the highest n = 1 (a maximum).
  const double a = 0.2, zeta = 0.2, omega = 1.5, dt = 1e-3, t_end = 40.0;
  const double wd = omega * std::sqrt(1 - zeta * zeta), sigma = zeta * omega;
  auto f = [&](double t) { return -a * std::exp(-sigma * t) * std::sin(wd * t); };
  auto df = [&](double t) {
    return -a * std::exp(-sigma * t) * (wd * std::cos(wd * t) - sigma * std::sin(wd * t));
  };
  auto peak_time = [&](int n) { return (std::acos(zeta) + n * kPi) / wd; };
  auto peak_abs = [&](int n) {
    return a * std::sqrt(1 - zeta * zeta) * std::exp(-sigma * peak_time(n));
  };
  const Signal s = sample(f, t_end, dt);
  Limits l;
  l.recovery_band_hz = 0.03;
  l.recovery_time_s = 20.0;
  const RegionAssessment r = assess_region("R", s.t, s.f, 0.0, l);

  // Sampling tolerance: the sampled extreme is one of the two samples around t_n, so its time
  // is within dt and its value within max|f''| (dt/2)²/2 <= a ω² dt²/8 (|f''| <= a |s|² = a ω²).
  const double value_tol = a * omega * omega * dt * dt / 8;
  CHECK(r.min_deviation_hz == Approx(-peak_abs(0)).margin(value_tol));
  CHECK(r.min_deviation_time_s == Approx(peak_time(0)).margin(dt));
  CHECK(r.max_deviation_hz == Approx(peak_abs(1)).margin(value_tol));
  CHECK(r.max_deviation_time_s == Approx(peak_time(1)).margin(dt));
  // −0.148 Hz: above the UFLS deviation −0.15 Hz by 0.0018 Hz.
  CHECK(check(r, "ufls").passed);
  CHECK(check(r, "ufls").margin == Approx(0.15 - peak_abs(0)).margin(value_tol));
  CHECK(*check(r, "ufls").time_s == r.min_deviation_time_s);
  CHECK(check(r, "over_frequency").passed);

  // Recovery: the last peak above the band is n = 2 (0.041 Hz; n = 3 is 0.0216 Hz), so Δf
  // re-enters the band for good on the decreasing flank from t_2 to the zero at 3π/ω_d; found
  // there by bisection on the formula. Tolerance: the implementation interpolates linearly,
  // error <= (a ω² dt²/8) / |f'(T_r)|.
  REQUIRE(peak_abs(2) > l.recovery_band_hz);
  REQUIRE(peak_abs(3) < l.recovery_band_hz);
  double lo = peak_time(2), hi = 3 * kPi / wd;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::abs(f(mid)) > l.recovery_band_hz ? lo : hi) = mid;
  }
  const double t_rec = 0.5 * (lo + hi);
  const Check& rec = check(r, "recovery");
  CHECK(rec.passed);
  CHECK(rec.value == Approx(t_rec).margin(value_tol / std::abs(df(t_rec)) + 1e-12));
  CHECK(*rec.time_s == Approx(t_rec).margin(value_tol / std::abs(df(t_rec)) + 1e-12));
  CHECK(rec.margin == Approx(20.0 - rec.value).margin(1e-12));
  // The envelope bounds it: back in band before a e^{−ζωt} = band, and after the last peak of
  // the peak envelope a √(1 − ζ²) e^{−ζωt} above the band, less half a period.
  const double t_env = std::log(a / l.recovery_band_hz) / sigma;
  const double t_peak_env = std::log(a * std::sqrt(1 - zeta * zeta) / l.recovery_band_hz) / sigma;
  CHECK(rec.value <= t_env);
  CHECK(rec.value >= t_peak_env - kPi / wd);
  CHECK(contains(rec.detail, "back in the ±0.03 Hz band"));

  // Windowed RoCoF against the same maximum over the sample ends with Δf(t − w) from the
  // formula instead of interpolated: differs by at most (a ω² dt²/8) / w.
  const double w = l.rocof_window_s;
  double best = 0;
  for (std::size_t k = 0; k < s.t.size(); ++k)
    if (s.t[k] >= w - 1e-12) best = std::max(best, std::abs(s.f[k] - f(s.t[k] - w)) / w);
  CHECK(check(r, "rocof").value == Approx(best).margin(value_tol / w + 1e-12));
  CHECK(check(r, "rocof").passed);
  CHECK(r.passed);

  // A requirement shorter than the re-entry fails by the difference.
  l.recovery_time_s = 5.0;
  const RegionAssessment late = assess_region("R", s.t, s.f, 0.0, l);
  CHECK_FALSE(check(late, "recovery").passed);
  CHECK(check(late, "recovery").margin == Approx(5.0 - t_rec).margin(1e-5));
  CHECK_FALSE(late.passed);
}

TEST_CASE("over-frequency checks mirror the under-frequency ones", "[assess][checks]") {
  // The first-order region after a generation surplus of +0.005 pu: Δf = −first_order(t).
  const Signal s = sample([](double t) { return -first_order(t); }, kEnd, kDt);
  Limits l;
  const RegionAssessment a = assess_region("R", s.t, s.f, 0.0, l);
  CHECK(a.max_deviation_hz == Approx(-first_order(kEnd)).margin(1e-15));
  CHECK(a.max_deviation_time_s == Approx(kEnd));
  CHECK(a.min_deviation_hz == 0.0);
  const Check& over = check(a, "over_frequency");
  CHECK_FALSE(over.passed);
  CHECK(over.limit == 0.15);
  CHECK(over.margin == Approx(0.15 - a.max_deviation_hz).margin(1e-15));
  CHECK(*over.time_s == Approx(-kTau * std::log(1 - 0.15 / 0.2)).margin(1e-5));  // as for UFLS
  CHECK(contains(over.detail, "above the over-frequency deviation"));
  CHECK(check(a, "ufls").passed);
  CHECK(check(a, "ufls").margin == Approx(0.15).margin(1e-15));
  const double w = l.rocof_window_s;
  CHECK(check(a, "rocof").value ==
        Approx(std::abs(kSteady) * (1 - std::exp(-w / kTau)) / w).epsilon(1e-12));
  CHECK_FALSE(check(a, "recovery").passed);
}

TEST_CASE("recovery is counted from the last incident", "[assess][checks]") {
  // Out of band (−0.3 Hz) until the last incident at 10 s, then Δf = −0.2 e^{−(t − 10)/τ}:
  // back in the ±0.05 Hz band at 10 + τ ln(0.2/0.05). Linear interpolation on a convex
  // exponential: within dt²/(8τ) ≈ 3e-6 s, so 1e-5 s.
  const double t_inc = 10.0;
  auto f = [&](double t) { return t < t_inc ? -0.3 : kSteady * std::exp(-(t - t_inc) / kTau); };
  const double expected = kTau * std::log(0.2 / 0.05);
  Limits l;
  l.ufls_deviation_hz = -0.5;
  SECTION("a run long enough to show it stays") {
    const Signal s = sample(f, 80.0, kDt);
    const RegionAssessment a = assess_region("R", s.t, s.f, t_inc, l);
    const Check& rec = check(a, "recovery");
    CHECK(rec.passed);
    CHECK(rec.value == Approx(expected).margin(1e-5));
    CHECK(*rec.time_s == Approx(t_inc + expected).margin(1e-5));
    CHECK(rec.margin == Approx(60.0 - expected).margin(1e-5));
    CHECK(contains(rec.detail, "required by 70 s"));
  }
  SECTION("a run that ends before the required time") {
    const Signal s = sample(f, 20.0, kDt);
    const RegionAssessment a = assess_region("R", s.t, s.f, t_inc, l);
    const Check& rec = check(a, "recovery");
    CHECK(rec.passed);
    CHECK(rec.value == Approx(expected).margin(1e-5));
    CAPTURE(rec.detail);
    CHECK(contains(rec.detail, "in band from 15.55 s to the run's end (20 s)"));
  }
  SECTION("a requirement it misses") {
    l.recovery_time_s = 3.0;
    const Signal s = sample(f, 80.0, kDt);
    const RegionAssessment a = assess_region("R", s.t, s.f, t_inc, l);
    const Check& rec = check(a, "recovery");
    CHECK_FALSE(rec.passed);
    CHECK(rec.margin == Approx(3.0 - expected).margin(1e-5));
  }
}

TEST_CASE("assess_region refuses bad input", "[assess][checks]") {
  const Signal s = sample(first_order, 2.0, kDt);
  const Limits l;
  auto refused = [&](std::vector<double> t, std::vector<double> f, double inc, const Limits& lim,
                     const std::string& part) {
    try {
      (void)assess_region("R", t, f, inc, lim);
    } catch (const std::invalid_argument& e) {
      CHECK(contains(e.what(), part));
      return;
    }
    FAIL("accepted; expected an error containing: " << part);
  };
  refused(s.t, std::vector<double>(s.f.begin(), s.f.end() - 1), 0.0, l, "expected the same");
  refused({0.0}, {0.0}, 0.0, l, "expected at least 2");
  std::vector<double> t = s.t;
  t[5] = t[4];
  refused(t, s.f, 0.0, l, "expected increasing times");
  std::vector<double> f = s.f;
  f[7] = std::numeric_limits<double>::quiet_NaN();
  refused(s.t, f, 0.0, l, "sample 7");
  t = s.t;
  t.back() = std::numeric_limits<double>::infinity();
  refused(t, s.f, 0.0, l, "not finite");
  refused(s.t, s.f, 3.0, l, "last_incident_s = 3");
  refused(s.t, s.f, std::nan(""), l, "last_incident_s");
  refused({0.0, 0.1, 0.2}, {0.0, 0.0, 0.0}, 0.0, l, "shorter than the RoCoF window");
  Limits bad = l;
  bad.ufls_deviation_hz = 0.1;
  refused(s.t, s.f, 0.0, bad, "ufls_deviation_hz = 0.1");
  bad = l;
  bad.recovery_band_hz = 0.0;
  refused(s.t, s.f, 0.0, bad, "recovery_band_hz");
}
