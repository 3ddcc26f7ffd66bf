// The PI-AGC baseline on its own: the ACE integrator rows against the ACE formed from the
// model's outputs, the dispatch law against values worked by hand; the gain rule and the
// sampled-data stability check against a closed-form first-order case, the full spectrum and a
// long CVODE run.
#include <catch2/catch.hpp>
#include <algorithm>
#include <complex>
#include <random>

#include "closedloop/closed_loop.hpp"
#include "closedloop/loop_system.hpp"
#include "closedloop/pi_agc.hpp"
#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;

TEST_CASE("PI-AGC: the integrator rows are the area control error of every region",
          "[closedloop][agc]") {
  for (const char* grid : {"ksa-2030.json", "chain3-hydro.json"}) {
    CAPTURE(grid);
    const model::Model m = model::build_model(test::load_config(grid));
    const int N = m.num_regions(), L = m.num_tie_lines(), n = m.num_states();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N + 3, n);
    closedloop::add_ace_integrators(m, 3, A);
    CHECK(A.topRows(3).isZero(0.0));  // nothing outside its rows
    std::mt19937_64 rng(7);
    std::normal_distribution<double> g;
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd x(n);
      for (int j = 0; j < n; ++j) x(j) = g(rng);
      // Oracle: the outputs y = C x (Δf in pu, then the tie flows in pu of S_base) and the
      // ACE's definition, with each line's flow leaving its "from" region.
      const Eigen::VectorXd y = m.C * x;
      Eigen::VectorXd ace(N);
      for (int i = 0; i < N; ++i) ace(i) = m.regions[static_cast<std::size_t>(i)].beta_pu * y(i);
      for (int l = 0; l < L; ++l) {
        const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
        const double p_gw = y(N + l) * m.system_base_gw;
        ace(t.from_region) += p_gw / m.regions[static_cast<std::size_t>(t.from_region)].base_gw;
        ace(t.to_region) -= p_gw / m.regions[static_cast<std::size_t>(t.to_region)].base_gw;
      }
      const Eigen::VectorXd rows = A.bottomRows(N) * x;
      // Tolerance 1e-12 relative: the same few products summed in another order.
      CHECK((rows - ace).norm() <= 1e-12 * std::max(1.0, ace.norm()));
      // Property: the tie terms cancel in the system-wide sum Σ S_T(i) (ACE_i − β_i Δf_i).
      double tie_power = 0.0;
      for (int i = 0; i < N; ++i) {
        const auto& r = m.regions[static_cast<std::size_t>(i)];
        tie_power += r.base_gw * (rows(i) - r.beta_pu * y(i));
      }
      CHECK(std::abs(tie_power) <= 1e-12 * m.system_base_gw * (1.0 + y.tail(L).cwiseAbs().sum()));
    }
  }
}

TEST_CASE("PI-AGC: the dispatch is -K_I integral(ACE) / lambda, clipped to the headroom",
          "[closedloop][agc]") {
  // K_I = 0.1 1/s, P* = 0.8 (headroom μ in [-0.8, 0.2]); λ = 0.5, 0.25 and 0 (no IBR).
  const closedloop::PiAgc agc(0.1, 0.8, {0.5, 0.25, 0.0});
  Eigen::VectorXd u(3);
  Eigen::VectorXd integral(3), u_prim(3);
  integral << 0.2, -0.04, 0.0;
  u_prim << 0.05, -0.1, 0.0;
  agc.dispatch(integral, u_prim, u);
  // By hand: -0.1 * 0.2 / 0.5 = -0.04 inside [-0.85, 0.15]; -0.1 * -0.04 / 0.25 = 0.016 inside
  // [-0.7, 0.3]; 0 for no error.
  CHECK(u(0) == Approx(-0.04).epsilon(1e-15));
  CHECK(u(1) == Approx(0.016).epsilon(1e-15));
  CHECK(u(2) == 0.0);
  // Clipped: the command would push μ = u_prim + u outside the headroom.
  integral << -2.0, 4.0, 1e-3;
  agc.dispatch(integral, u_prim, u);
  CHECK(u(0) == Approx(0.2 - 0.05).epsilon(1e-15));   // 0.4 clipped to 1 - P* - u_prim
  CHECK(u(1) == Approx(-0.8 + 0.1).epsilon(1e-15));   // -1.6 clipped to -P* - u_prim
  CHECK(u(2) == Approx(-0.8).epsilon(1e-15));          // λ = 0 taken as 1e-9: a huge command
}

// ---------------------------------------------------------------------------------------------
// The gain rule and the sampled-data stability check (docs/closed_loop.md, "Gain rule").


namespace {

// One region, one governor-less unit: 2H Δf' = −D Δf + ΔP + λ u, a first-order plant with
// β = D and τ = 2H/D; S_T = 8 + 2 GW, H = 8·4/10 = 3.2 s, D = 1.0, λ = 0.2.
model::Grid first_order_grid() {
  return test::grid_from_text(R"({
    "schema": "ffr.grid/1", "name": "first-order", "f0_hz": 50.0, "ufls_threshold_hz": 49.2,
    "system_base_gw": 10.0,
    "regions": [{"name": "A", "damping_pu": 1.0, "ibr_capacity_gw": 2.0,
                 "units": [{"type": "steam", "capacity_gw": 8.0, "inertia_h_s": 4.0,
                            "governor": false}]}],
    "tie_lines": []})");
}

model::Grid ring3_hydro() {
  return model::load_grid(test::source_path("tests/data/ring3-hydro.json"));
}

// The largest |eigenvalue| of M after removing the `drop` eigenvalues nearest to 1.
double radius_without_ones(const Eigen::MatrixXd& M, int drop) {
  const Eigen::VectorXcd ev = lti::eigenvalues(M);
  std::vector<std::complex<double>> v(ev.data(), ev.data() + ev.size());
  std::sort(v.begin(), v.end(), [](auto a, auto b) { return std::abs(a - 1.0) < std::abs(b - 1.0); });
  double r = 0.0;
  for (std::size_t j = static_cast<std::size_t>(drop); j < v.size(); ++j) r = std::max(r, std::abs(v[j]));
  return r;
}

// M = Φ − Γ K C_z formed here from the loop (the same matrix agc_stability analyses).
Eigen::MatrixXd sampled_loop(const model::Model& m, const closedloop::LoopSystem& loop,
                             const std::vector<double>& k, double T) {
  const lti::ZeroOrderHold d = lti::zero_order_hold(loop.A, loop.B_ibr, T);
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(m.num_regions(), loop.layout.size);
  for (int i = 0; i < m.num_regions(); ++i)
    K(i, loop.layout.agc.first + i) = k[static_cast<std::size_t>(i)] / m.regions[static_cast<std::size_t>(i)].ibr_share;
  return d.Phi - d.Gamma * K;
}

}  // namespace

TEST_CASE("PI-AGC stability: a first-order region with integral AGC has the closed-form sampled poles",
          "[closedloop][agc][stability]") {
  const model::Model m = model::build_model(first_order_grid());
  REQUIRE(m.num_states() == 1);
  const auto& r = m.regions[0];
  const double D = r.damping_pu, H = r.inertia_h_s, tau = 2.0 * H / D;
  REQUIRE(r.beta_pu == Approx(D).epsilon(1e-15));
  const closedloop::LoopSystem loop = closedloop::assemble_loop(m, nullptr, nullptr, true);
  // Oracle (worked by hand, docs/closed_loop.md): with P_u = −K z_k held over [0, T],
  //   Δf_{k+1} = a Δf_k − (1 − a) K z_k / D
  //   z_{k+1}  = D τ (1 − a) Δf_k + (1 − K (T − τ (1 − a))) z_k,      a = e^{−T/τ},
  // whose poles are the roots of p² − tr p + det.
  for (double T : {2.0, 4.0, 6.0}) {
    for (double K : {0.01, 0.1, 0.3, 0.6, 1.0, 2.0}) {
      CAPTURE(T, K);
      const double a = std::exp(-T / tau);
      const double m11 = a, m12 = -(1 - a) * K / D, m21 = D * tau * (1 - a),
                   m22 = 1 - K * (T - tau * (1 - a));
      const std::complex<double> tr = m11 + m22, det = m11 * m22 - m12 * m21;
      const std::complex<double> disc = std::sqrt(tr * tr - 4.0 * det);
      const double rho = std::max(std::abs((tr + disc) / 2.0), std::abs((tr - disc) / 2.0));
      const closedloop::AgcStability st = closedloop::agc_stability(m, loop, {K}, T);
      // Tolerance 1e-9: the 3x3 exponential is exact to ~1e-15; a double root (the
      // discriminant near 0) loses half the digits, sqrt(1e-16) = 1e-8, which these cases avoid.
      CHECK(st.spectral_radius == Approx(rho).margin(1e-9));
      CHECK(st.structural_modes == 0);
      CHECK(st.stable == (rho <= 1.0 + closedloop::kAgcStabilityTolerance));
    }
  }
  // K = 2 at T = 6 s overshoots (the flip limit of the quasi-static loop is K T ≈ 2): unstable.
  CHECK_FALSE(closedloop::agc_stability(m, loop, {2.0}, 6.0).stable);
  CHECK(closedloop::agc_stability(m, loop, {0.1}, 4.0).stable);
}

TEST_CASE("PI-AGC gain rule: the factor of a first-order region is its settled ACE per unit step",
          "[closedloop][agc][rule]") {
  const model::Model m = model::build_model(first_order_grid());
  const closedloop::LoopSystem loop = closedloop::assemble_loop(m, nullptr, nullptr, true);
  const double tau = 2.0 * m.regions[0].inertia_h_s / m.regions[0].damping_pu;
  // Oracle: β Δf(t) = 1 − e^{−t/τ} rises monotonically; its largest value on the rule's grid is
  // at the horizon max(120 s, 30 T_s). Tolerance 1e-12: 12000 exact steps, round-off only.
  for (double T : {2.0, 4.0, 6.0}) {
    const auto g = closedloop::agc_rule_factors(m, loop, T);
    const double horizon = std::max(120.0, 30.0 * T);
    CHECK(g[0].g == Approx(1.0 - std::exp(-horizon / tau)).margin(1e-12));
    CHECK(g[0].peak_time_s == Approx(horizon).margin(1e-9));
    // The rule's period is max(T_s, t_peak): the horizon here.
    const std::vector<double> k = closedloop::agc_rule_gains(g, T);
    CHECK(k[0] * horizon * g[0].g == Approx(closedloop::kAgcRuleLoopGain).epsilon(1e-14));
  }
}

TEST_CASE("PI-AGC stability: the tie-line cycle's mode at 1 is set aside, the rest of the spectrum kept",
          "[closedloop][agc][stability]") {
  const model::Model m = model::build_model(ring3_hydro());
  REQUIRE(m.num_tie_lines() == 3);
  const closedloop::LoopSystem loop = closedloop::assemble_loop(m, nullptr, nullptr, true);
  for (double K : {0.005, 0.02, 0.1}) {
    CAPTURE(K);
    const std::vector<double> k(3, K);
    const closedloop::AgcStability st = closedloop::agc_stability(m, loop, k, 4.0);
    // A ring of 3 lines on 3 regions has one independent cycle.
    CHECK(st.structural_modes == 1);
    CHECK(st.structural_residual <= 1e-12);
    // Oracle: all eigenvalues of the same M (no deflation), the one nearest 1 removed. The
    // cycle's eigenvalue is exactly 1 (to ~1e-14), so the two agree to the eigenvalue solver's
    // accuracy on this non-normal matrix (1e-9).
    const Eigen::MatrixXd M = sampled_loop(m, loop, k, 4.0);
    CHECK(st.spectral_radius == Approx(radius_without_ones(M, 1)).margin(1e-9));
  }
}

namespace {

// The ring's primary design (two starts, as the closed-loop tests design KSA's), made once.
const primary::PrimaryArtifact& ring_primary() {
  static const primary::PrimaryArtifact p = [] {
    primary::DesignSettings s;
    s.starts = 2;
    return primary::to_artifact(primary::design_primary(ring3_hydro(), s));
  }();
  return p;
}

// The hydro ring with its primary design and a step in R1 at t = 0, K_I given.
closedloop::RunInputs ring_run(double gain, double duration, double step_pu,
                               sim::Propagator prop, bool with_primary = true) {
  closedloop::RunInputs in;
  in.model = model::build_model(ring3_hydro());
  sim::Scenario& s = in.scenario;
  s.name = "ring";
  s.source_file = "ring-scenario";
  s.duration_s = duration;
  sim::StepEvent e;
  e.region = "R1";
  e.region_index = 0;
  e.time_s = 0.0;
  e.magnitude_pu = step_pu;
  s.events.push_back(e);
  s.control.present = true;
  s.control.primary = with_primary;
  if (with_primary) in.primary = ring_primary();
  s.control.secondary = sim::Secondary::kPiAgc;
  s.control.first_instant_s = 1.0;
  s.control.agc_period_s = 4.0;
  s.control.agc_gain_rule = false;
  s.control.agc_integral_gain = gain;
  s.control.agc_allow_unstable = true;
  s.control.propagator = prop;
  return in;
}

}  // namespace

TEST_CASE("PI-AGC stability: the spectral radius is the growth rate of a long CVODE run",
          "[closedloop][agc][stability]") {
  // Oracle: the run itself, propagated by CVODE (not by the matrix exponential), sampled at the
  // dispatches t_k = 1 + 4k s. With a constant disturbance X_k is affine in k, so the increments
  // of the setpoint u_{k+1} − u_k follow M^k; their window maxima grow (or decay) by ρ per
  // period once the dominant mode leads. K = 0.1 decays, K = 0.15 grows; the steps keep every
  // state between 1e3 times CVODE's absolute tolerance and well below the clip (linear).
  for (const auto& [K, step, periods] :
       {std::tuple{0.1, -1e-3, 142}, std::tuple{0.15, -1e-7, 52}, std::tuple{0.2, -1e-12, 30}}) {
    CAPTURE(K);
    closedloop::RunInputs in = ring_run(K, 4.0 * periods + 1.5, step, sim::Propagator::kCvode);
    in.scenario.integrator.absolute_tolerance = 1e-16;  // the decaying case ends near 1e-9 pu
    const closedloop::RunResult r = closedloop::run(in);
    REQUIRE(r.agc);
    std::vector<Eigen::VectorXd> u;
    for (std::size_t i = 0; i < r.t_s.size(); ++i) {
      const double k = (r.t_s[i] - 1.0) / 4.0;
      if (k >= 0 && std::abs(k - std::round(k)) < 1e-9 &&
          static_cast<double>(u.size()) < k + 0.5)
        u.push_back(r.u_secondary.row(static_cast<Eigen::Index>(i)).transpose());
    }
    REQUIRE(u.size() >= static_cast<std::size_t>(periods));
    auto window_max = [&](std::size_t first, std::size_t len) {
      double v = 0.0;
      for (std::size_t k = first; k < first + len; ++k) v = std::max(v, (u[k + 1] - u[k]).norm());
      return v;
    };
    const std::size_t late = static_cast<std::size_t>(periods) - 12, early = late / 2;
    const double rate =
        std::pow(window_max(late, 10) / window_max(early, 10), 1.0 / static_cast<double>(late - early));
    // Tolerance 3e-3 relative: window maxima of an oscillating mode sample its envelope only
    // to within a period's phase, and the subdominant modes fade only as (|λ_2|/ρ)^k.
    CHECK(rate == Approx(r.agc->stability.spectral_radius).epsilon(3e-3));
  }
}

TEST_CASE("PI-AGC: an unstable gain on the hydro ring is refused before the run, and the rule's gain is stable on it and on KSA",
          "[closedloop][agc][rule]") {
  closedloop::RunInputs in = ring_run(0.15, 20.0, -0.02, sim::Propagator::kZeroOrderHold);
  in.scenario.control.agc_allow_unstable = false;
  REQUIRE_THROWS_AS(closedloop::run(in), InputError);
  REQUIRE_THROWS_WITH(
      closedloop::run(in),
      Catch::Matches("ring-scenario: /control/agc/integral_gain_per_s: the PI-AGC loop is "
                     "unstable: spectral radius [0-9.]+ of the sampled-data loop \\(plant, "
                     "primary, ACE integrators, zero-order hold at the 4 s period; expected at "
                     "most 1 \\+ 1e-06\\) with K_I = 0.15 1/s \\(the scenario's\\); the gain rule "
                     "gives [0-9.e-]+(-[0-9.e-]+ 1/s \\(per region\\)| 1/s) "
                     "\\(\"integral_gain_per_s\": \"rule\"\\), or set \"allow_unstable\": true "
                     "in control.agc to run it anyway"));
  // Without the IBR's primary control this ring diverges without any AGC (its hydro governors'
  // transient droop is tuned for more inertia than the IBR share leaves): named as such.
  closedloop::RunInputs bare = ring_run(0.1, 20.0, -0.02, sim::Propagator::kZeroOrderHold, false);
  bare.scenario.control.agc_allow_unstable = false;
  REQUIRE_THROWS_WITH(closedloop::run(bare),
                      Catch::StartsWith("ring-scenario: /control/primary: the plant and its "
                                        "primary control (if any) are unstable without the AGC"));
  // The rule's gains: stable, and the run with them goes through.
  in.scenario.control.agc_gain_rule = true;
  const closedloop::RunResult r = closedloop::run(in);
  REQUIRE(r.agc);
  CHECK(r.agc->from_rule);
  CHECK(r.agc->stability.stable);
  CHECK(r.agc->stability.spectral_radius < 0.99);
  for (std::size_t i = 0; i < 3; ++i)
    CHECK(r.agc->gains[i] * std::max(4.0, r.agc->factors[i].peak_time_s) * r.agc->factors[i].g ==
          Approx(closedloop::kAgcRuleLoopGain));

  // With each grid's own primary design: the rule's gains are stable at 2, 4 and 6 s.
  for (const char* name : {"ksa", "ring"}) {
    CAPTURE(name);
    const bool ksa = std::string(name) == "ksa";
    const model::Grid g = ksa ? test::load_config("ksa-2030.json") : ring3_hydro();
    const model::Model m = model::build_model(g);
    primary::DesignSettings s;
    s.starts = 2;
    const primary::PrimaryArtifact p =
        ksa ? primary::to_artifact(primary::design_primary(g, s)) : ring_primary();
    const closedloop::LoopSystem loop = closedloop::assemble_loop(m, &p, nullptr, true);
    for (double T : {2.0, 4.0, 6.0}) {
      CAPTURE(T);
      const auto k = closedloop::agc_rule_gains(closedloop::agc_rule_factors(m, loop, T), T);
      const closedloop::AgcStability st = closedloop::agc_stability(m, loop, k, T);
      CHECK(st.stable);
      CHECK(st.spectral_radius < 1.0 - 1e-3);  // a margin well beyond the eigenvalues' accuracy
      CHECK(st.plant_spectral_radius < 1.0);
      CHECK(st.structural_modes == 1);  // KSA: 4 lines on 4 regions; the ring: 3 on 3
    }
  }
}
