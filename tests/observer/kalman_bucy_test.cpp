// The CARE solver and the Kalman-Bucy observer: analytic Riccati solutions, residuals and
// definiteness, Hurwitz error dynamics, convergence of the disturbance estimate, and a
// constructed undetectable case.
#include "observer/kalman_bucy.hpp"

#include <catch2/catch.hpp>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "lti/riccati.hpp"
#include "reduce/reduction.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

observer::ObserverModel ksa_observer_model(bool measure_ties = true) {
  const reduce::ReducedModel rm = reduce::reduce_model(test::load_config("ksa-2030.json"), {});
  observer::ObserverModel m{rm.A,           rm.B_disturbance, rm.B_ibr, rm.C,
                            rm.state_names, rm.output_names,  {}};
  for (const auto& r : rm.regions) m.region_names.push_back(r.name);
  if (!measure_ties) {
    m.C = rm.C.topRows(4);
    m.output_names.resize(4);
  }
  return m;
}

}  // namespace

TEST_CASE("CARE: analytic scalar and double-integrator solutions", "[observer][riccati]") {
  // 1 + 2X - X^2 = 0 -> X = 1 + sqrt(2).
  const lti::CareSolution s =
      lti::solve_continuous_care(Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
                                 Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1));
  CHECK(s.X(0, 0) == Approx(1.0 + std::sqrt(2.0)).epsilon(1e-12));
  // LQR of the double integrator, Q = I, R = 1: X = [[sqrt 3, 1], [1, sqrt 3]].
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const lti::CareSolution d = lti::solve_continuous_care(A, B, Eigen::MatrixXd::Identity(2, 2),
                                                         Eigen::MatrixXd::Ones(1, 1));
  CHECK(d.X(0, 0) == Approx(std::sqrt(3.0)).epsilon(1e-12));
  CHECK(d.X(0, 1) == Approx(1.0).epsilon(1e-12));
  CHECK(d.X(1, 1) == Approx(std::sqrt(3.0)).epsilon(1e-12));
  // No stabilising solution: an unstable mode B cannot reach.
  Eigen::MatrixXd Au(2, 2), Bu(2, 1);
  Au << 1, 0, 0, -1;
  Bu << 0, 1;
  REQUIRE_THROWS_WITH(lti::solve_continuous_care(Au, Bu, Eigen::MatrixXd::Identity(2, 2),
                                                 Eigen::MatrixXd::Ones(1, 1)),
                      Catch::StartsWith("solve_continuous_care: no stabilising solution: the "
                                        "mode at lambda = 1 (real part >= 0) is not reached by "
                                        "B (sigma_min([A - lambda I, B]) = 0 relative"));
}

TEST_CASE("CARE: an undamped mode no input reaches has no stabilising solution",
          "[observer][riccati][errors]") {
  // An oscillator at ±1 rad/s beside a reachable stable state: the pair is not stabilisable
  // (the Hautus rank of [A - iI, B] drops), whatever Q and R.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3), B = Eigen::MatrixXd::Zero(3, 1);
  A(0, 1) = 1.0;
  A(1, 0) = -1.0;
  A(2, 2) = -2.0;
  B(2, 0) = 1.0;
  REQUIRE_THROWS_WITH(lti::solve_continuous_care(A, B, Eigen::MatrixXd::Identity(3, 3),
                                                 Eigen::MatrixXd::Ones(1, 1)),
                      Catch::StartsWith("solve_continuous_care: no stabilising solution: the "
                                        "mode at lambda = 0 ") &&
                          Catch::Contains(" 1i (real part >= 0) is not reached by B"));
  // Reached by the input, the same oscillator is stabilised: the check is not a false alarm.
  B(0, 0) = 1.0;
  const lti::CareSolution s = lti::solve_continuous_care(A, B, Eigen::MatrixXd::Identity(3, 3),
                                                         Eigen::MatrixXd::Ones(1, 1));
  CHECK(s.relative_residual < 1e-10);  // a 3-state solve: round-off ~1e-15, with margin
}

TEST_CASE("DARE: analytic scalar solution, a stabilising gain, refusals", "[riccati][dare]") {
  // Scalar a x^2: x = a^2 x - a^2 b^2 x^2 / (r + b^2 x) + q, i.e.
  // b^2 x^2 + (r (1 - a^2) - q b^2) x - q r = 0, the positive root (the stabilising one).
  for (const double a : {1.2, 1.0, 0.5, -2.0}) {
    const double b = 0.5, q = 2.0, r = 3.0;
    const double c1 = r * (1.0 - a * a) - q * b * b;
    const double x = (-c1 + std::sqrt(c1 * c1 + 4.0 * b * b * q * r)) / (2.0 * b * b);
    const lti::DareSolution s = lti::solve_discrete_dare(
        Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
        Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r));
    CAPTURE(a, x, s.X(0, 0));
    // 1e-12 relative: a 1 x 1 pencil, the round-off of a few operations on O(10) numbers.
    CHECK(s.X(0, 0) == Approx(x).epsilon(1e-12));
    CHECK(s.K(0, 0) == Approx(b * x * a / (r + b * b * x)).epsilon(1e-12));
    CHECK(std::abs(a - b * s.K(0, 0)) < 1.0);
    CHECK(s.relative_residual < 1e-14);
  }
  // A 2-state marginal system (a discrete double integrator): the residual of the returned X
  // and a Schur closed loop, by their definitions.
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, 0.1, 0, 1;
  B << 0.005, 0.1;
  const lti::DareSolution d = lti::solve_discrete_dare(A, B, Eigen::MatrixXd::Identity(2, 2),
                                                       Eigen::MatrixXd::Ones(1, 1));
  const double g = 1.0 + (B.transpose() * d.X * B)(0);  // R + Bᵀ X B
  const Eigen::MatrixXd res = A.transpose() * d.X * A - d.X -
                              A.transpose() * d.X * B * B.transpose() * d.X * A / g +
                              Eigen::MatrixXd::Identity(2, 2);
  CHECK(res.norm() / d.X.norm() < 1e-12);  // round-off of a 2 x 2 solve, with margin
  CHECK(lti::eigenvalues(A - B * d.K).cwiseAbs().maxCoeff() < 1.0);
  // No stabilising solution: the mode at 1 that B does not reach (a tie-line loop's kind).
  Eigen::MatrixXd Au(2, 2), Bu(2, 1);
  Au << 1, 0, 0, 0.5;
  Bu << 0, 1;
  REQUIRE_THROWS_WITH(lti::solve_discrete_dare(Au, Bu, Eigen::MatrixXd::Identity(2, 2),
                                               Eigen::MatrixXd::Ones(1, 1)),
                      Catch::StartsWith("solve_discrete_dare: no stabilising solution: the mode "
                                        "at lambda = 1 (|lambda| = 1 >= 1) is not reached by B"));
}

TEST_CASE("KSA observer: certificate, Riccati residual, stable error dynamics", "[observer][ksa]") {
  const observer::KalmanBucyObserver o = observer::design_kalman_bucy(ksa_observer_model(), {});
  REQUIRE(o.A.rows() == 20);
  REQUIRE(o.C.rows() == 8);
  CHECK(o.certificate.detectable);
  // Eigenvalues with Re >= 0: 0 (four disturbance integrators and the tie-line loop).
  REQUIRE(!o.certificate.modes.empty());
  CHECK(std::abs(o.certificate.modes[0].eigenvalue) == 0.0);
  CHECK(o.certificate.rosenbrock_rank_at_zero == 20);
  // Relative residual 1e-10: SB02OD is backward stable; the residual is normalised by
  // ||Q|| + 2 ||A|| ||Σ||.
  CHECK(o.riccati_relative_residual <= 1e-10);
  CHECK((o.Sigma - o.Sigma.transpose()).norm() <= 1e-12 * o.Sigma.norm());
  CHECK(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(o.Sigma).eigenvalues().minCoeff() > 0.0);
  CHECK(o.error_eigenvalues.real().maxCoeff() < 0.0);
  // The filter gain is Σ Cᵀ R⁻¹ (not the predictor's A Σ Cᵀ ...).
  CHECK((o.gain - o.Sigma * o.C.transpose() * o.R.inverse()).norm() <= 1e-14 * o.gain.norm());
}

TEST_CASE("noise-free, the disturbance estimate converges to the true constant disturbance",
          "[observer][ksa]") {
  const observer::ObserverModel m = ksa_observer_model();
  const observer::KalmanBucyObserver o = observer::design_kalman_bucy(m, {});
  const Eigen::Index r = m.A.rows(), n = o.A.rows();
  // Joint system [x; ẑ]: x' = Â x + B̂_d dP,  ẑ' = (A_a − M C_a) ẑ + M Ĉ x.
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(r + n, r + n);
  Eigen::VectorXd dp(4);
  dp << -0.02, 0.0, 0.005, -0.01;
  J.topLeftCorner(r, r) = m.A;
  J.bottomRightCorner(n, n) = o.A - o.gain * o.C;
  J.bottomLeftCorner(n, r) = o.gain * m.C;
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(r + n + 1, r + n + 1);
  aug.topLeftCorner(r + n, r + n) = J;
  aug.block(0, r + n, r, 1) = m.B_disturbance * dp;
  const Eigen::MatrixXd E = ffr::lti::expm(aug * 300.0);
  const Eigen::VectorXd z = E.block(r, r + n, n, 1);  // ẑ(300 s) from rest
  // The slowest error mode of the KSA design is at about -0.08 1/s: after 300 s the initial
  // error (0.02 pu) has decayed by e^{-24} ~ 4e-11, so 1e-9 pu leaves room for the matrix
  // exponential's rounding and nothing for a biased estimate.
  const double slowest = -o.error_eigenvalues.real().maxCoeff();
  CAPTURE(slowest);
  REQUIRE(slowest > 0.07);
  CHECK((z.tail(4) - dp).cwiseAbs().maxCoeff() <= 1e-9);
}

TEST_CASE("without the tie-line flows the loop mode is undetectable and the design is refused",
          "[observer][errors]") {
  // Only the four frequencies measured: the C-S-W loop's circulating flow (the zero
  // eigenvalue of Â) does not show in any frequency.
  REQUIRE_THROWS_WITH(observer::design_kalman_bucy(ksa_observer_model(false), {}),
                      Catch::StartsWith("observer design refused: the mode at lambda = 0 is not "
                                        "detectable from the measured outputs (4 of them); it "
                                        "lives on ") &&
                          Catch::Contains("tie.Central-Southern") &&
                          Catch::Contains("tie.Southern-Western"));
}
