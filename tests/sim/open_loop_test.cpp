// The open-loop simulation against independent oracles: the matrix exponential of the same
// model and event sequence, the analytic first-order region, and the analytic steady state of
// the interconnected grid (common Δf, tie flows by a DC power flow on the synchronising
// coefficients).
#include "sim/open_loop.hpp"

#include <catch2/catch.hpp>

#include <limits>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

sim::Scenario make_scenario(const model::Model& m, double duration, double step,
                            std::vector<sim::StepEvent> events) {
  sim::Scenario s;
  s.name = "test";
  s.source_file = "test-scenario";
  s.duration_s = duration;
  s.output.step_s = step;
  s.integrator.relative_tolerance = 1e-10;
  s.integrator.absolute_tolerance = 1e-13;
  s.events = std::move(events);
  std::vector<std::string> names;
  for (const auto& r : m.regions) names.push_back(r.name);
  sim::resolve_events(s, names);
  return s;
}

sim::StepEvent step(const std::string& region, double t, double dp) {
  sim::StepEvent e;
  e.region = region;
  e.time_s = t;
  e.magnitude_pu = dp;
  e.pointer = "/events/x";
  return e;
}

// Exact solution of x' = A x + B dP(t), dP piecewise constant, at the sample times: on each
// interval, [x(t); 1] = expm([[A, B dP], [0, 0]] (t - t_k)) [x(t_k); 1].
Eigen::MatrixXd expm_solution(const model::Model& m, const sim::Scenario& s,
                              const std::vector<double>& t) {
  const int n = m.num_states();
  Eigen::MatrixXd out(static_cast<Eigen::Index>(t.size()), n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), dp = Eigen::VectorXd::Zero(m.num_regions());
  double tk = 0.0;
  std::size_t next = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
    aug.topLeftCorner(n, n) = m.A;
    aug.topRightCorner(n, 1) = m.B_disturbance * dp;
    const Eigen::MatrixXd E = ffr::lti::expm(aug * (t[k] - tk));
    x = E.topLeftCorner(n, n) * x + E.topRightCorner(n, 1);
    tk = t[k];
    while (next < s.events.size() && s.events[next].time_s <= tk) {
      dp(s.events[next].region_index) += s.events[next].magnitude_pu;
      ++next;
    }
    out.row(static_cast<Eigen::Index>(k)) = x.transpose();
  }
  return out;
}

}  // namespace

TEST_CASE("CVODE matches the matrix exponential on KSA 2030 with an event sequence",
          "[sim][cvode]") {
  const model::Model m = model::build_model(test::load_config("ksa-2030.json"));
  // Three events, one off the output grid, one a generation increase.
  const sim::Scenario s = make_scenario(
      m, 30.0, 0.05,
      {step("Central", 0.0, -0.02), step("Western", 3.33, -0.015), step("Eastern", 12.0, 0.01)});
  const sim::OpenLoopResult r = sim::simulate_open_loop(m, s);
  const Eigen::MatrixXd x = expm_solution(m, s, r.series.t_s);
  const Eigen::MatrixXd y_exact = x * m.C.transpose();
  const double err = (r.series.outputs - y_exact).cwiseAbs().maxCoeff();
  // 1e-8 pu (6e-7 Hz): the issue's bound. With rtol 1e-10 / atol 1e-13 CVODE's global error is
  // far below it; the frequency deviations themselves are ~1e-3 pu.
  INFO("max |y_cvode - y_expm| = " << err);
  CHECK(err <= 1e-8);
  CHECK(y_exact.cwiseAbs().maxCoeff() > 1e-3);  // the comparison is not of zeros
  // The recorded RoCoF is the exact derivative of the exact solution at the samples.
  const Eigen::Index last = static_cast<Eigen::Index>(r.series.t_s.size()) - 1;
  const Eigen::VectorXd xdot =
      m.A * x.row(last).transpose() + m.B_disturbance * r.series.disturbance.row(last).transpose();
  CHECK(r.series.frequency_rate(last, 0) == Approx(xdot(0)).margin(1e-9));
}

TEST_CASE("a region without governors follows dP/D (1 - exp(-D t / 2H))", "[sim][analytic]") {
  const model::Grid g = test::grid_from_text(R"({"schema": "ffr.grid/1", "name": "plain",
    "f0_hz": 60, "ufls_threshold_hz": 59.5, "regions": [{"name": "R", "damping_pu": 0.8,
    "units": [{"type": "steam", "capacity_gw": 10, "inertia_h_s": 4.5, "governor": false}]}]})");
  const model::Model m = model::build_model(g);
  REQUIRE(m.num_states() == 1);
  const sim::Scenario s = make_scenario(m, 60.0, 0.1, {step("R", 0.0, -0.02)});
  const sim::OpenLoopResult r = sim::simulate_open_loop(m, s);
  double worst = 0.0;
  for (std::size_t k = 0; k < r.series.t_s.size(); ++k) {
    const double t = r.series.t_s[k];
    const double exact = (-0.02 / 0.8) * (1.0 - std::exp(-0.8 * t / (2 * 4.5)));
    worst = std::max(worst, std::abs(r.series.outputs(static_cast<Eigen::Index>(k), 0) - exact));
  }
  // 1e-10 pu: rtol 1e-10 on a signal of size 2.5e-2.
  CHECK(worst <= 1e-10);
}

TEST_CASE("steady state of the interconnected grid is the analytic one", "[sim][steady]") {
  const std::string config = GENERATE(as<std::string>{}, "ksa-2030.json", "chain3-hydro.json");
  CAPTURE(config);
  const model::Grid g = test::load_config(config);
  const model::Model m = model::build_model(g);
  const int nr = m.num_regions(), nl = m.num_tie_lines();
  // Disturbances in two regions.
  std::vector<double> dp(static_cast<std::size_t>(nr), 0.0);
  dp[0] = -0.02;
  dp[static_cast<std::size_t>(nr - 1)] = 0.005;
  const sim::Scenario s =
      make_scenario(m, 3000.0, 50.0,
                    {step(m.regions[0].name, 0.0, dp[0]),
                     step(m.regions[static_cast<std::size_t>(nr - 1)].name, 0.0, dp.back())});
  const sim::OpenLoopResult r = sim::simulate_open_loop(m, s);
  const Eigen::Index last = static_cast<Eigen::Index>(r.series.t_s.size()) - 1;

  // Oracle 1: common Δf = Σ S_T ΔP / Σ S_T β, β = D + Σ κ G(0) with G(0) from the closed-form
  // static gains of each unit type (1/R, W K3 a k_T / (Z c), 1/R_p), computed from the grid.
  double num = 0.0, den = 0.0;
  std::vector<double> beta(static_cast<std::size_t>(nr));
  for (int i = 0; i < nr; ++i) {
    const auto& region = g.regions[static_cast<std::size_t>(i)];
    double b = region.damping_pu;
    for (const auto& u : region.units) {
      if (!u.governor) continue;
      const auto& p = u.parameters;
      double gain = 0.0;
      if (u.model == "steam_reheat") gain = 1.0 / p.at("r_pu");
      if (u.model == "gas_rowen")
        gain = p.at("w") * p.at("k3") * p.at("a") * p.at("torque_gain") / (p.at("z") * p.at("c"));
      if (u.model == "hydro") gain = 1.0 / p.at("r_p_pu");
      b += u.capacity_gw / region.base_gw() * gain;
    }
    beta[static_cast<std::size_t>(i)] = b;
    num += region.base_gw() * dp[static_cast<std::size_t>(i)];
    den += region.base_gw() * b;
  }
  const double df = num / den;
  // 1e-9 pu: after 3000 s the slowest mode (1/38 s) has decayed by e^-79; what is left is
  // CVODE's error at rtol 1e-10 on values of ~1e-4.
  for (int i = 0; i < nr; ++i) CHECK(std::abs(r.series.outputs(last, i) - df) <= 1e-9);

  // Oracle 2: tie flows. Net export of region i in GW: S_T (ΔP_i - β_i Δf). Flows follow the
  // DC power flow P_l = T_l (θ_from - θ_to) with the reduced Laplacian of the T_l (loops make
  // the split depend on T_l; the loop invariant starts and stays at zero).
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(nr, nr);
  for (const auto& t : g.tie_lines) {
    const auto a = static_cast<Eigen::Index>(t.from_index),
               b = static_cast<Eigen::Index>(t.to_index);
    L(a, a) += t.synchronizing_gw;
    L(b, b) += t.synchronizing_gw;
    L(a, b) -= t.synchronizing_gw;
    L(b, a) -= t.synchronizing_gw;
  }
  Eigen::VectorXd export_gw(nr);
  for (int i = 0; i < nr; ++i) {
    const auto& region = g.regions[static_cast<std::size_t>(i)];
    export_gw(i) = region.base_gw() *
                   (dp[static_cast<std::size_t>(i)] - beta[static_cast<std::size_t>(i)] * df);
  }
  CHECK(std::abs(export_gw.sum()) <= 1e-12);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(nr);
  theta.tail(nr - 1) = L.bottomRightCorner(nr - 1, nr - 1).ldlt().solve(export_gw.tail(nr - 1));
  for (int l = 0; l < nl; ++l) {
    const auto& t = g.tie_lines[static_cast<std::size_t>(l)];
    const double flow_pu = t.synchronizing_gw *
                           (theta(static_cast<Eigen::Index>(t.from_index)) -
                            theta(static_cast<Eigen::Index>(t.to_index))) /
                           g.system_base_gw;
    CAPTURE(t.name, flow_pu);
    // 1e-8 pu of the system base: flows are ~1e-3 pu.
    CHECK(std::abs(r.series.outputs(last, nr + l) - flow_pu) <= 1e-8);
  }
}

TEST_CASE("sample times include every event time and the end", "[sim]") {
  const model::Model m = model::build_model(test::load_config("chain3-hydro.json"));
  const sim::Scenario s = make_scenario(m, 1.05, 0.1, {step("North", 0.333, -0.01)});
  const std::vector<double> t = sim::sample_times(s);
  CHECK(t.front() == 0.0);
  CHECK(t.back() == 1.05);
  CHECK(std::count(t.begin(), t.end(), 0.333) == 1);
  // Metrics grid: 0.1 s output step split into 10 ms parts: 0, 0.01, ..., 1.05, plus 0.333.
  CHECK(sim::metrics_step_s(s) == Approx(0.01).epsilon(1e-12));
  CHECK(t.size() == 106 + 1);
  // The CSV rows: 0, 0.1, ..., 1.0, the event at 0.333 and the end 1.05.
  const sim::OpenLoopResult r = sim::simulate_open_loop(m, s);
  CHECK(std::count(r.series.in_output.begin(), r.series.in_output.end(), true) == 11 + 1 + 1);
}

TEST_CASE("Fig. 2: the 2030 grid falls below UFLS for the Central event, pre-RES does not",
          "[sim][ksa]") {
  // The physical claim of paper Sec. III-C (case sheet: "with this coupling the pre-RES grid
  // stays above the UFLS limit and the 2030 grid falls below it for the Central event").
  // Oracle for the 2030 RoCoF at t = 0+: ΔP / (2 H_C) f0 = 0.02 / (2 * 0.8199) * 60 Hz/s.
  for (const char* name : {"fig2-ksa-2030.json", "fig2-ksa-pre-res.json"}) {
    sim::Scenario s =
        sim::load_scenario(test::source_path(std::string("configs/scenarios/") + name));
    const model::Grid g = model::load_grid(s.grid_path);
    const model::Model m = model::build_model(g);
    std::vector<std::string> names;
    for (const auto& r : m.regions) names.push_back(r.name);
    sim::resolve_events(s, names);
    const sim::OpenLoopResult r = sim::simulate_open_loop(m, s);
    const double nadir_hz = 60.0 * r.series.outputs.col(0).minCoeff();
    CAPTURE(name, nadir_hz);
    if (std::string(name) == "fig2-ksa-2030.json") {
      CHECK(nadir_hz < g.ufls_deviation_hz());
      CHECK(-60.0 * r.series.frequency_rate(0, 0) ==
            Approx(0.02 / (2.0 * 5.0 * 5.1 / 31.1) * 60.0).epsilon(1e-12));
    } else {
      CHECK(nadir_hz > g.ufls_deviation_hz());
    }
  }
}

// --- Divergence and resource bounds (docs/hardening.md §6) ---

namespace {

// KSA 2030 with the steam governors' droop set to `r_pu` (a droop near zero destabilises the
// governor loop).
model::Model ksa_with_steam_droop(double r_pu) {
  io::Json g = io::parse_json_file(test::source_path("configs/ksa-2030.json"));
  g["turbine_parameter_sets"]["steam_reheat_kundur"]["r_pu"] = r_pu;
  return model::build_model(model::parse_grid(g, "ksa-droop.json"));
}

}  // namespace

TEST_CASE("find_divergence: |df| above f0/2, a state above 1e6, a non-finite state",
          "[sim][divergence]") {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  const std::vector<int> f{0, 2};
  CHECK_FALSE(sim::find_divergence(x, f, 4));
  x(2) = -0.5;  // on the bound: allowed
  CHECK_FALSE(sim::find_divergence(x, f, 4));
  x(2) = -0.5000001;
  sim::Divergence d = sim::find_divergence(x, f, 4);
  REQUIRE(d);
  CHECK(d.state == 2);
  CHECK(d.region == 1);
  x(2) = 0.0;
  x(3) = 2e6;  // a bounded state
  d = sim::find_divergence(x, f, 4);
  REQUIRE(d);
  CHECK(d.state == 3);
  CHECK(d.region == -1);
  x(3) = 0.0;
  x(4) = 1e9;  // beyond `bounded`: finiteness only
  CHECK_FALSE(sim::find_divergence(x, f, 4));
  x(4) = std::numeric_limits<double>::infinity();
  x(1) = 5e6;
  d = sim::find_divergence(x, f, 4);  // the non-finite entry first
  REQUIRE(d);
  CHECK(d.state == 4);
}

TEST_CASE("the open-loop engine stops a grid with a steam droop near zero, naming the time, the region and the cause",
          "[sim][divergence]") {
  const model::Model m = ksa_with_steam_droop(1e-3);
  const sim::Scenario s = make_scenario(m, 30.0, 0.01, {step("Central", 0.0, -0.02)});
  REQUIRE_THROWS_AS(sim::simulate_open_loop(m, s), NumericalError);
  REQUIRE_THROWS_WITH(
      sim::simulate_open_loop(m, s),
      Catch::Matches("simulate: the state X\\[[0-9]+\\] \"[A-Za-z]+\\.df\" \\(the frequency "
                     "deviation of region \"[A-Za-z]+\"\\) is -?[0-9.e+-]+ pu \\(-?[0-9.e+-]+ Hz\\) "
                     "at t = [0-9.e+-]+ s, beyond \\|df\\| <= 0\\.5 pu \\(half of f0 = 60 Hz, a "
                     "frequency no grid reaches\\): the run diverged \\(test-scenario\\); the run "
                     "is stopped and nothing is written \\(an unstable grid: check the grid's "
                     "parameters\\)"));
  // The paper's droop (0.05) runs.
  const model::Model ok = ksa_with_steam_droop(0.05);
  CHECK_NOTHROW(sim::simulate_open_loop(ok, make_scenario(ok, 30.0, 0.01, {step("Central", 0.0, -0.02)})));
}

TEST_CASE("a run that would not fit in --max-memory-gb is refused before it allocates",
          "[sim][limits]") {
  const model::Model m = model::build_model(test::load_config("ksa-2030.json"));
  sim::Scenario s = make_scenario(m, 1e6, 1.0, {step("Central", 0.0, -0.02)});
  // 1e6 s on the 0.01 s metrics grid: 1e8 samples of 16 numbers.
  REQUIRE_THROWS_AS(sim::simulate_open_loop(m, s), InputError);
  REQUIRE_THROWS_WITH(sim::simulate_open_loop(m, s),
                      Catch::StartsWith("test-scenario: the run would hold 1e+08 samples (1e+06 s "
                                        "on a 0.01 s metrics grid) of ") &&
                          Catch::Contains("the limit is 2 GB") &&
                          Catch::Contains("raise the limit with --max-memory-gb"));
}

TEST_CASE("a PI-AGC period below 0.01 s is refused when the scenario is read", "[sim][limits]") {
  io::Json doc = {{"schema", "ffr.scenario/1"},
                  {"name", "agc"},
                  {"grid", "../../configs/ksa-2030.json"},
                  {"duration_s", 60.0},
                  {"control", {{"secondary", "pi_agc"}, {"agc", {{"period_s", 1e-9}}}}}};
  const std::string path = test::source_path("tests/data/agc-scenario.json");
  REQUIRE_THROWS_AS(sim::load_scenario_document(doc, path), InputError);
  REQUIRE_THROWS_WITH(sim::load_scenario_document(doc, path),
                      path + ": /control/agc/period_s: got 1e-09; expected at least 0.01 s (the "
                             "metrics grid step; a dispatch every 1e-09 s would make 6e+10 of "
                             "them over the 60 s run; AGC dispatches every 2-6 s)");
  doc["control"]["agc"]["period_s"] = 0.01;
  CHECK_NOTHROW(sim::load_scenario_document(doc, path));
}
