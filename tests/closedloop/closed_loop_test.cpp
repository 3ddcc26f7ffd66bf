// The closed-loop runner against independent references: the open-loop run (no IBR support),
// the two propagators against each other, the MPC's own prediction when it is built on the full
// model with the disturbance known, the observer's convergence, the metrics on signals with
// known answers, and byte-for-byte reproducibility.
#include <catch2/catch.hpp>
#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "closedloop/closed_loop.hpp"
#include "closedloop/loop_system.hpp"
#include "closedloop/propagation.hpp"
#include "closedloop/run_output.hpp"
#include "io/atomic_write.hpp"
#include "io/json_reader.hpp"
#include "model/model_builder.hpp"
#include "mpc/controller_design.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "qp/qp.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"
#include "sim/metrics.hpp"
#include "sim/open_loop.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

namespace fs = std::filesystem;

struct Ksa {
  model::Model model;
  reduce::ReducedArtifact reduced;
  primary::PrimaryArtifact primary;
  mpc::Controller controller;
  std::string dir;
};

// Removes this process's scratch folder at exit.
struct ClosedLoopScratch {
  std::string path;
  ~ClosedLoopScratch() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

const Ksa& ksa() {
  static ClosedLoopScratch scratch;
  static const Ksa k = [] {
    Ksa a;
    const model::Grid g = test::load_config("ksa-2030.json");
    a.model = model::build_model(g);
    a.dir = (fs::temp_directory_path() / ("ffr-closedloop-test-" + std::to_string(::getpid()))).string();
    fs::create_directories(a.dir);
    scratch.path = a.dir;
    // The stages chained in memory; the files are written for the cases whose scenario files
    // name them (load_run checks the hashes the controller records).
    a.reduced = reduce::to_artifact(reduce::reduce_model(g, {}));
    primary::DesignSettings s;
    s.starts = 2;
    a.primary = primary::to_artifact(primary::design_primary(g, s));
    test::write_artifact(a.dir + "/reduced.json", reduce::to_json(a.reduced), a.reduced);
    test::write_artifact(a.dir + "/primary.json", primary::to_json(a.primary), a.primary);
    mpc::MpcConfig cfg = mpc::load_mpc_config(test::source_path("configs/mpc/ksa-2030.json"),
                                              a.reduced.region_names);
    a.controller = mpc::design_controller(a.reduced, a.primary, cfg).controller;
    test::write_artifact(a.dir + "/controller.json", mpc::to_json(a.controller), a.controller);
    return a;
  }();
  return k;
}

// A Central 0.02 pu load step at t = 0, 30 s, on the KSA model.
closedloop::RunInputs central_step(bool primary, sim::Secondary secondary, double duration = 30.0) {
  const Ksa& k = ksa();
  closedloop::RunInputs in;
  in.model = k.model;
  sim::Scenario& s = in.scenario;
  s.name = "test";
  s.source_file = "test-scenario";
  s.duration_s = duration;
  sim::StepEvent e;
  e.region = "Central";
  e.region_index = 0;
  e.time_s = 0.0;
  e.magnitude_pu = -0.02;
  s.events.push_back(e);
  s.control.present = true;
  s.control.primary = primary;
  s.control.secondary = secondary;
  s.control.first_instant_s = 1.0;
  if (primary) in.primary = k.primary;
  if (secondary == sim::Secondary::kMpc) in.controller = k.controller;
  return in;
}

double max_abs_diff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  REQUIRE(a.rows() == b.rows());
  REQUIRE(a.cols() == b.cols());
  return (a - b).cwiseAbs().maxCoeff();
}


}  // namespace

TEST_CASE("with no IBR support the closed-loop runner reproduces the open-loop run",
          "[closedloop]") {
  closedloop::RunInputs in = central_step(false, sim::Secondary::kNone);
  const sim::OpenLoopResult ol = sim::simulate_open_loop(in.model, in.scenario);
  const int N = in.model.num_regions();
  SECTION("CVODE propagator: the same integrator on the same segments, bit for bit") {
    in.scenario.control.propagator = sim::Propagator::kCvode;
    const closedloop::RunResult r = closedloop::run(in);
    REQUIRE(r.t_s == ol.series.t_s);
    CHECK(max_abs_diff(r.df, ol.series.outputs.leftCols(N)) == 0.0);
    CHECK(max_abs_diff(r.tie, ol.series.outputs.rightCols(in.model.num_tie_lines())) == 0.0);
    CHECK(max_abs_diff(r.rocof, ol.series.frequency_rate) == 0.0);
  }
  SECTION("zero-order-hold propagator: exact, within CVODE's tolerance of it") {
    const closedloop::RunResult r = closedloop::run(in);
    REQUIRE(r.t_s == ol.series.t_s);
    // CVODE at rtol 1e-8, atol 1e-10 over 3000 samples: 1e-8 pu (6e-7 Hz); observed 1.3e-9.
    CHECK(max_abs_diff(r.df, ol.series.outputs.leftCols(N)) <= 1e-8);
  }
}

TEST_CASE("the two propagators agree on the full architecture", "[closedloop]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc);
  in.scenario.control.initial_disturbance = {{"Central", -0.018}, {"Western", -0.001}};
  const closedloop::RunResult zoh = closedloop::run(in);
  in.scenario.control.propagator = sim::Propagator::kCvode;
  const closedloop::RunResult cv = closedloop::run(in);
  REQUIRE(zoh.solves.size() == cv.solves.size());
  CHECK(zoh.failed_solves == 0);
  // 1e-8 pu (6e-7 Hz): CVODE's tolerance, carried through 8 QPs (Lipschitz in p).
  CHECK(max_abs_diff(zoh.df, cv.df) <= 1e-8);
  CHECK(max_abs_diff(zoh.u_secondary, cv.u_secondary) <= 1e-7);
}

TEST_CASE("an MPC built on the full model predicts its first applied interval exactly",
          "[closedloop][mpc]") {
  // The "reduced" model is the full model itself; the observer starts at the true state and the
  // true disturbance, so (no noise) its estimate stays exact and so does the prediction.
  const Ksa& k = ksa();
  reduce::ReducedArtifact full = k.reduced;
  full.A = k.model.A;
  full.B_disturbance = k.model.B_disturbance;
  full.B_ibr = k.model.B_ibr;
  full.C = k.model.C;
  full.state_names = k.model.state_names;
  mpc::MpcConfig cfg = mpc::load_mpc_config(test::source_path("configs/mpc/ksa-2030.json"),
                                            full.region_names);
  const mpc::ControllerDesign d = mpc::design_controller(full, k.primary, cfg);
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 6.0);
  in.controller = d.controller;
  in.scenario.control.initial_disturbance = {{"Central", -0.02}};
  const closedloop::RunResult r = closedloop::run(in);
  REQUIRE(r.first_prediction_t_s == 1.0);
  const int h = d.controller.settings.applied_steps;
  REQUIRE(static_cast<int>(r.first_prediction_df.size()) == h + 1);
  double worst = 0.0;
  for (int j = 0; j <= h; ++j) {
    const double t = 1.0 + 0.2 * j;
    const auto it = std::lower_bound(r.t_s.begin(), r.t_s.end(), t - 1e-9);
    REQUIRE(it != r.t_s.end());
    REQUIRE(std::abs(*it - t) <= 1e-9);
    const Eigen::Index row = it - r.t_s.begin();
    worst = std::max(worst, (r.df.row(row).transpose() - r.first_prediction_df[static_cast<std::size_t>(j)])
                                .cwiseAbs()
                                .maxCoeff());
  }
  // 1e-9 pu (6e-8 Hz): both are exact discretisations of the same linear system.
  CHECK(worst <= 1e-9);
}

TEST_CASE("the observer's disturbance estimate converges to a constant true disturbance",
          "[closedloop][observer]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 120.0);
  const closedloop::RunResult r = closedloop::run(in);  // estimate starts at 0
  const Eigen::Index last = r.dp_hat.rows() - 1;
  CAPTURE(r.dp_hat.row(last));
  // The reduced model's static gain differs from the plant's by the truncated HSVs (bound
  // 2 Σ σ_neglected <= 2.2e-3 per region): the estimate converges to within 5 % of the step.
  CHECK(std::abs(r.dp_hat(last, 0) - (-0.02)) <= 0.05 * 0.02);
  for (int i = 1; i < 4; ++i) CHECK(std::abs(r.dp_hat(last, i)) <= 0.05 * 0.02);
  // and it has stopped moving.
  const Eigen::Index earlier = r.dp_hat.rows() - 1001;  // 10 s before the end
  CHECK((r.dp_hat.row(last) - r.dp_hat.row(earlier)).cwiseAbs().maxCoeff() <= 1e-6);
}

TEST_CASE("metrics on synthetic signals with known answers", "[closedloop][metrics]") {
  sim::MetricsOptions opt;
  opt.rocof_window_s = 0.5;
  std::vector<double> t, f, r;
  SECTION("a ramp: instantaneous and windowed RoCoF are its slope") {
    for (int k = 0; k <= 1000; ++k) {
      t.push_back(0.01 * k);
      f.push_back(-0.03 * t.back());
      r.push_back(-0.03);
    }
    const sim::RegionMetrics m = sim::compute_region_metrics("ramp", t, f, r, opt);
    CHECK(m.max_rocof_hz_per_s == Approx(0.03).epsilon(1e-12));
    CHECK(m.max_rocof_window_hz_per_s == Approx(0.03).epsilon(1e-9));
  }
  SECTION("a ramp that stops: the window halves a step shorter than the window") {
    // f falls at 1 Hz/s for 0.25 s, then stays: the 0.5 s window sees 0.25 Hz / 0.5 s.
    for (int k = 0; k <= 500; ++k) {
      t.push_back(0.01 * k);
      f.push_back(-std::min(t.back(), 0.25));
      r.push_back(t.back() < 0.25 ? -1.0 : 0.0);
    }
    const sim::RegionMetrics m = sim::compute_region_metrics("stop", t, f, r, opt);
    CHECK(m.max_rocof_hz_per_s == Approx(1.0));
    CHECK(m.max_rocof_window_hz_per_s == Approx(0.5).epsilon(1e-9));
  }
  SECTION("a damped sinusoid: min at the first trough, max at the first peak, settling when the "
          "envelope enters 2 %") {
    // f = -A e^{-a t} sin(w t): extremes at tan(w t) = w / a, the min at the first (t_n), the max
    // half a period later; the envelope A e^{-a t} bounds |f|.
    const double A = 0.2, a = 0.5, w = 2.0;
    for (int k = 0; k <= 6000; ++k) {
      t.push_back(0.005 * k);
      f.push_back(-A * std::exp(-a * t.back()) * std::sin(w * t.back()));
      r.push_back(-A * std::exp(-a * t.back()) *
                  (w * std::cos(w * t.back()) - a * std::sin(w * t.back())));
    }
    const sim::RegionMetrics m = sim::compute_region_metrics("sine", t, f, r, opt);
    const double tn = std::atan(w / a) / w;
    CHECK(m.min_deviation_time_s == Approx(tn).margin(0.005));
    CHECK(m.min_deviation_hz == Approx(-A * std::exp(-a * tn) * std::sin(w * tn)).epsilon(1e-4));
    const double tp = tn + M_PI / w;
    CHECK(m.max_deviation_time_s == Approx(tp).margin(0.005));
    CHECK(m.max_deviation_hz == Approx(A * std::exp(-a * tp) * std::sin(w * tn)).epsilon(1e-4));
    // Settling: the last time |f| >= 2 % of the largest excursion (|min| here) lies within one
    // half-period before the time the envelope reaches it; the sampled answer is in that bracket.
    REQUIRE(m.settling_time_s.has_value());
    const double band = 0.02 * std::abs(m.min_deviation_hz);
    const double t_env = std::log(A / band) / a;
    CHECK(*m.settling_time_s <= t_env + 0.005);
    CHECK(*m.settling_time_s >= t_env - M_PI / w);
  }
}

TEST_CASE("control effort and violations of a run with a known answer", "[closedloop][metrics]") {
  // Primary only, no secondary: effort = ∫ Σ |λ_i u_prim,i|, computed here by the trapezoid rule
  // on the same samples from the recorded u_prim.
  closedloop::RunInputs in = central_step(true, sim::Secondary::kNone);
  const closedloop::RunResult r = closedloop::run(in);
  const closedloop::RunSummary s = closedloop::summarise(in, r);
  double effort = 0.0;
  for (std::size_t k = 0; k + 1 < r.t_s.size(); ++k) {
    for (int i = 0; i < 4; ++i) {
      const double lam = in.model.regions[static_cast<std::size_t>(i)].ibr_share;
      effort += 0.5 * (r.t_s[k + 1] - r.t_s[k]) *
                (std::abs(lam * r.u_primary(static_cast<Eigen::Index>(k), i)) +
                 std::abs(lam * r.u_primary(static_cast<Eigen::Index>(k + 1), i)));
    }
  }
  CHECK(s.control_effort == Approx(effort).epsilon(1e-12));
  // Steady state of the primary: Σ λ_i u_prim,i = the part of the 0.02 pu step the IBRs carry.
  CHECK(s.control_effort > 0.0);
  CHECK_FALSE(s.slew.has_value());  // no secondary setpoint moves
  // The UFLS verdict equals the minimum's.
  CHECK(s.ufls.has_value() ==
        (s.metrics.regions[0].min_deviation_hz < in.model.ufls_deviation_hz));
}

TEST_CASE("the same seed gives the same files, byte for byte", "[closedloop][reproducible]") {
  const Ksa& k = ksa();
  const std::string dir = k.dir;
  io::write_file_atomic(dir + "/s8.json", R"({
    "schema": "ffr.scenario/1", "name": "repro", "grid": ")" +
                                             test::source_path("configs/ksa-2030.json") + R"(",
    "duration_s": 20.0,
    "events": [{"region": "Western", "time_s": 0.0, "magnitude_pu": -0.01}],
    "pseudorandom": [{"region": "Southern", "magnitude_pu": [0.0, 0.04], "duration_s": [2, 8], "seed": 8}],
    "noise": [{"region": "Southern", "variance_pu2": 1e-7, "step_s": 0.1, "seed": 9}],
    "control": {"primary": "primary.json", "secondary": "mpc", "controller": "controller.json",
                "first_instant_s": 2.0, "reinitialize_on_event": {"detector": "oracle", "seed": 3}}
  })");
  auto run_to = [&](const std::string& out) {
    const closedloop::RunInputs in = closedloop::load_run(dir + "/s8.json");
    const closedloop::RunResult r = closedloop::run(in);
    closedloop::write_closed_loop_outputs(out, in, r, closedloop::summarise(in, r));
  };
  run_to(dir + "/run-a");
  run_to(dir + "/run-b");
  CHECK(test::read_file(dir + "/run-a/timeseries.csv") == test::read_file(dir + "/run-b/timeseries.csv"));
  CHECK(test::read_file(dir + "/run-a/metrics.json") == test::read_file(dir + "/run-b/metrics.json"));
  // mpc_log.csv: identical but for the measured solve times (its last column).
  auto strip_time = [](const std::string& text) {
    std::string out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
    return out;
  };
  CHECK(strip_time(test::read_file(dir + "/run-a/mpc_log.csv")) == strip_time(test::read_file(dir + "/run-b/mpc_log.csv")));
  CHECK(test::read_file(dir + "/run-a/timeseries.csv").size() > 1000);
}

TEST_CASE("event detectors re-initialise the disturbance estimate", "[closedloop][observer]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 8.0);
  in.scenario.events.clear();
  sim::StepEvent w, e;
  w.region = "Western";
  w.region_index = 3;
  w.magnitude_pu = -0.02;
  e.region = "Eastern";
  e.region_index = 1;
  e.time_s = 3.0;
  e.magnitude_pu = -0.025;
  in.scenario.events = {w, e};
  in.scenario.control.first_instant_s = 2.0;
  in.scenario.control.reinitialize_on_event = true;
  auto row_at = [](const closedloop::RunResult& r, double t) {
    return std::lower_bound(r.t_s.begin(), r.t_s.end(), t - 1e-9) - r.t_s.begin();
  };
  SECTION("the seeded oracle: a fraction in [0.8, 0.9] of the true step") {
    in.scenario.control.detector = sim::Detector::kOracle;
    const closedloop::RunResult r = closedloop::run(in);
    const double fw = r.dp_hat(0, 3) / -0.02, fe = r.dp_hat(row_at(r, 3.0), 1) / -0.025;
    CHECK(fw >= 0.8);
    CHECK(fw <= 0.9);
    CHECK(fe >= 0.8);
    CHECK(fe <= 0.9);
    // Another seed, another fraction.
    in.scenario.control.reinit_seed = 99;
    CHECK(closedloop::run(in).dp_hat(0, 3) != r.dp_hat(0, 3));
  }
  SECTION("the RoCoF jump: 2 H_i times the jump of dΔf_i/dt is the step") {
    in.scenario.control.detector = sim::Detector::kRocof;
    const closedloop::RunResult r = closedloop::run(in);
    CHECK(r.dp_hat(0, 3) == Approx(-0.02).epsilon(1e-12));
    const Eigen::Index k = row_at(r, 3.0);
    // The observer moves the estimate by less than 1e-4 pu within one 0.01 s sample.
    CHECK(r.dp_hat(k, 1) - r.dp_hat(k - 1, 1) == Approx(-0.025).margin(1e-4));
    // The MPC's own setpoint moves are not taken for load steps.
    for (Eigen::Index j = 1; j < r.dp_hat.rows(); ++j) {
      if (j == k) continue;
      CHECK(std::abs(r.dp_hat(j, 0) - r.dp_hat(j - 1, 0)) < 1e-3);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Injected numerical failures (docs/hardening.md, "Numerical failures and cross-artifact
// checks"): a failed solve or a non-finite estimate holds the last applied plan and is logged
// and counted; a non-finite state or a CVODE failure stops the run before anything is written.

namespace {

// Every field of every CSV line and the text of metrics.json: no "nan" or "inf" anywhere.
void check_no_non_finite_text(const std::string& dir) {
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string text = test::read_file(entry.path().string());
    CAPTURE(entry.path().string());
    if (entry.path().extension() == ".csv") {
      std::istringstream lines(text);
      std::string line;
      while (std::getline(lines, line)) {
        std::istringstream fields(line);
        std::string f;
        while (std::getline(fields, f, ',')) {
          std::string lower;
          for (char ch : f) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
          if (!lower.empty() && lower[0] == '-') lower.erase(0, 1);
          CHECK(lower != "nan");
          CHECK(lower != "inf");
          CHECK(lower != "infinity");
        }
      }
    } else {
      CHECK(text.find("NaN") == std::string::npos);
      CHECK(text.find("Infinity") == std::string::npos);
    }
  }
}

int count_lines_with(const std::string& text, const std::string& needle) {
  int n = 0;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) n += line.find(needle) != std::string::npos;
  return n;
}

}  // namespace

TEST_CASE("a non-finite estimate holds the last applied plan and is logged and counted",
          "[closedloop][failure]") {
  // SCADA every h dt = 4 s from 1 s: solves at 1, 5, 9 and 13 s.
  const closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 16.0);
  const closedloop::RunResult clean = closedloop::run(in);
  REQUIRE(clean.solves.size() >= 4);
  REQUIRE(clean.failed_solves == 0);
  const std::size_t bad = 2;
  const double t_bad = clean.solves[bad].t_s, t_next = clean.solves[bad + 1].t_s;
  const int N = in.model.num_regions();
  closedloop::TestHooks hooks;
  // The sampled estimate ΔP̂ of the first region is NaN at the third SCADA instant.
  hooks.corrupt_estimate = [&](double t, Eigen::VectorXd& p) {
    if (t == t_bad) p(p.size() - 2 * N) = std::nan("");
  };
  const closedloop::RunResult r = closedloop::run(in, {}, &hooks);
  REQUIRE(r.solves.size() == clean.solves.size());
  CHECK(r.failed_solves == 1);
  CHECK(r.solves[bad].non_finite_estimate);
  CHECK_FALSE(r.solves[bad].applied);
  CHECK(r.solves[bad].message == "parameter entry " + std::to_string(r.solves[bad].parameter.size() - 2 * N) + " is NaN");
  // Before the failure the runs are identical (the same arithmetic).
  const Eigen::MatrixXd& pl = r.solves[bad - 1].plan;
  const double t_plan = r.solves[bad - 1].t_s, dt = in.controller->settings.dt_s;
  const int Om = in.controller->settings.horizon_steps;
  REQUIRE(pl.cols() == Om);
  double held_vs_clean = 0.0;
  int checked = 0;
  for (std::size_t i = 0; i < r.t_s.size(); ++i) {
    const double t = r.t_s[i];
    const Eigen::Index ii = static_cast<Eigen::Index>(i);
    if (t < t_bad - 1e-9) {
      REQUIRE(r.u_secondary.row(ii) == clean.u_secondary.row(ii));
      continue;
    }
    if (t >= t_next - 1e-9) break;
    // Between the failed instant and the next solve, each setpoint move takes the previous
    // plan's entry for its instant: the plan is held, not reset and not extrapolated.
    const double q = (t - in.scenario.control.first_instant_s) / dt;
    if (std::abs(q - std::round(q)) > 1e-9) continue;
    const long j = std::clamp<long>(std::lround((t - t_plan) / dt), 0, Om - 1);
    CAPTURE(t, j);
    CHECK((r.u_secondary.row(ii).transpose() - pl.col(j)).cwiseAbs().maxCoeff() == 0.0);
    held_vs_clean = std::max(held_vs_clean,
                             (r.u_secondary.row(ii) - clean.u_secondary.row(ii)).cwiseAbs().maxCoeff());
    ++checked;
  }
  CHECK(checked >= 2);
  CHECK(held_vs_clean > 0.0);  // the clean run applied the new plan there
  CHECK(r.u_secondary.allFinite());
  CHECK(r.dp_hat.allFinite());
  // Written: logged as non_finite_estimate, counted in metrics.json, no NaN in any file.
  const std::string dir = ksa().dir + "/run-non-finite-estimate";
  closedloop::write_closed_loop_outputs(dir, in, r, closedloop::summarise(in, r));
  const std::string log = test::read_file(dir + "/mpc_log.csv");
  CHECK(count_lines_with(log, ",non_finite_estimate,0,") == 1);
  CHECK(io::parse_json_file(dir + "/metrics.json")["failed_qp_solves"] == 1);
  check_no_non_finite_text(dir);
}

TEST_CASE("a QP made infeasible at one instant is logged and counted, the plan held",
          "[closedloop][failure]") {
  const closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 8.0);
  const int N = in.model.num_regions();
  // u_{-1} = 5 pu in the first region: the hard headroom rows (-p* <= mu <= 1 - p*) cannot be
  // met within the horizon when each move is limited to the slew rate (30 x 0.005 pu).
  double t_bad = -1.0;
  closedloop::TestHooks hooks;
  hooks.corrupt_estimate = [&](double t, Eigen::VectorXd& p) {
    if (t_bad < 0.0 && t > 3.0) t_bad = t;
    if (t == t_bad) p(p.size() - N) = 5.0;
  };
  const closedloop::RunResult r = closedloop::run(in, {}, &hooks);
  REQUIRE(t_bad > 0.0);
  int failed = 0;
  for (const auto& sr : r.solves) {
    if (sr.t_s == t_bad) {
      CHECK(sr.status == qp::QpStatus::kInfeasible);
      CHECK_FALSE(sr.applied);
      CHECK_FALSE(sr.non_finite_estimate);
    }
    failed += !sr.applied;
  }
  CHECK(failed == 1);
  CHECK(r.failed_solves == 1);
  CHECK(r.u_secondary.allFinite());
}

TEST_CASE("QP solves stopped by an iteration limit of 1 are logged and counted, never fatal",
          "[closedloop][failure]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 8.0);
  in.controller->qp_settings.max_iterations = 1;
  const closedloop::RunResult r = closedloop::run(in);
  int failed = 0;
  bool any_applied = false;
  for (const auto& s : r.solves) {
    if (!s.applied) {
      ++failed;
      CHECK(s.status == qp::QpStatus::kMaxIterations);
    }
    any_applied = any_applied || s.applied;
  }
  REQUIRE(failed >= 1);
  CHECK(r.failed_solves == failed);
  // Until a solve is applied there is no plan to hold: the setpoint stays at its initial 0.
  if (!any_applied) CHECK(r.u_secondary.cwiseAbs().maxCoeff() == 0.0);
  const std::string dir = ksa().dir + "/run-iteration-limit";
  closedloop::write_closed_loop_outputs(dir, in, r, closedloop::summarise(in, r));
  CHECK(count_lines_with(test::read_file(dir + "/mpc_log.csv"), ",max_iterations,0,") == failed);
  CHECK(io::parse_json_file(dir + "/metrics.json")["failed_qp_solves"] == failed);
  check_no_non_finite_text(dir);
}

TEST_CASE("a plant that blows up stops the run, naming the time and the state",
          "[closedloop][failure]") {
  closedloop::RunInputs in = central_step(false, sim::Secondary::kNone, 30.0);
  // Negative damping of 200 pu/s on Central's frequency: e^(200 t) overflows within 4 s.
  const int fs0 = in.model.regions[0].frequency_state;
  in.model.A(fs0, fs0) += 200.0;
  const auto propagator = GENERATE(sim::Propagator::kZeroOrderHold, sim::Propagator::kCvode);
  in.scenario.control.propagator = propagator;
  CAPTURE(propagator == sim::Propagator::kCvode);
  if (propagator == sim::Propagator::kZeroOrderHold) {
    REQUIRE_THROWS_WITH(closedloop::run(in),
                        Catch::StartsWith("simulate: the state X[") &&
                            Catch::Contains(" at t = ") && Catch::Contains("(test-scenario)") &&
                            Catch::Contains("nothing is written"));
  } else {
    // CVODE fails on the way (error test or too much work) or reaches a non-finite state.
    REQUIRE_THROWS_WITH(closedloop::run(in), Catch::StartsWith("simulate: ") &&
                                                 Catch::Contains("(test-scenario)") &&
                                                 Catch::Contains("X["));
  }
}

TEST_CASE("CVODE with max_num_steps = 1 stops the run with too much work, naming the state",
          "[closedloop][failure]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 5.0);
  in.scenario.control.propagator = sim::Propagator::kCvode;
  in.scenario.integrator.max_num_steps = 1;
  REQUIRE_THROWS_WITH(closedloop::run(in),
                      Catch::StartsWith("simulate: CVODE stopped at t = ") &&
                          Catch::Contains("CV_TOO_MUCH_WORK") &&
                          Catch::Contains("largest weighted local error in state ") &&
                          Catch::Contains(" = X[") &&
                          Catch::Contains("raise integrator.max_num_steps"));
}

TEST_CASE("the run's writers refuse a NaN and leave no folder behind", "[closedloop][failure]") {
  const closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 5.0);
  closedloop::RunResult r = closedloop::run(in);
  const closedloop::RunSummary summary = closedloop::summarise(in, r);
  r.df(3, 1) = std::nan("");
  r.in_output[3] = true;
  const std::string dir = ksa().dir + "/run-with-nan";
  REQUIRE_THROWS_WITH(closedloop::write_closed_loop_outputs(dir, in, r, summary),
                      dir + "/timeseries.csv: got NaN in a table; refusing to write a non-finite "
                            "number (a numerical failure upstream produced it)");
  CHECK_FALSE(fs::exists(dir));
}

// --- Divergence and resource bounds (docs/hardening.md §6) ---

namespace {

// A scenario file in the scratch folder: a Central step on KSA 2030 with `extra` members
// (grid_set, control, ...), loaded as a run.
std::string write_limits_scenario(const std::string& name, const io::Json& extra) {
  io::Json doc = {{"schema", "ffr.scenario/1"},
                  {"name", name},
                  {"grid", test::source_path("configs/ksa-2030.json")},
                  {"duration_s", 30.0},
                  {"events", {{{"region", "Central"}, {"time_s", 0.0}, {"magnitude_pu", -0.02}}}}};
  for (auto it = extra.begin(); it != extra.end(); ++it) doc[it.key()] = it.value();
  const std::string path = ksa().dir + "/" + name + ".json";
  io::write_file_atomic(path, doc.dump(1));
  return path;
}

}  // namespace

TEST_CASE("a grid override with a droop near zero stops the closed loop, naming the time, the region and the cause",
          "[closedloop][failure][divergence]") {
  const io::Json droop = {
      {"grid_set",
       {{{"pointer", "/turbine_parameter_sets/steam_reheat_kundur/r_pu"}, {"value", 1e-3}}}}};
  const std::string path = write_limits_scenario("droop-near-zero", droop);
  closedloop::RunInputs in = closedloop::load_run(path);
  REQUIRE_THROWS_AS(closedloop::run(in), NumericalError);
  REQUIRE_THROWS_WITH(
      closedloop::run(in),
      Catch::Matches("simulate: the state X\\[[0-9]+\\] \"[A-Za-z]+\\.df\" \\(the frequency "
                     "deviation of region \"[A-Za-z]+\"\\) is -?[0-9.e+-]+ pu \\(-?[0-9.e+-]+ Hz\\) "
                     "at t = [0-9.e+-]+ s, beyond \\|df\\| <= 0\\.5 pu \\(half of f0 = 60 Hz, a "
                     "frequency no grid reaches\\): the run diverged \\(.*droop-near-zero\\.json\\); "
                     "the run is stopped and nothing is written \\(an unstable loop: check the "
                     "grid's parameters and the controller\\)"));
  // With CVODE the run stops too (the bound, or CVODE failing on the way).
  in.scenario.control.propagator = sim::Propagator::kCvode;
  REQUIRE_THROWS_AS(closedloop::run(in), NumericalError);
}

TEST_CASE("a state of the loop far beyond its scale stops the run", "[closedloop][failure][divergence]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 5.0);
  // The bound on the loop's layout: every state but the ACE integrators (an unstable plant
  // shows in a df first, so an observer state is set beyond the bound directly).
  const closedloop::LoopSystem loop =
      closedloop::assemble_loop(in.model, &*in.primary, &*in.controller, false);
  Eigen::VectorXd X = Eigen::VectorXd::Zero(loop.layout.size);
  std::vector<int> f;
  for (const auto& r : in.model.regions) f.push_back(r.frequency_state);
  X(loop.layout.observer.first) = 2e6;
  const sim::Divergence d = sim::find_divergence(X, f, loop.layout.agc.first);
  REQUIRE(d);
  CHECK(d.state == loop.layout.observer.first);
  CHECK_THAT(sim::describe_divergence(d, loop.describe_state(d.state), "", 60.0, 1.5),
             Catch::StartsWith("the state " + loop.describe_state(d.state) +
                               " is 2e+06 at t = 1.5 s, beyond |x| <= 1e+06"));
}

TEST_CASE("a closed-loop run that would not fit in the memory limit is refused before it starts",
          "[closedloop][limits]") {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 30.0);
  REQUIRE_THROWS_AS(closedloop::run(in, {}, nullptr, 1e-4), InputError);
  REQUIRE_THROWS_WITH(closedloop::run(in, {}, nullptr, 1e-4),
                      Catch::StartsWith("test-scenario: the run would hold ") &&
                          Catch::Contains("MPC moves") && Catch::Contains("the limit is 1e-04 GB") &&
                          Catch::Contains("--max-memory-gb"));
  CHECK_NOTHROW(closedloop::run(in, {}, nullptr, 1.0));
}

// ---- Remark 3 hand-over (Remark 3): the deadband and the supervisor on the KSA loop --------------
namespace {

// The controller the MPC continues with after the hand-over: the case sheet's settings with
// "primary_in_prediction": false, from the same reduced model and primary design.
const mpc::ControllerDesign& ksa_handover_design() {
  static const mpc::ControllerDesign d = [] {
    const Ksa& k = ksa();
    mpc::MpcConfig cfg = mpc::load_mpc_config(test::source_path("configs/mpc/ksa-2030.json"),
                                              k.reduced.region_names);
    cfg.mpc.primary_in_prediction = false;
    return mpc::design_controller(k.reduced, k.primary, cfg, false);
  }();
  return d;
}

closedloop::RunInputs handover_case(double band_hz, bool handover) {
  closedloop::RunInputs in = central_step(true, sim::Secondary::kMpc, 60.0);
  in.scenario.control.initial_disturbance = {{"Central", -0.018}, {"Western", -0.001}};
  sim::DeadbandSpec& db = in.scenario.control.deadband;
  db.present = true;
  db.band_hz = band_hz;
  db.hysteresis_hz = band_hz > 0.0 ? 0.002 : 0.0;
  db.min_dwell_s = band_hz > 0.0 ? 1.0 : 0.0;
  // The first SCADA instant at 3 s and a margin of 0.1 Hz: the hand-over comes at 3 s, after
  // the nadir, while Central's primary is still engaged, so a real output is transferred.
  in.scenario.control.first_instant_s = 3.0;
  if (handover) {
    in.scenario.control.handover.present = true;
    in.scenario.control.handover.margin_hz = 0.1;
    in.handover_controller = ksa_handover_design().controller;
  }
  return in;
}

}  // namespace

TEST_CASE("a deadband of zero width, without the hand-over, reproduces the linear run",
          "[closedloop][deadband]") {
  closedloop::RunInputs lin = central_step(true, sim::Secondary::kMpc);
  lin.scenario.control.initial_disturbance = {{"Central", -0.018}, {"Western", -0.001}};
  const closedloop::RunResult a = closedloop::run(lin);
  closedloop::RunInputs zero = lin;
  zero.scenario.control.deadband.present = true;  // b = h = 0: the deadband is the identity
  const closedloop::RunResult b = closedloop::run(zero);
  REQUIRE(a.t_s == b.t_s);
  CHECK(b.deadband_switches.empty());
  // Both are exact ZOHs of the same loop, the second with the primary input as a separate
  // column (A_open − E e_fᵀ): they differ by rounding, carried through 8 QPs (1e-12 pu seen).
  constexpr double kSameLoopTolerancePu = 1e-10;
  CHECK(max_abs_diff(a.df, b.df) <= kSameLoopTolerancePu);
  CHECK(max_abs_diff(a.rocof, b.rocof) <= kSameLoopTolerancePu);
  CHECK(max_abs_diff(a.u_primary, b.u_primary) <= kSameLoopTolerancePu);
  CHECK(max_abs_diff(a.u_secondary, b.u_secondary) <= kSameLoopTolerancePu);
}

TEST_CASE("the hand-over controller predicts with the reduced model alone, as its matrix exponential does",
          "[closedloop][deadband][handover]") {
  const Ksa& k = ksa();
  const mpc::PredictionModel& pm = ksa_handover_design().controller.prediction;
  const Eigen::Index r = k.reduced.A.rows(), N = k.reduced.B_ibr.cols();
  const double dt = pm.dt_s;
  // [[A, B_u, B_d], 0] Δt: its exponential holds Φ = e^{AΔt} and Γ = ∫_0^Δt e^{As} ds B.
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(r + 2 * N, r + 2 * N);
  aug.topLeftCorner(r, r) = k.reduced.A * dt;
  aug.block(0, r, r, N) = k.reduced.B_ibr * dt;
  aug.block(0, r + N, r, N) = k.reduced.B_disturbance * dt;
  const Eigen::MatrixXd e = aug.exp();
  // 1e-12: the rounding of two exponentials of a 24-state matrix with entries up to ~20/s.
  constexpr double kExpmTolerance = 1e-12;
  CHECK(max_abs_diff(pm.Phi.topLeftCorner(r, r), e.topLeftCorner(r, r)) <= kExpmTolerance);
  CHECK(max_abs_diff(pm.Gamma_u.topRows(r), e.block(0, r, r, N)) <= kExpmTolerance);
  CHECK(max_abs_diff(pm.Gamma_d.topRows(r), e.block(0, r + N, r, N)) <= kExpmTolerance);
  // The filter states ξ keeps for the layout (θ = 0): per region z_d has no input and decays
  // alone, z_c is driven by Δf but enters nothing. The runner passes z = 0, so z_d stays 0 and
  // x̂, the predicted Δf and the tie flows are the reduced model's alone. The zeros that make
  // it so, to the rounding of the exponential (entries O(1), 32 states): 1e-14.
  constexpr double kStructuralZero = 1e-14;
  const Eigen::Index nxi = pm.Phi.rows();
  for (Eigen::Index i = 0; i < N; ++i) {
    const Eigen::Index zd = r + 2 * i, zc = zd + 1;
    for (Eigen::Index j = 0; j < nxi; ++j)
      if (j != zd) CHECK(std::abs(pm.Phi(zd, j)) <= kStructuralZero);
    CHECK(pm.Gamma_u.row(zd).cwiseAbs().maxCoeff() <= kStructuralZero);
    CHECK(pm.Gamma_d.row(zd).cwiseAbs().maxCoeff() <= kStructuralZero);
    CHECK(pm.Phi.col(zc).head(r).cwiseAbs().maxCoeff() <= kStructuralZero);
  }
  CHECK(pm.C_f.rightCols(nxi - r).cwiseAbs().maxCoeff() == 0.0);
  CHECK(pm.C_t.rightCols(nxi - r).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("the supervisor hands over when every deviation nears the band, bumplessly, and the deadband stays off",
          "[closedloop][deadband][handover]") {
  closedloop::RunInputs in = handover_case(0.01, true);
  const closedloop::RunResult r = closedloop::run(in);
  const closedloop::RunResult without = closedloop::run(handover_case(0.01, false));
  const int N = in.model.num_regions();
  const double f0 = in.model.f0_hz, threshold = (0.01 + 0.1) / f0;
  REQUIRE(r.handover_t_s > 0.0);
  CHECK(r.failed_solves == 0);
  // The instant: the first SCADA instant with every |Δf_i| ≤ b + margin after the excursion.
  const auto sample_at = [&](double t) {
    for (std::size_t i = 0; i < r.t_s.size(); ++i)
      if (std::abs(r.t_s[i] - t) < 1e-9) return static_cast<Eigen::Index>(i);
    FAIL("no sample at " << t);
    return Eigen::Index(-1);
  };
  const Eigen::Index ih = sample_at(r.handover_t_s);
  CHECK(r.df.row(ih).cwiseAbs().maxCoeff() <= threshold);
  const double ts = in.controller->settings.applied_steps * in.controller->settings.dt_s;
  for (double t = in.scenario.control.first_instant_s; t < r.handover_t_s - 1e-9; t += ts) {
    const Eigen::Index j = sample_at(t);
    bool armed = false;
    for (Eigen::Index q = 0; q <= j; ++q) armed = armed || r.df.row(q).cwiseAbs().maxCoeff() > threshold;
    CHECK((!armed || r.df.row(j).cwiseAbs().maxCoeff() > threshold));
  }
  // Bumpless: the transferred output is the primary output the plant had at t_h, that is the
  // output of the run without the hand-over at the same sample (the two runs are the same up to
  // t_h): to rounding. The setpoint then takes it over, and moves by at most one slew step.
  const double slew = in.controller->settings.slew_pu_per_step;
  CHECK(r.handover_transfer_pu.cwiseAbs().maxCoeff() > 1e-3);  // a real output is transferred
  for (int i = 0; i < N; ++i) {
    CHECK(std::abs(r.handover_transfer_pu(i) - without.u_primary(ih, i)) <= 1e-12);
    CHECK(std::abs(r.u_secondary(ih, i) - r.u_secondary(ih - 1, i) - r.handover_transfer_pu(i)) <=
          slew + 1e-9);
  }
  // After it: no primary output, no re-engagement, and every solve on the second controller.
  CHECK(r.u_primary.bottomRows(r.t_s.size() - ih).cwiseAbs().maxCoeff() == 0.0);
  for (const closedloop::DeadbandSwitch& w : r.deadband_switches)
    if (w.t_s > r.handover_t_s) CHECK_FALSE(w.engaged);
  // The first solve after it is the second controller's QP at that parameter (solved cold
  // here; the runner warm-starts: the same optimum to the solver's tolerance).
  const closedloop::SolveRecord* after = nullptr;
  for (const closedloop::SolveRecord& s : r.solves)
    if (!after && s.t_s >= r.handover_t_s - 1e-9) after = &s;
  REQUIRE(after != nullptr);
  REQUIRE(after->applied);
  const mpc::Controller& k2 = *in.handover_controller;
  const qp::QpResult cold = qp::make_solver("goldfarb-idnani")
                                ->solve(k2.qp.instantiate(after->parameter), k2.qp_settings, nullptr);
  REQUIRE(cold.status == qp::QpStatus::kSolved);
  const Eigen::VectorXd u0 = after->parameter.tail(N) + cold.x.head(N);
  // 1e-8 pu: two solves of one strictly convex QP to the backend's tolerances.
  CHECK((u0 - after->plan.col(0)).cwiseAbs().maxCoeff() <= 1e-8);
}
TEST_CASE("the hand-over controller must continue the first one's loop, or the run is refused",
          "[closedloop][deadband][handover]") {
  const Ksa& k = ksa();
  mpc::Controller second = ksa_handover_design().controller;
  test::write_artifact(k.dir + "/controller-handover.json", mpc::to_json(second), second);
  mpc::Controller other_observer = second;
  other_observer.observer_gain(0, 0) *= 1.001;
  test::write_artifact(k.dir + "/controller-other-observer.json", mpc::to_json(other_observer),
                       other_observer);
  const auto scenario = [&](const std::string& handover_controller) {
    const std::string path = k.dir + "/handover.json";
    io::write_file_atomic(path, R"({
      "schema": "ffr.scenario/1", "name": "handover", "grid": ")" +
                                    test::source_path("configs/ksa-2030.json") + R"(",
      "duration_s": 10.0,
      "events": [{"region": "Central", "time_s": 0.0, "magnitude_pu": -0.02}],
      "control": {"primary": "primary.json", "secondary": "mpc", "controller": "controller.json",
                  "deadband": {"band_hz": 0.015, "hysteresis_hz": 0.005},
                  "handover": {"controller": ")" + handover_controller + R"(", "margin_hz": 0.01}}
    })");
    return path;
  };
  const closedloop::RunInputs ok = closedloop::load_run(scenario("controller-handover.json"));
  REQUIRE(ok.handover_controller);
  CHECK_FALSE(ok.handover_controller->settings.primary_in_prediction);
  CHECK(closedloop::artifacts_json(ok).at("handover_controller").at("file") ==
        k.dir + "/controller-handover.json");
  REQUIRE_THROWS_WITH(closedloop::load_run(scenario("controller.json")),
                      Catch::StartsWith(k.dir + "/controller.json: /settings/primary_in_prediction: "
                                                "got true; expected false (the controller the MPC "
                                                "continues with after the hand-over"));
  REQUIRE_THROWS_WITH(closedloop::load_run(scenario("controller-other-observer.json")),
                      Catch::StartsWith(k.dir + "/controller-other-observer.json: /observer/gain: "
                                                "differs from the observer of " + k.dir +
                                                "/controller.json; expected the same observer"));
}

TEST_CASE("the zero-order hold of a large sparse loop keeps its non-zeros and the exact steps",
          "[closedloop][propagation]") {
  // Oracle: the augmented exponential expm([[A, B]; [0, 0]] τ) (Eigen's MatrixFunctions, Van
  // Loan), applied densely. A: 150 damped oscillators in a chain, each coupled to its
  // neighbours (like regions on tie-lines), so that Φ(0.01) decays along the chain and most of
  // its entries are below round-off. The propagator drops those (at most eps max|Φ| ‖x‖₁ per
  // step, 7e-14 relative here) and steps by the rest: over 200 steps the states agree to 1e-11
  // relative (the drops accumulated linearly, the loop being stable, with a margin of 5).
  const int blocks = 150, n = 2 * blocks;
  const Eigen::MatrixXd A = test::oscillator_chain(blocks);
  Eigen::MatrixXd Bd = Eigen::MatrixXd::Zero(n, 3), Bu = Eigen::MatrixXd::Zero(n, 3);
  for (int c = 0; c < 3; ++c) {
    Bd(2 * (50 * c) + 1, c) = 1.0;
    Bu(2 * (50 * c + 7) + 1, c) = 0.5;
  }
  const double tau = 0.01;
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 6, n + 6);
  aug.topLeftCorner(n, n) = A * tau;
  aug.block(0, n, n, 3) = Bd * tau;
  aug.block(0, n + 3, n, 3) = Bu * tau;
  const Eigen::MatrixXd E = aug.exp();
  closedloop::ZohPropagator zoh(A, Bd, Bu);
  bool sparse = false;
  const Eigen::Index kept = zoh.stored_nonzeros(tau, &sparse);
  CAPTURE(kept);
  REQUIRE(sparse);
  CHECK(3 * kept <= n * (n + 6));
  Eigen::VectorXd x(n), dp(3), u(3);
  for (int i = 0; i < n; ++i) x(i) = std::sin(0.37 * i);
  dp << -0.02, 0.01, 0.0;
  u << 0.003, -0.001, 0.002;
  Eigen::VectorXd ref = x, f(6);
  f << dp, u;
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    zoh.step(tau, dp, u, x);
    ref = (E.topLeftCorner(n, n) * ref + E.block(0, n, n, 6) * f).eval();
    worst = std::max(worst, (x - ref).cwiseAbs().maxCoeff() / std::max(1.0, ref.cwiseAbs().maxCoeff()));
  }
  CHECK(worst <= 1e-11);
}
