// Primary design: the controller block, the exact cost against quadrature, complex-step
// gradients against central differences, a problem with a known optimum for both solvers, and
// the KSA design's reproducibility, bounds and identifiability handling.
#include <catch2/catch.hpp>
#include <random>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "primary/primary_controller.hpp"
#include "primary/primary_cost.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "test_support.hpp"

using namespace ffr;
using namespace ffr::primary;

namespace {

RegionProblem ksa_problem(int i, const CostSettings& cost = {}, const ConverterSettings& c = {}) {
  const model::Grid g = test::load_config("ksa-2030.json");
  return make_region_problem(model::build_isolated_region_model(g, static_cast<std::size_t>(i)), c,
                             cost);
}

// J by composite Simpson on a 1 ms grid of the exact (matrix-exponential) trajectory.
double cost_by_quadrature(const RegionProblem& p, const PrimaryParameters& th) {
  Eigen::MatrixXd F, H;
  cost_matrices(p, th, F, H);
  const double dt = 1e-3;
  const long n = std::lround(p.cost.horizon_s / dt);
  const Eigen::MatrixXd Phi = ffr::lti::expm(F * dt);
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(F.rows());
  xi(F.rows() - 1) = 1.0;
  const Eigen::Vector3d mu(p.cost.mu_frequency, p.cost.mu_rocof, p.cost.mu_effort);
  double sum = 0.0;
  for (long k = 0; k <= n; ++k) {
    const Eigen::Vector3d w = H * xi;
    const double j = mu.dot(w.cwiseProduct(w));
    sum += j * ((k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0));
    xi = Phi * xi;
  }
  return sum * dt / 3.0 / p.cost.horizon_s;
}

PrimaryParameters random_theta(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return {2.5 * u(rng), u(rng), 30.0 * u(rng), u(rng)};
}

}  // namespace

TEST_CASE("primary block realises F(s)", "[primary]") {
  const PrimaryParameters p{1.1, 0.4, 12.0, 0.6};
  const ConverterSettings c{0.1, 0.25, 0.04};  // T_d != T_c, so both lags are exercised
  const PrimaryBlock<double> b = primary_block(p.h_c, p.d_c, p.kbar_d, p.gamma, c);
  for (double w : {0.0, 0.3, 3.0, 30.0}) {
    const std::complex<double> s(0.0, w);
    const Eigen::Matrix2cd M = s * Eigen::Matrix2cd::Identity() - b.A.cast<std::complex<double>>();
    const std::complex<double> g =
        (b.C.cast<std::complex<double>>() * M.inverse() * b.B.cast<std::complex<double>>())(0) +
        b.D;
    CHECK(std::abs(g - primary_transfer_function(p, c, s)) <= 1e-12 * std::abs(g));
  }
}

TEST_CASE("closed loop with primary: steady state dP / (beta + lambda K_eff)", "[primary]") {
  const model::Grid g = test::load_config("ksa-2030.json");
  const model::Model m = model::build_model(g);
  std::vector<PrimaryParameters> p = {
      {1.2, 0.5, 15, 0.7}, {0.8, 0.4, 12, 0.45}, {1.1, 0.5, 19, 0.8}, {1.1, 0.5, 24, 0.8}};
  const ClosedLoop cl = close_primary_loop(m, p, ConverterSettings{});
  // Isolate each region (no ties) by building its own loop.
  for (int i = 0; i < 4; ++i) {
    const model::Model r = model::build_isolated_region_model(g, static_cast<std::size_t>(i));
    const ClosedLoop c =
        close_primary_loop(r, {p[static_cast<std::size_t>(i)]}, ConverterSettings{});
    const Eigen::VectorXd x = -c.A.partialPivLu().solve(c.B_disturbance.col(0) * -0.02);
    const auto& q = p[static_cast<std::size_t>(i)];
    const double k_eff = (1 - q.gamma) * q.kbar_d + q.gamma * q.d_c;
    const double expected = -0.02 / (r.regions[0].beta_pu + r.regions[0].ibr_share * k_eff);
    CAPTURE(i);
    CHECK(x(0) == Approx(expected).epsilon(1e-10));
    // u_prim = K_eff * (-Δf) at steady state (the last output row).
    CHECK((c.C.row(c.C.rows() - 1) * x)(0) == Approx(-k_eff * expected).epsilon(1e-10));
  }
  CHECK(cl.A.rows() == 42 + 8);
}

TEST_CASE("the exact cost matches Simpson quadrature of the trajectory", "[primary][cost]") {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    CostSettings cost;
    cost.frequency_in_hz = trial % 2 == 1;
    const RegionProblem p = ksa_problem(trial, cost);
    const PrimaryParameters th = random_theta(rng);
    const double exact = design_cost(p, th), quad = cost_by_quadrature(p, th);
    CAPTURE(trial, exact, quad);
    // Simpson at 1 ms: error ~ dt^4 |J''''| with the fastest closed-loop modes at ~50 1/s:
    // (5e-2)^4 / 180 ~ 3e-8 relative at worst.
    CHECK(std::abs(exact - quad) <= 1e-7 * exact);
  }
}

TEST_CASE("complex-step gradients match central differences", "[primary][cost]") {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    const RegionProblem p = ksa_problem(trial % 4);
    PrimaryParameters th = random_theta(rng);
    std::array<double, 4> g{};
    const double f = design_cost_gradient(p, th, g);
    const double f_real = design_cost(p, th);
    // The complex path's real part and the real path agree to rounding accumulated through
    // ~10 doublings of the horizon: 1e-11 relative.
    CHECK(f == Approx(f_real).epsilon(1e-11));
    for (int k = 0; k < 4; ++k) {
      const double h = 1e-3 * (k == 2 ? 30.0 : 1.0);
      auto at = [&](double step) {
        PrimaryParameters q = th;
        (k == 0 ? q.h_c : k == 1 ? q.d_c : k == 2 ? q.kbar_d : q.gamma) += step;
        return design_cost(p, q);
      };
      // Five-point central difference with h = 1e-3 of the range: O(h^4) truncation ~1e-10; the
      // cost itself is only smooth to ~4e-13 relative (its doubling count changes with θ), which
      // the difference amplifies by f / h: ~1e-9. Together: 1e-7 of the gradient's scale.
      const double fd = (-at(2 * h) + 8 * at(h) - 8 * at(-h) + at(-2 * h)) / (12 * h);
      const double scale = std::max(std::abs(fd), f / 30.0);
      CAPTURE(trial, k, 1e9 * (g[static_cast<std::size_t>(k)] - fd) / scale);
      CHECK(std::abs(g[static_cast<std::size_t>(k)] - fd) <= 1e-7 * scale);
    }
  }
}

TEST_CASE("a droop design with an analytic optimum is found by both solvers", "[primary][solver]") {
  // First-order region without governors, 2H x' = -D x + dP + λ u, pure droop u = -K x (T_d ->
  // 0, γ = 0). Over a long horizon J -> (μ1 + μ3 K²) x_ss², x_ss = dP / (D + λ K), minimised at
  // K* = λ μ1 / (μ3 D) = 0.5 * 21 / 1 = 10.5.
  const model::Grid g = test::grid_from_text(R"({"schema": "ffr.grid/1", "name": "first",
    "f0_hz": 50, "ufls_threshold_hz": 49, "regions": [{"name": "R", "damping_pu": 1,
    "ibr_capacity_gw": 5, "units": [{"type": "steam", "capacity_gw": 5, "inertia_h_s": 4,
    "governor": false}]}]})");
  DesignSettings s;
  s.converter = {1e-3, 1e-3, 0.04};
  s.cost.horizon_s = 2000.0;
  s.cost.nadir_dt_s = 0.1;
  s.bounds.lower = {0, 0, 0, 0};
  s.bounds.upper = {2.5, 1, 30, 0};  // γ fixed at 0: droop only
  s.starts = 3;
  for (Backend backend : {Backend::kNlopt, Backend::kIpopt}) {
    s.backend = backend;
    const PrimaryDesign d = design_primary(g, s);
    CAPTURE(static_cast<int>(backend), d.regions[0].solver_point.kbar_d);
    // 1 %: the finite horizon adds the transient, O(τ / T) = O(1e-3) relative, to the cost.
    CHECK(d.regions[0].solver_point.kbar_d == Approx(10.5).epsilon(1e-2));
    CHECK(d.regions[0].solver_point.gamma == 0.0);
  }
}

TEST_CASE("KSA design: solvers agree, same seed same result, bounds, representative",
          "[primary][ksa]") {
  const model::Grid g = test::load_config("ksa-2030.json");
  DesignSettings s;
  s.starts = 3;
  s.threads = 2;
  const PrimaryDesign a = design_primary(g, s);
  s.threads = 1;
  const PrimaryDesign b = design_primary(g, s);
  s.backend = Backend::kIpopt;
  const PrimaryDesign c = design_primary(g, s);
  auto strip_times = [](io::Json j) {
    for (auto& r : j["regions"])
      for (auto& st : r["starts"]) st.erase("time_s");
    return j;
  };
  // The same seed gives the same primary.json whatever the thread count (times aside).
  CHECK(strip_times(to_json(to_artifact(a))) == strip_times(to_json(to_artifact(b))));
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(a.regions[i].name);
    // NLopt and Ipopt optima within 1e-6 relative in cost (the optimum is a flat 2-D set, so
    // the four parameters differ). k_eff and m_eff within 1 %: the cost is flat along m_eff in
    // Eastern (3.69 s of synchronous inertia), where 1e-6 in cost allows ~2e-3 in m_eff.
    CHECK(c.regions[i].cost == Approx(a.regions[i].cost).epsilon(1e-6));
    CHECK(c.regions[i].k_eff == Approx(a.regions[i].k_eff).epsilon(1e-2));
    CHECK(c.regions[i].m_eff == Approx(a.regions[i].m_eff).epsilon(1e-2));
    CHECK_FALSE(a.regions[i].identifiable);
    for (const auto& st : a.regions[i].starts) {
      const std::array<double, 4> x{st.end.h_c, st.end.d_c, st.end.kbar_d, st.end.gamma};
      const std::array<double, 4> x0{st.start.h_c, st.start.d_c, st.start.kbar_d, st.start.gamma};
      for (std::size_t k = 0; k < 4; ++k) {
        CHECK(x[k] >= s.bounds.lower[k]);
        CHECK(x[k] <= s.bounds.upper[k]);
        CHECK(x0[k] >= s.bounds.lower[k]);
        CHECK(x0[k] <= s.bounds.upper[k]);
      }
    }
    // The representative is on the optimal set: same k_eff, m_eff, same cost.
    const PrimaryParameters& t = a.regions[i].theta;
    CHECK((1 - t.gamma) * t.kbar_d + t.gamma * t.d_c == Approx(a.regions[i].k_eff).epsilon(1e-9));
    CHECK(2 * t.gamma * t.h_c == Approx(a.regions[i].m_eff).epsilon(1e-9));
    const RegionProblem p = ksa_problem(static_cast<int>(i));
    CHECK(design_cost(p, t) == Approx(a.regions[i].cost).epsilon(1e-10));
  }
  // With T_d != T_c the four parameters are identifiable and nothing is re-chosen.
  s.backend = Backend::kNlopt;
  s.converter.t_c_s = 0.2;
  s.starts = 1;
  const PrimaryDesign d = design_primary(g, s);
  CHECK(d.regions[0].identifiable);
  CHECK(d.regions[0].theta.kbar_d == d.regions[0].solver_point.kbar_d);
}

TEST_CASE("the UFLS-constrained design keeps the isolated nadir above UFLS + margin",
          "[primary][ksa]") {
  const model::Grid g = test::load_config("ksa-2030.json");
  DesignSettings s;
  s.starts = 2;
  const PrimaryDesign plain = design_primary(g, s);
  s.nadir_constraint = true;
  s.nadir_margin_hz = 0.01;
  const PrimaryDesign constrained = design_primary(g, s);
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(constrained.regions[i].name);
    // 1e-6 Hz: SLSQP's constraint tolerance (1e-9) plus the sampling of the nadir.
    CHECK(constrained.regions[i].nadir_with_ibr_hz >= g.ufls_deviation_hz() + 0.01 - 1e-6);
    CHECK(constrained.regions[i].cost >= plain.regions[i].cost * (1 - 1e-9));
  }
}

TEST_CASE("bad design settings are refused", "[primary][errors]") {
  DesignSettings s;
  s.bounds.lower[2] = 40.0;
  REQUIRE_THROWS_WITH(s.Validate(),
                      "design-primary: /bounds/kbar_d_pu: got [40, 30]; expected "
                      "[min, max] with min <= max");
  s = DesignSettings{};
  s.bounds.lower[0] = -1.0;
  REQUIRE_THROWS_AS(s.Validate(), InputError);
}
