// Remark 3 hand-over: the deadband with hysteresis on a one-region loop against independent
// references: the static deadband against its definition, the band crossings against bisection
// on the exact solution (Eigen's own matrix exponential, not the runner's zero-order hold), the
// free motion inside the band against its closed form, and the dwell before re-engagement.
#include <catch2/catch.hpp>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "closedloop/deadband.hpp"

using namespace ffr;

namespace {

// One region, X = [Δf, z]: 2H Δf' = −D Δf + ΔP + λ z, T z' = −z + K e (pure droop, no
// feed-through). The primary input e enters z only: E = [0; K/T].
constexpr double kDbH = 5.0, kDbD = 1.0, kDbLambda = 0.5, kDbK = 20.0, kDbT = 0.5;
constexpr double kDbBand = 1e-3, kDbHyst = 5e-4;  // pu of f0

Eigen::Matrix2d deadband_A_open() {
  Eigen::Matrix2d A;
  A << -kDbD / (2 * kDbH), kDbLambda / (2 * kDbH), 0.0, -1.0 / kDbT;
  return A;
}
Eigen::Vector2d deadband_E() { return {0.0, kDbK / kDbT}; }
Eigen::Vector2d deadband_B() { return {1.0 / (2 * kDbH), 0.0}; }

// The exact solution of X' = M X + b from X0 after t: the exponential of the augmented matrix.
Eigen::Vector2d deadband_exact(const Eigen::Matrix2d& M, const Eigen::Vector2d& b,
                               const Eigen::Vector2d& X0, double t) {
  Eigen::Matrix3d aug = Eigen::Matrix3d::Zero();
  aug.topLeftCorner<2, 2>() = M * t;
  aug.topRightCorner<2, 1>() = b * t;
  const Eigen::Matrix3d e = aug.exp();
  return e.topLeftCorner<2, 2>() * X0 + e.topRightCorner<2, 1>();
}

// The first root of g(t) = c·X(t) − level in (0, t_max] by a 1 ms scan and 200 bisections.
double deadband_first_crossing(const Eigen::Matrix2d& M, const Eigen::Vector2d& b,
                               const Eigen::Vector2d& X0, double level, double sign,
                               double t_max) {
  auto g = [&](double t) { return sign * (deadband_exact(M, b, X0, t)(0) - level); };
  const double g0 = g(0.0);
  double lo = 0.0, hi = -1.0;
  for (double t = 1e-3; t <= t_max; t += 1e-3) {
    if ((g(t) >= 0.0) != (g0 >= 0.0)) {
      hi = t;
      break;
    }
    lo = t;
  }
  REQUIRE(hi > 0.0);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    ((g(mid) >= 0.0) == (g0 >= 0.0) ? lo : hi) = mid;
  }
  return hi;
}

closedloop::SwitchedLoop deadband_loop(bool step, double dwell) {
  return closedloop::SwitchedLoop(deadband_A_open(), deadband_B(), deadband_E(), {0},
                                  {kDbBand, kDbHyst, dwell, step});
}

// Runs the loop on a 0.01 s grid from X0 to t_end with ΔP = dp(t) (held over each step).
template <class Dp>
Eigen::VectorXd deadband_run(closedloop::SwitchedLoop& loop, Eigen::VectorXd X, double t_end,
                             Dp dp) {
  const int steps = static_cast<int>(std::lround(t_end / 0.01));
  for (int k = 0; k < steps; ++k) {
    Eigen::VectorXd f(1);
    f(0) = dp(k * 0.01);
    loop.advance(k * 0.01, (k + 1) * 0.01, f, X);
  }
  return X;
}

// Crossing times located to 1e-10 s (kCrossingToleranceS); the oracle's bisection is exact to
// rounding, so 1e-8 s leaves a margin for the regula falsi's bracket and the two exponentials.
constexpr double kDbSwitchTimeToleranceS = 1e-8;
// States after the switches: the error of the located time (1e-10 s) times |X'| (< 1e-2 pu/s)
// plus the rounding of the exponentials over 1000 steps: 1e-11 pu.
constexpr double kDbStateTolerancePu = 1e-11;

}  // namespace

TEST_CASE("the static deadband is zero inside the band and the shifted or unshifted deviation outside",
          "[closedloop][deadband]") {
  for (double x = -5e-3; x <= 5e-3; x += 1.7e-5) {
    const double inside = std::abs(x) < kDbBand;
    CHECK(closedloop::deadband_value(x, kDbBand, true) == (inside ? 0.0 : x));
    CHECK(closedloop::deadband_value(x, kDbBand, false) ==
          Approx(inside ? 0.0 : x - std::copysign(kDbBand, x)).margin(1e-18));
  }
}

TEST_CASE("a one-region deadband disengages where the exact solution reaches the band and then moves freely",
          "[closedloop][deadband]") {
  const bool step = GENERATE(true, false);
  closedloop::SwitchedLoop loop = deadband_loop(step, 0.0);
  Eigen::Vector2d X0(-5e-3, 0.0);  // beyond −(b + h): engaged at once, with s = −1
  // Engaged: e = −(Δf − s b) = −Δf (+ the non-step's shift −b): X' = (A − E e_fᵀ) X + E c.
  Eigen::Matrix2d A_on = deadband_A_open();
  A_on.col(0) -= deadband_E();
  const Eigen::Vector2d c_on = step ? Eigen::Vector2d::Zero() : Eigen::Vector2d(deadband_E() * -kDbBand);
  const double t1 = deadband_first_crossing(A_on, c_on, X0, -kDbBand, 1.0, 30.0);
  const Eigen::Vector2d X1 = deadband_exact(A_on, c_on, X0, t1);
  const double t_end = 10.0;
  const Eigen::VectorXd X = deadband_run(loop, X0, t_end, [](double) { return 0.0; });
  // Inside the band: the filter decays freely, z = z1 e^{−τ/T}, and 2H Δf' = −D Δf + λ z:
  //   Δf = Δf1 e^{aτ} + (λ/2H) z1 (e^{aτ} − e^{−τ/T}) / (a + 1/T),  a = −D/2H.
  const double a = -kDbD / (2 * kDbH), tau = t_end - t1;
  const double z = X1(1) * std::exp(-tau / kDbT);
  const double df = X1(0) * std::exp(a * tau) +
                    kDbLambda / (2 * kDbH) * X1(1) * (std::exp(a * tau) - std::exp(-tau / kDbT)) /
                        (a + 1.0 / kDbT);
  REQUIRE(loop.switches().size() == 2);  // engaged at 0, disengaged at t1, never again
  CHECK(loop.switches()[0].t_s == 0.0);
  CHECK(loop.switches()[0].engaged);
  CHECK_FALSE(loop.switches()[1].engaged);
  CHECK(std::abs(loop.switches()[1].t_s - t1) <= kDbSwitchTimeToleranceS);
  CHECK(std::abs(X(0) - df) <= kDbStateTolerancePu);
  CHECK(std::abs(X(1) - z) <= kDbStateTolerancePu);
  CHECK(std::abs(X(0)) < kDbBand + kDbHyst);  // the free motion stayed inside the re-engagement band
  CHECK(loop.primary_input(X).norm() == 0.0);
}

TEST_CASE("a disengaged region re-engages at b + h, not before its minimum dwell has passed",
          "[closedloop][deadband]") {
  const double dwell = GENERATE(0.0, 4.0);
  closedloop::SwitchedLoop loop = deadband_loop(true, dwell);
  const Eigen::Vector2d X0(-5e-3, 0.0);
  // A 0.05 pu load step at t = 3 s, after the disengagement, drives Δf through −(b + h).
  const double t_step = 3.0;
  const Eigen::VectorXd X3 = deadband_run(loop, X0, t_step, [](double) { return 0.0; });
  REQUIRE(loop.switches().size() == 2);
  const double t_off = loop.switches()[1].t_s;
  REQUIRE(t_off < t_step);
  const Eigen::Vector2d b = deadband_B() * -0.05;
  const double t_cross =
      t_step + deadband_first_crossing(deadband_A_open(), b, X3, -(kDbBand + kDbHyst), -1.0, 10.0);
  const double expected = std::max(t_cross, t_off + dwell);
  Eigen::VectorXd X = X3;
  for (int k = 300; k < 1000; ++k) {
    Eigen::VectorXd f(1);
    f(0) = -0.05;
    loop.advance(k * 0.01, (k + 1) * 0.01, f, X);
  }
  REQUIRE(loop.switches().size() >= 3);
  CHECK(loop.switches()[2].engaged);
  CHECK(std::abs(loop.switches()[2].t_s - expected) <= kDbSwitchTimeToleranceS);
  if (dwell > 0.0) CHECK(t_cross < t_off + dwell);  // the dwell, not the crossing, decided
}
