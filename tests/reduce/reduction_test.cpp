// The reduced KSA model against the full one: orders, the assembled structure, DC gains and
// step responses; the order rules.
#include "reduce/reduction.hpp"

#include <catch2/catch.hpp>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

// Δf of every region (Hz) for a step dP at t = 0, sampled every dt over [0, T], exact.
Eigen::MatrixXd step_outputs(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const Eigen::MatrixXd& C, const Eigen::VectorXd& dp, double dt,
                             int steps) {
  const Eigen::Index n = A.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = A * dt;
  aug.topRightCorner(n, 1) = B * dp * dt;
  const Eigen::MatrixXd E = ffr::lti::expm(aug);
  Eigen::MatrixXd y(steps + 1, C.rows());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  for (int k = 0; k <= steps; ++k) {
    y.row(k) = (C * x).transpose();
    x = E.topLeftCorner(n, n) * x + E.topRightCorner(n, 1);
  }
  return y;
}

}  // namespace

TEST_CASE("KSA 2030 reduces 42 -> 28 -> 16 and tracks the full model", "[reduce][ksa]") {
  const model::Grid g = test::load_config("ksa-2030.json");
  const reduce::ReducedModel rm = reduce::reduce_model(g, {});
  CHECK(rm.num_full_states == 42);
  CHECK(rm.num_minimal_states == 28);
  REQUIRE(rm.A.rows() == 16);
  CHECK(rm.C.rows() == 8);
  for (const auto& r : rm.regions) {
    CAPTURE(r.name);
    CHECK(r.order_reduced == 3);
    CHECK(r.error_hinf <= r.error_bound + 2e-9 * r.hsv(0));
    // |G(0) - G_r(0)| <= ||G - G_r||_inf.
    CHECK(std::abs(r.dc_gain_full - r.dc_gain_reduced) <= r.error_hinf * (1 + 1e-9));
  }
  // Western: rho(3) = 99.6 % (sum of HSVs), 99.99 % as the ratio of squares (case sheet).
  CHECK(rm.regions[3].rho == Approx(0.9959).margin(5e-5));
  CHECK(rm.regions[3].rho_squared > 0.9999);
  // The tie-line loop's zero eigenvalue survives the reduction; the rest is stable.
  const Eigen::VectorXcd eig = ffr::lti::eigenvalues(rm.A);
  int zeros = 0;
  double worst = -1e300;
  for (Eigen::Index k = 0; k < rm.A.rows(); ++k) {
    const auto l = eig(k);
    if (std::abs(l) < 1e-9)
      ++zeros;
    else
      worst = std::max(worst, l.real());
  }
  CHECK(zeros == 1);
  CHECK(worst < 0.0);

  // Step responses of the assembled models, 0.02 pu load step in each region in turn.
  const model::Model full = model::build_model(g);
  for (int i = 0; i < 4; ++i) {
    Eigen::VectorXd dp = Eigen::VectorXd::Zero(4);
    dp(i) = -0.02;
    const Eigen::MatrixXd yf = step_outputs(full.A, full.B_disturbance, full.C, dp, 0.05, 600);
    const Eigen::MatrixXd yr = step_outputs(rm.A, rm.B_disturbance, rm.C, dp, 0.05, 600);
    const double err_hz = 60.0 * (yf.leftCols(4) - yr.leftCols(4)).cwiseAbs().maxCoeff();
    const double nadir_hz = 60.0 * yf.leftCols(4).cwiseAbs().maxCoeff();
    CAPTURE(i, err_hz, nadir_hz);
    // Within 1 % of the nadir: the regional H-inf errors are <= 2.2e-3 pu/pu against DC gains
    // of ~0.1-0.2 (1-2 %), and a step's peak error is a fraction of that.
    CHECK(err_hz <= 0.01 * nadir_hz);
    // Tie flows (pu of 120 GW) within 1 % of their largest value.
    const double tie_err = (yf.rightCols(4) - yr.rightCols(4)).cwiseAbs().maxCoeff();
    CHECK(tie_err <= 0.01 * yf.rightCols(4).cwiseAbs().maxCoeff());
  }
}

TEST_CASE("order rules: fixed, energy, H-inf bound, per region", "[reduce]") {
  const model::Grid g = test::load_config("ksa-2030.json");
  reduce::ReductionOptions o;
  o.rule = reduce::OrderRule::kEnergy;
  o.energy = 0.999;
  const reduce::ReducedModel e = reduce::reduce_model(g, o);
  for (const auto& r : e.regions) {
    CAPTURE(r.name);
    CHECK(r.rho >= 0.999);
    if (r.order_reduced > 1)
      CHECK(r.rho_by_order[static_cast<std::size_t>(r.order_reduced - 2)] < 0.999);
  }
  o.rule = reduce::OrderRule::kHinfBound;
  o.hinf_bound = 1e-4;
  const reduce::ReducedModel b = reduce::reduce_model(g, o);
  for (const auto& r : b.regions) {
    CAPTURE(r.name);
    CHECK(r.error_bound <= 1e-4);
    CHECK(r.error_hinf <= r.error_bound + 2e-9 * r.hsv(0));
  }
  o.rule = reduce::OrderRule::kFixed;
  o.order = 10;  // above every minimal order: clamped to it
  o.region_orders = {{"Western", 2}};
  const reduce::ReducedModel f = reduce::reduce_model(g, o);
  CHECK(f.regions[0].order_reduced == 5);
  CHECK(f.regions[1].order_reduced == 7);
  CHECK(f.regions[3].order_reduced == 2);
  CHECK(f.A.rows() == 5 + 7 + 5 + 2 + 4);
  o.region_orders = {{"Northern", 2}};
  REQUIRE_THROWS_WITH(reduce::reduce_model(g, o),
                      "reduction: region \"Northern\" is not in grid \"ksa-2030\"; expected one of "
                      "\"Central\", \"Eastern\", \"Southern\", \"Western\"");
}

TEST_CASE("a tolerance that removes everything is refused", "[reduce][errors]") {
  reduce::ReductionOptions o;
  o.minimal.tolerance = 0.5;
  REQUIRE_THROWS_WITH(
      reduce::reduce_model(test::load_config("ksa-2030.json"), o),
      Catch::StartsWith(
          "reduce-model: the minimal realisation of region \"Central\" has no states"));
}

TEST_CASE("the chain grid with hydro reduces too", "[reduce]") {
  const reduce::ReducedModel rm = reduce::reduce_model(test::load_config("chain3-hydro.json"), {});
  for (const auto& r : rm.regions) {
    CAPTURE(r.name);
    CHECK(r.order_minimal <= r.order_full);
    // Equality is attained with one neglected HSV; slack as in the lti tests.
    CHECK(r.error_hinf <= r.error_bound + 2e-9 * r.hsv(0));
  }
}
