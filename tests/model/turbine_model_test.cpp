// Each turbine-governor block against its closed-form transfer function, its static gain, and
// (hydro) the non-minimum-phase initial response; and each block inside a region.
#include "model/turbine_model.hpp"

#include <catch2/catch.hpp>
#include <complex>

#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;
using namespace ffr::model;

namespace {

std::complex<double> realisation_response(const TurbineBlock& b, std::complex<double> s) {
  const Eigen::Index n = b.A.rows();
  Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - b.A.cast<std::complex<double>>();
  Eigen::VectorXcd x = M.partialPivLu().solve(b.B.cast<std::complex<double>>());
  return (b.C.cast<std::complex<double>>() * x)(0);
}

// A non-default parameter set for each model, so that no two time constants coincide and the
// test would see a swapped one.
ParameterValues perturbed(const TurbineModel& m) {
  ParameterValues p = default_parameters(m);
  double f = 1.1;
  for (auto& [k, v] : p) {
    if (v != 0.0 && k != "f_hp") v *= f;
    f += 0.07;
  }
  if (m.name() == "gas_rowen") p["x_s"] = 0.02;  // exercise the governor lead
  return p;
}

}  // namespace

TEST_CASE("turbine blocks realise their transfer functions", "[model][turbine]") {
  const std::string name = GENERATE(as<std::string>{}, "steam_reheat", "gas_rowen", "hydro");
  const TurbineModel& m = *find_turbine_model(name);
  const bool use_defaults = GENERATE(true, false);
  const ParameterValues p = use_defaults ? default_parameters(m) : perturbed(m);
  CAPTURE(name, use_defaults);
  const TurbineBlock b = m.block(p);
  REQUIRE(b.A.rows() == static_cast<Eigen::Index>(b.state_names.size()));
  // Relative 1e-11: both sides are a handful of complex floating-point operations on O(1)
  // quantities; a wrong coefficient shows up at O(1e-2) or more.
  for (double w : {0.0, 0.01, 0.1, 0.5, 1.0, 3.0, 10.0, 100.0}) {
    const std::complex<double> s(0.0, w);
    const auto expected = m.transfer_function(p, s);
    const auto got = realisation_response(b, s);
    CAPTURE(w, expected, got);
    CHECK(std::abs(got - expected) <= 1e-11 * std::max(1.0, std::abs(expected)));
  }
  // Static gain: closed form vs -C A^-1 B of the realisation.
  const double dc = -(b.C * b.A.partialPivLu().solve(b.B))(0);
  CHECK(dc == Approx(m.static_gain(p)).epsilon(1e-12));
}

TEST_CASE("static gains are the documented ones", "[model][turbine]") {
  const auto steam = default_parameters(*find_turbine_model("steam_reheat"));
  CHECK(find_turbine_model("steam_reheat")->static_gain(steam) == Approx(20.0).epsilon(1e-15));
  const auto gas = default_parameters(*find_turbine_model("gas_rowen"));
  // W K3 k_T = 25 * 0.77 * 1.3 (case sheet: "static gain 25 * 0.77 * 1.3 ~ 25, 4 % droop").
  CHECK(find_turbine_model("gas_rowen")->static_gain(gas) ==
        Approx(25.0 * 0.77 * 1.3).epsilon(1e-15));
  const auto hydro = default_parameters(*find_turbine_model("hydro"));
  CHECK(find_turbine_model("hydro")->static_gain(hydro) == Approx(20.0).epsilon(1e-15));
}

TEST_CASE("hydro step response dips first (non-minimum-phase water column)", "[model][turbine]") {
  const TurbineModel& m = *find_turbine_model("hydro");
  const ParameterValues p = default_parameters(m);
  const TurbineBlock b = m.block(p);
  // Initial value of the unit-step response: lim s->inf G(s) = 0 (strictly proper), initial
  // slope lim s->inf s G(s) = -2 / (R_t T_G) from the closed form.
  CHECK((b.C * b.B)(0) == Approx(-2.0 / (p.at("r_t_pu") * p.at("t_g_s"))).epsilon(1e-12));
  // Step response by the matrix exponential of the augmented system [[A, B], [0, 0]].
  const Eigen::Index n = b.A.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = b.A;
  aug.topRightCorner(n, 1) = b.B;
  auto step = [&](double t) {
    Eigen::MatrixXd E = ffr::lti::expm(aug * t);
    return (b.C * E.topRightCorner(n, 1))(0);
  };
  double minimum = 0.0;
  for (double t = 0.01; t < 1.0; t += 0.01) minimum = std::min(minimum, step(t));
  CHECK(minimum < -0.5);  // the wrong-way response is a large fraction of the static gain (20)
  // Eventually the response reaches the static gain 1/R_p (time constants up to 38 s).
  CHECK(step(600.0) == Approx(20.0).epsilon(1e-6));
}

TEST_CASE("each unit type inside a single region reaches D + kappa G(0)", "[model][turbine]") {
  const std::string type = GENERATE(as<std::string>{}, "steam", "gas", "ccgt", "hydro");
  CAPTURE(type);
  const std::string text = R"({"schema": "ffr.grid/1", "name": "one", "f0_hz": 50,
    "ufls_threshold_hz": 49, "regions": [{"name": "R", "damping_pu": 0.7, "ibr_capacity_gw": 2,
    "units": [{"type": ")" +
                           type + R"(", "capacity_gw": 3, "inertia_h_s": 4}]}]})";
  const Grid g = test::grid_from_text(text);
  const Model m = build_model(g);
  const UnitType& ut = *find_unit_type(type);
  const TurbineModel& tm = *find_turbine_model(ut.model);
  const double kappa = 3.0 / 5.0;
  const double beta = 0.7 + kappa * tm.static_gain(default_parameters(tm));
  // Steady state of x' = A x + B dP: x = -A^-1 B dP; Δf = dP / beta.
  const Eigen::VectorXd x = -m.A.partialPivLu().solve(m.B_disturbance.col(0) * -0.01);
  CHECK(x(0) == Approx(-0.01 / beta).epsilon(1e-12));
  CHECK(m.regions[0].beta_pu == Approx(beta).epsilon(1e-14));
  CHECK(m.regions[0].inertia_h_s == Approx(3.0 * 4.0 / 5.0).epsilon(1e-15));
  CHECK(m.num_states() == 1 + static_cast<int>(tm.block(default_parameters(tm)).A.rows()));
}
