// Primary design: the controller block, the exact cost against quadrature, complex-step
// gradients against central differences, a problem with a known optimum for both solvers, and
// the KSA design's reproducibility, bounds and identifiability handling.
#include <catch2/catch.hpp>
#include <random>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "primary/primary_controller.hpp"
#include "primary/interconnected.hpp"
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

TEST_CASE("cost gradients (reverse mode and complex step) match central differences",
          "[primary][cost]") {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    const RegionProblem p = ksa_problem(trial % 4);
    PrimaryParameters th = random_theta(rng);
    std::array<double, 4> g{};
    std::array<double, 4> g_cs{};
    const double f = design_cost_gradient(p, th, g);
    const double f_cs = design_cost_gradient_complex_step(p, th, g_cs);
    const double f_real = design_cost(p, th);
    // The complex path's real part and the real path agree to rounding accumulated through
    // ~10 doublings of the horizon: 1e-11 relative.
    CHECK(f == Approx(f_real).epsilon(1e-11));
    CHECK(f_cs == Approx(f_real).epsilon(1e-11));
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
      CHECK(std::abs(g_cs[static_cast<std::size_t>(k)] - fd) <= 1e-7 * scale);
    }
  }
}

TEST_CASE("reverse-mode (adjoint) gradients match the complex step", "[primary][cost][adjoint]") {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 8; ++trial) {
    CostSettings cost;
    cost.frequency_in_hz = trial % 3 == 2;
    const ConverterSettings conv{0.1, trial % 2 ? 0.25 : 0.1, 0.04};  // equal and unequal lags
    const RegionProblem p = ksa_problem(trial % 4, cost, conv);
    const PrimaryParameters th = random_theta(rng);
    std::array<double, 4> ga{}, gc{}, na{}, nc{};
    const double fa = design_cost_gradient(p, th, ga);
    const double fc = design_cost_gradient_complex_step(p, th, gc);
    const double ya = isolated_nadir_gradient(p, th, na);
    const double yc = isolated_nadir_gradient_complex_step(p, th, nc);
    // Both are exact derivatives of the same evaluation (same doublings, same samples, same
    // argmin); they differ by rounding only, through ~10-15 doublings (cost) or ~10^3 matrix-vector
    // steps (nadir), and by the two exponential routes (complex step of the Padé approximant vs
    // its adjoint Fréchet derivative): 1e-8 of the gradient's scale.
    CHECK(fa == Approx(fc).epsilon(1e-11));
    CHECK(ya == Approx(yc).epsilon(1e-11));
    double gscale = 0.0, nscale = 0.0;
    for (std::size_t k = 0; k < 4; ++k) {
      gscale = std::max(gscale, std::abs(gc[k]) * (k == 2 ? 30.0 : 1.0));
      nscale = std::max(nscale, std::abs(nc[k]) * (k == 2 ? 30.0 : 1.0));
    }
    for (std::size_t k = 0; k < 4; ++k) {
      const double w = k == 2 ? 30.0 : 1.0;  // per unit of the parameter's range
      CAPTURE(trial, k, ga[k], gc[k], na[k], nc[k]);
      CHECK(std::abs(ga[k] - gc[k]) * w <= 1e-8 * gscale);
      CHECK(std::abs(na[k] - nc[k]) * w <= 1e-8 * std::max(nscale, 1e-12));
    }
    // And the nadir gradient against a central difference of the sampled nadir (h = 1e-5 of the
    // range: O(h²) truncation and ~1e-11 rounding, far below 1e-5 of the scale; the argmin
    // sample could only move within ±h if two samples tied to ~1e-6 Hz).
    for (int k = 0; k < 4; ++k) {
      const double h = 1e-5 * (k == 2 ? 30.0 : 1.0);
      auto at = [&](double step) {
        PrimaryParameters q = th;
        (k == 0 ? q.h_c : k == 1 ? q.d_c : k == 2 ? q.kbar_d : q.gamma) += step;
        return isolated_nadir_hz(p, q);
      };
      const double fd = (at(h) - at(-h)) / (2 * h);
      CAPTURE(trial, k, fd, na[static_cast<std::size_t>(k)]);
      CHECK(std::abs(na[static_cast<std::size_t>(k)] - fd) * (k == 2 ? 30.0 : 1.0) <=
            1e-5 * std::max(nscale, 1e-12));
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
  for (NadirEvent event : {NadirEvent::kDesignStep, NadirEvent::kDimensioningIncident}) {
    s.nadir_event = event;
    const PrimaryDesign constrained = design_primary(g, s);
    for (std::size_t i = 0; i < 4; ++i) {
      const RegionDesign& r = constrained.regions[i];
      CAPTURE(r.name, event == NadirEvent::kDesignStep);
      const double dp = event == NadirEvent::kDesignStep ? s.cost.disturbance_pu
                                                         : -g.regions[i].dimensioning_incident_pu;
      CHECK(r.nadir_event_pu == dp);
      // Independent check of the event's nadir: the isolated closed loop's exact trajectory
      // (matrix exponential of the closed primary loop on a 1 ms grid, 10 times finer than the
      // design's sampling; the minimum between two 10 ms samples can lie below both by
      // ~|f''| dt²/8 ~ 1e-4 Hz at most for these responses).
      const model::Model iso = model::build_isolated_region_model(g, i);
      const ClosedLoop cl = close_primary_loop(iso, {r.theta}, s.converter);
      const Eigen::MatrixXd Phi = ffr::lti::expm(Eigen::MatrixXd(cl.A * 1e-3));
      const Eigen::MatrixXd Gam = cl.A.partialPivLu().solve(
          (Phi - Eigen::MatrixXd::Identity(cl.A.rows(), cl.A.rows())) * cl.B_disturbance.col(0) *
          dp);
      Eigen::VectorXd x = Eigen::VectorXd::Zero(cl.A.rows());
      double lowest = 0.0;
      for (int k = 0; k < 20000; ++k) {
        x = Phi * x + Gam;
        lowest = std::min(lowest, x(iso.regions[0].frequency_state) * g.f0_hz);
      }
      CHECK(lowest == Approx(r.event_nadir_with_ibr_hz).margin(1e-4));
      // 1e-6 Hz: SLSQP's constraint tolerance (1e-9) plus the sampling of the nadir.
      CHECK(r.event_nadir_with_ibr_hz >= g.ufls_deviation_hz() + 0.01 - 1e-6);
      CHECK(r.cost >= plain.regions[i].cost * (1 - 1e-9));
    }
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

// The interconnected nadir constraint: its exact gradient against the complex step and central
// differences, the joint design verified by an independent simulation of the closed full model,
// the binding report, and the infeasible case's message.
namespace {

// Every region's lowest Δf (Hz) for every event applied alone, by the closed full model
// (close_primary_loop) discretised exactly at 1 ms, ten times finer than the design's samples.
Eigen::MatrixXd simulated_nadirs(const model::Grid& g, const std::vector<PrimaryParameters>& th,
                                 const ConverterSettings& c, const std::vector<double>& event_pu) {
  const model::Model m = model::build_model(g);
  const ClosedLoop cl = close_primary_loop(m, th, c);
  const lti::ZeroOrderHold zoh = lti::zero_order_hold(cl.A, cl.B_disturbance, 1e-3);
  const int N = m.num_regions();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(N, N);
  for (int k = 0; k < N; ++k) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(cl.A.rows());
    const Eigen::VectorXd w = zoh.Gamma.col(k) * event_pu[static_cast<std::size_t>(k)];
    for (int s = 0; s < 20000; ++s) {
      x = zoh.Phi * x + w;
      for (int j = 0; j < N; ++j)
        out(j, k) = std::min(out(j, k), x(m.regions[static_cast<std::size_t>(j)].frequency_state) *
                                            m.f0_hz);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("interconnected nadir gradients: reverse mode, complex step, central differences",
          "[primary][interconnected]") {
  const model::Grid g = test::load_config("chain3-hydro.json");
  const InterconnectedProblem p = make_interconnected_problem(g, ConverterSettings{}, 0.01, 20.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 2; ++trial) {
    std::vector<PrimaryParameters> th;
    for (int i = 0; i < 3; ++i) th.push_back({2.5 * u(rng), u(rng), 30.0 * u(rng), u(rng)});
    std::vector<Eigen::VectorXd> ga, gc;
    const Eigen::MatrixXd ya = interconnected_nadirs(p, th, &ga);
    const Eigen::MatrixXd yc = interconnected_nadirs_complex_step(p, th, gc);
    // Same samples and argmin; the values differ by rounding in ~10^3 matrix-vector steps.
    CHECK((ya - yc).cwiseAbs().maxCoeff() <= 1e-12 * ya.cwiseAbs().maxCoeff());
    for (std::size_t c = 0; c < ga.size(); ++c) {
      // Both exact derivatives of the same evaluation; they differ by rounding and the two
      // exponential routes (forward Fréchet derivative vs complex step of the trajectory):
      // 1e-8 of the constraint's gradient scale (per unit of each parameter's range).
      Eigen::VectorXd w(12);
      for (int q = 0; q < 12; ++q) w(q) = q % 4 == 2 ? 30.0 : 1.0;
      const double scale = std::max(gc[c].cwiseProduct(w).cwiseAbs().maxCoeff(), 1e-9);
      CAPTURE(trial, c);
      CHECK((ga[c] - gc[c]).cwiseProduct(w).cwiseAbs().maxCoeff() <= 1e-8 * scale);
    }
    // Central differences of one parameter per region (O(h²) with h = 1e-5 of the range).
    for (int i = 0; i < 3; ++i) {
      const int q = (trial + i) % 4;
      const double h = 1e-5 * (q == 2 ? 30.0 : 1.0);
      auto at = [&](double step) {
        std::vector<PrimaryParameters> t = th;
        auto& v = t[static_cast<std::size_t>(i)];
        (q == 0 ? v.h_c : q == 1 ? v.d_c : q == 2 ? v.kbar_d : v.gamma) += step;
        return interconnected_nadirs(p, t);
      };
      const Eigen::MatrixXd fd = (at(h) - at(-h)) / (2 * h);
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) {
          const double a = ga[static_cast<std::size_t>(j + 3 * k)](4 * i + q);
          CAPTURE(trial, i, q, j, k, a, fd(j, k));
          CHECK(std::abs(a - fd(j, k)) <= 1e-5 * std::max(std::abs(a), 1e-3));
        }
    }
  }
}

TEST_CASE("the interconnected design holds on the full model and reports what binds",
          "[primary][interconnected]") {
  const model::Grid g = test::load_config("chain3-hydro.json");
  DesignSettings s;
  s.starts = 2;
  s.nadir_constraint = true;
  s.nadir_model = NadirModel::kInterconnected;
  s.nadir_event = NadirEvent::kDimensioningIncident;
  // The unconstrained design's interconnected nadirs, to put the floor where it binds somewhere.
  DesignSettings free_settings = s;
  free_settings.nadir_constraint = false;
  const PrimaryDesign plain = design_primary(g, free_settings);
  std::vector<PrimaryParameters> th0;
  for (const auto& r : plain.regions) th0.push_back(r.theta);
  std::vector<double> events;
  for (const auto& r : g.regions) events.push_back(-r.dimensioning_incident_pu);
  const Eigen::MatrixXd free_nadirs = simulated_nadirs(g, th0, s.converter, events);
  // Floor 20 % of the way from the lowest free nadir up to 0: binds, and stays reachable.
  const double floor = 0.8 * free_nadirs.minCoeff();
  s.nadir_margin_hz = floor - g.ufls_deviation_hz();
  REQUIRE(s.nadir_margin_hz >= 0.0);
  const PrimaryDesign d = design_primary(g, s);
  REQUIRE(d.interconnected);
  const InterconnectedOutcome& ic = *d.interconnected;
  std::vector<PrimaryParameters> th;
  for (const auto& r : d.regions) th.push_back(r.theta);
  const Eigen::MatrixXd sim = simulated_nadirs(g, th, s.converter, events);
  int binding = 0;
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) {
      CAPTURE(j, k, sim(j, k), ic.nadir_hz(j, k), floor);
      // 10 ms samples vs 1 ms: the sampled minimum lies above the true one by at most
      // |f''| dt²/8 ~ 1e-4 Hz here.
      CHECK(sim(j, k) == Approx(ic.nadir_hz(j, k)).margin(1e-4));
      CHECK(sim(j, k) >= floor - 1e-4);
      const bool bound = ic.nadir_hz(j, k) - floor <= InterconnectedOutcome::kBindingTolerance;
      if (bound) {
        ++binding;
        CHECK(sim(j, k) == Approx(floor).margin(1e-4));
      } else if (ic.nadir_hz(j, k) - floor > 2e-4) {
        CHECK(sim(j, k) > floor);  // not binding in the independent simulation either
      }
    }
  }
  CHECK(binding >= 1);  // the floor was put above the free design's lowest nadir
  // The constrained design costs at least the unconstrained one.
  double c0 = 0.0, c1 = 0.0;
  for (int i = 0; i < 3; ++i) {
    c0 += plain.regions[static_cast<std::size_t>(i)].cost;
    c1 += d.regions[static_cast<std::size_t>(i)].cost;
  }
  CHECK(c1 >= c0 * (1 - 1e-9));

  // A floor no design within the bounds reaches: refused, naming the region and the event.
  s.nadir_margin_hz = -g.ufls_deviation_hz() - 1e-4;  // floor at -0.1 mHz
  try {
    design_primary(g, s);
    FAIL("expected InputError");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    CAPTURE(msg);
    CHECK(msg.find("interconnected nadir constraint cannot be met: region \"") !=
          std::string::npos);
    CHECK(msg.find("for the event in region \"") != std::string::npos);
  }
}
