// The MPC groundwork: artifact readers, the two prediction models against the continuous closed
// loop, the condensed prediction against step-by-step simulation, and the KSA QP solved to KKT.
#include <catch2/catch.hpp>
#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "closedloop/loop_system.hpp"
#include "closedloop/mpc_runtime.hpp"
#include "closedloop/propagation.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "model/model_builder.hpp"
#include "mpc/certificate.hpp"
#include "mpc/terminal.hpp"
#include "lti/dense.hpp"
#include "mpc/condensed_qp.hpp"
#include "mpc/condense.hpp"
#include "mpc/controller_design.hpp"
#include "mpc/lifted_qp.hpp"
#include "qp/ipopt_qp.hpp"
#include "mpc/prediction.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

struct Artifacts {
  reduce::ReducedArtifact reduced;  ///< in memory
  primary::PrimaryArtifact primary;
  reduce::ReducedArtifact reduced_read;  ///< the same, written and read back
  primary::PrimaryArtifact primary_read;
};

// Removes this process's scratch folder at exit.
struct MpcScratch {
  std::string path;
  ~MpcScratch() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};
MpcScratch g_scratch;

const Artifacts& ksa_artifacts() {
  static const Artifacts a = [] {
    const model::Grid g = test::load_config("ksa-2030.json");
    const auto dir = std::filesystem::temp_directory_path() / ("ffr-mpc-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    g_scratch.path = dir.string();
    // The stages chained in memory, and read back from the files they write: the readers must
    // return what the writers were given.
    primary::DesignSettings s;
    s.starts = 2;
    Artifacts out{reduce::to_artifact(reduce::reduce_model(g, {})),
                  primary::to_artifact(primary::design_primary(g, s)), {}, {}};
    const std::string red = (dir / "reduced.json").string(), prim = (dir / "primary.json").string();
    out.reduced.file = red;  // where they are written: the grid is recorded relative to it
    out.primary.file = prim;
    io::write_file_atomic(red, reduce::to_json(out.reduced).dump(1));
    io::write_file_atomic(prim, primary::to_json(out.primary).dump(1));
    out.reduced_read = reduce::read_reduced(red);
    out.primary_read = primary::read_primary(prim);
    return out;
  }();
  return a;
}

}  // namespace

TEST_CASE("artifact readers round-trip reduced.json and primary.json", "[mpc][io]") {
  const Artifacts& a = ksa_artifacts();
  const reduce::ReducedModel rm = reduce::reduce_model(test::load_config("ksa-2030.json"), {});
  // JSON numbers are written with 17 significant digits: exact round trip.
  CHECK((a.reduced_read.A - rm.A).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.reduced_read.B_ibr - rm.B_ibr).cwiseAbs().maxCoeff() == 0.0);
  CHECK(a.reduced_read.C == a.reduced.C);
  CHECK(a.reduced_read.B_disturbance == a.reduced.B_disturbance);
  CHECK(a.reduced_read.region_names ==
        std::vector<std::string>{"Central", "Eastern", "Southern", "Western"});
  CHECK(a.reduced_read.ibr_share == a.reduced.ibr_share);
  CHECK(a.reduced_read.state_names == a.reduced.state_names);
  CHECK(a.reduced_read.num_tie_lines() == 4);
  CHECK(a.primary_read.theta.size() == 4);
  CHECK(a.primary_read.converter.t_d_s == 0.1);
  for (std::size_t i = 0; i < a.primary.theta.size(); ++i) {
    CHECK(a.primary_read.theta[i].h_c == a.primary.theta[i].h_c);
    CHECK(a.primary_read.theta[i].gamma == a.primary.theta[i].gamma);
  }
  // One type per file: what the reader returns, written again, is the same document (the
  // design record passes through unchanged).
  CHECK(reduce::to_json(a.reduced_read) == reduce::to_json(a.reduced));
  CHECK(primary::to_json(a.primary_read) == primary::to_json(a.primary));
}

TEST_CASE("reduced.json and primary.json edited in range are refused unless accepted",
          "[mpc][io][provenance]") {
  const Artifacts& a = ksa_artifacts();
  CHECK(a.reduced_read.payload_hash.size() == 64);
  CHECK_FALSE(a.reduced_read.edited);
  CHECK_FALSE(a.primary_read.edited);
  // The grid is recorded relative to the artifact's folder, and resolved from it.
  const io::Json red = io::parse_json_file(a.reduced_read.file);
  CHECK(red["source"]["grid_file"].get<std::string>().rfind("../", 0) == 0);
  CHECK(std::filesystem::equivalent(a.reduced_read.grid_file, test::source_path("configs/ksa-2030.json")));
  const std::string dir = std::filesystem::path(a.reduced_read.file).parent_path().string();
  io::ReadOptions accept;
  accept.accept_edited = true;
  // An in-range edit of one entry of A (10 % on A(0,0)): only the payload hash can tell.
  io::Json edited_red = red;
  edited_red["A"][0][0] = edited_red["A"][0][0].get<double>() * 1.1;
  io::write_file_atomic(dir + "/reduced-edited.json", edited_red.dump(1));
  REQUIRE_THROWS_WITH(reduce::read_reduced(dir + "/reduced-edited.json"),
                      Catch::Contains("reduced-edited.json: /payload_hash_sha256: got \"") &&
                          Catch::Contains("(the file was edited after ffr wrote it; re-run ffr "
                                          "reduce-model "));
  const reduce::ReducedArtifact r = reduce::read_reduced(dir + "/reduced-edited.json", accept);
  CHECK(r.edited);
  CHECK(r.A(0, 0) == Approx(a.reduced_read.A(0, 0) * 1.1));
  // Formatting is not content: the same document written without indentation is not edited.
  io::write_file_atomic(dir + "/reduced-compact.json", red.dump());
  CHECK_FALSE(reduce::read_reduced(dir + "/reduced-compact.json").edited);
  // primary.json: H_c of one region; a start's wall-clock time is not part of the payload.
  io::Json prim = io::parse_json_file(a.primary_read.file);
  prim["regions"][0]["starts"][0]["time_s"] = 99.0;
  io::write_file_atomic(dir + "/primary-time.json", prim.dump(1));
  CHECK_FALSE(primary::read_primary(dir + "/primary-time.json").edited);
  prim["regions"][1]["h_c"] = prim["regions"][1]["h_c"].get<double>() + 0.5;
  io::write_file_atomic(dir + "/primary-edited.json", prim.dump(1));
  REQUIRE_THROWS_WITH(primary::read_primary(dir + "/primary-edited.json"),
                      Catch::Contains("primary-edited.json: /payload_hash_sha256: got \""));
  CHECK(primary::read_primary(dir + "/primary-edited.json", accept).edited);
  // An artifact written before the payload hash: refused, naming the stage to re-run.
  prim.erase("payload_hash_sha256");
  io::write_file_atomic(dir + "/primary-old.json", prim.dump(1));
  REQUIRE_THROWS_WITH(primary::read_primary(dir + "/primary-old.json", accept),
                      Catch::Contains("primary-old.json: /payload_hash_sha256: missing;") &&
                          Catch::Contains("re-run ffr design-primary "));
}

TEST_CASE("exact prediction matches the continuous loop, Tustin's does not", "[mpc][prediction]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel exact =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::PredictionModel tustin =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kTustin);
  const double e_exact = mpc::prediction_error_hz(a.reduced, a.primary, exact, -0.02, 30);
  const double e_tustin = mpc::prediction_error_hz(a.reduced, a.primary, tustin, -0.02, 30);
  CAPTURE(e_exact, e_tustin);
  // ZOH of the continuous loop is exact at the samples: rounding only (1e-12 Hz).
  CHECK(e_exact <= 1e-12);
  // Tustin at Δt = 0.2 s next to T_c = 0.1 s: an error of the size of the ±0.015 Hz band.
  CHECK(e_tustin > 1e-3);
  // Both predict the same steady state: Tustin keeps the DC gain of F_i.
  const Eigen::Index n = exact.Phi.rows();
  Eigen::VectorXd dp = Eigen::VectorXd::Zero(4);
  dp(0) = -0.02;
  auto steady = [&](const mpc::PredictionModel& pm) {
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(pm.Phi.rows(), pm.Phi.rows());
    // The loop mode makes I − Φ singular: least squares picks the zero-circulation steady state.
    const Eigen::VectorXd x = (I - pm.Phi).completeOrthogonalDecomposition().solve(pm.Gamma_d * dp);
    return Eigen::VectorXd(pm.C_f * x);
  };
  CHECK((steady(exact) - steady(tustin)).cwiseAbs().maxCoeff() <= 1e-9);
  (void)n;
  // Both models against one continuous reference, the regions split over 1, 2 and 3 threads
  // (KSA's 4 regions: chunks of 4; 2 + 2; 1 + 1 + 2): each region's step is its own column, so
  // only the products' blocking may differ, and the errors agree to the check's own round-off
  // (1e-12 Hz, the bound the exact model meets above).
  for (int threads : {1, 2, 3}) {
    const std::vector<double> both =
        mpc::prediction_errors_hz(a.reduced, a.primary, {&exact, &tustin}, -0.02, 30, threads);
    CAPTURE(threads, both[0], both[1]);
    REQUIRE(both.size() == 2);
    CHECK(std::abs(both[0] - e_exact) <= 1e-12);
    CHECK(std::abs(both[1] - e_tustin) <= 1e-12);
  }
  const mpc::PredictionModel other_dt =
      mpc::make_prediction_model(a.reduced, a.primary, 0.1, mpc::PrimaryEmbedding::kExact);
  CHECK_THROWS_AS(mpc::prediction_errors_hz(a.reduced, a.primary, {&exact, &other_dt}, -0.02, 30),
                  std::invalid_argument);
}

TEST_CASE("the condensed prediction equals step-by-step simulation", "[mpc][condense]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::MpcSettings s;
  const mpc::CondensedQp qp = mpc::condense(pm, s, a.reduced.ibr_share, a.reduced.f0_hz);
  CHECK(qp.num_moves == 120);
  CHECK(qp.num_variables() == 120 + 16);
  std::mt19937 rng(9);
  std::normal_distribution<double> N01(0.0, 1.0);
  const Eigen::Index nx = pm.Phi.rows();
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd v(qp.num_variables()), p(qp.num_parameters());
    for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = 0.003 * N01(rng);
    for (Eigen::Index i = 0; i < p.size(); ++i) p(i) = 0.01 * N01(rng);
    Eigen::VectorXd xi = p.head(nx), u = p.tail(4);
    const Eigen::VectorXd dp = p.segment(nx, 4);
    for (int k = 0; k <= s.horizon_steps; ++k) {
      const Eigen::VectorXd condensed =
          qp.Sx[static_cast<std::size_t>(k)] * v + qp.Px[static_cast<std::size_t>(k)] * p;
      CAPTURE(trial, k);
      CHECK((condensed - xi).cwiseAbs().maxCoeff() <=
            1e-12 * std::max(1.0, xi.cwiseAbs().maxCoeff()));
      if (k == s.horizon_steps) break;
      u += v.segment(k * 4, 4);
      xi = pm.Phi * xi + pm.Gamma_u * u + pm.Gamma_d * dp;
    }
  }
}

TEST_CASE("the KSA MPC QP: unconstrained optimum solves KKT, constrained optimum satisfies KKT",
          "[mpc][qp]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::MpcSettings s;
  const mpc::CondensedQp cq = mpc::condense(pm, s, a.reduced.ibr_share, a.reduced.f0_hz);
  // A realistic parameter: 1 s after a 0.02 pu load step in Central (continuous loop), the
  // paper's initial estimate ΔP̂ = (-0.018, 0, 0, -0.001), no setpoint yet.
  const mpc::ContinuousLoop cl = mpc::continuous_loop(a.reduced, a.primary);
  const Eigen::Index n = cl.A.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = cl.A;
  aug.topRightCorner(n, 1) = cl.B_d.col(0) * -0.02;
  Eigen::VectorXd p = Eigen::VectorXd::Zero(cq.num_parameters());
  p.head(n) = ffr::lti::expm(aug).topRightCorner(n, 1);
  p.segment(n, 4) << -0.018, 0.0, 0.0, -0.001;
  qp::QpProblem problem = cq.instantiate(p);
  auto solver = qp::make_goldfarb_idnani_solver();
  // Unconstrained: x = -H^-1 g.
  qp::QpProblem free = problem;
  free.A.resize(0, problem.g.size());
  free.lower.resize(0);
  free.upper.resize(0);
  const qp::QpResult u = solver->solve(free, {});
  REQUIRE(u.status == qp::QpStatus::kSolved);
  const Eigen::VectorXd x_kkt = problem.H.ldlt().solve(-problem.g);
  CHECK((u.x - x_kkt).cwiseAbs().maxCoeff() <= 1e-9 * std::max(1.0, x_kkt.cwiseAbs().maxCoeff()));
  // Constrained.
  const qp::QpResult r = solver->solve(problem, {});
  CAPTURE(r.iterations, r.primal_residual, r.dual_residual, r.active.rows.size());
  REQUIRE(r.status == qp::QpStatus::kSolved);
  // KKT to 1e-7 of the gradient's scale (η = 1e6 makes g large; H's condition ~1e8).
  const double scale = std::max(1.0, problem.g.cwiseAbs().maxCoeff());
  CHECK(r.dual_residual <= 1e-7 * scale);
  CHECK(r.primal_residual <= 1e-8);
  const Eigen::VectorXd ax = problem.A * r.x;
  for (Eigen::Index i = 0; i < ax.size(); ++i) {
    if (r.y(i) > 1e-6 * scale) CHECK(std::abs(ax(i) - problem.lower(i)) <= 1e-8);
    if (r.y(i) < -1e-6 * scale) CHECK(std::abs(ax(i) - problem.upper(i)) <= 1e-8);
  }
  // The first move is within the slew limit and raises the Central injection.
  CHECK(r.x(0) > 0.0);
  CHECK(r.x.head(120).cwiseAbs().maxCoeff() <= s.slew_pu_per_step * (1 + 1e-9));
}

namespace {

// Realistic parameter vectors: the prediction model's own response to a random load step in a
// random region (0-0.04 pu), sampled at a random step 0-20, with an estimate within ±20 % of
// the true step and a last setpoint inside the slew-reachable range.
std::vector<Eigen::VectorXd> realistic_parameters(const mpc::PredictionModel& pm, int count,
                                                  unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> region(0, 3), step(0, 20);
  std::uniform_real_distribution<double> mag(0.0, 0.04), rel(0.8, 1.2), set(-0.02, 0.02);
  std::vector<Eigen::VectorXd> out;
  const Eigen::Index nx = pm.Phi.rows();
  for (int t = 0; t < count; ++t) {
    Eigen::VectorXd dp = Eigen::VectorXd::Zero(4), u = Eigen::VectorXd::Zero(4);
    dp(region(rng)) = -mag(rng);
    for (int i = 0; i < 4; ++i) u(i) = set(rng);
    Eigen::VectorXd xi = Eigen::VectorXd::Zero(nx);
    const int k = step(rng);
    for (int j = 0; j < k; ++j) xi = pm.Phi * xi + pm.Gamma_u * u + pm.Gamma_d * dp;
    Eigen::VectorXd p(nx + 8);
    p << xi, dp * rel(rng), u;
    out.push_back(p);
  }
  return out;
}

}  // namespace

// 200 vectors in four test cases of 50 (Ipopt takes about 0.5 s on the lifted QP: the cases run
// in parallel under ctest -j2). FFR_TEST_AGREEMENT_VECTORS=n runs the first n of each case's 50
// instead (the sanitizer build, scripts/sanitize.sh, where Ipopt is ~10x slower): the same seeds,
// so the vectors checked are a prefix of the full run's.
static int agreement_vectors(int full) {
  const char* env = std::getenv("FFR_TEST_AGREEMENT_VECTORS");
  if (env == nullptr || *env == '\0') return full;
  const int n = std::atoi(env);
  return (n >= 1 && n < full) ? n : full;
}

static void check_backends_agree(unsigned seed, int full_count) {
  const int count = agreement_vectors(full_count);
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::MpcSettings s;
  const mpc::CondensedQp cq = mpc::condense(pm, s, a.reduced.ibr_share, a.reduced.f0_hz);
  auto gi = qp::make_goldfarb_idnani_solver();
  auto ip = qp::make_ipopt_qp_solver();
  qp::QpProblem problem = cq.instantiate(Eigen::VectorXd::Zero(cq.num_parameters()));
  int solved = 0;
  for (const Eigen::VectorXd& p : realistic_parameters(pm, count, seed)) {
    cq.update(p, problem);
    const qp::QpResult r = gi->solve(problem, {});
    const mpc::LiftedQp lifted = mpc::lift(pm, s, a.reduced.ibr_share, a.reduced.f0_hz, p);
    const qp::QpResult ri = ip->solve(lifted.problem, {});
    CAPTURE(solved, r.message, ri.message, r.objective, ri.objective, lifted.free_response_cost);
    REQUIRE(r.status == qp::QpStatus::kSolved);
    REQUIRE(ri.status == qp::QpStatus::kSolved);
    // Objective within 1e-6 relative, with a floor of 1e-7 absolute for costs near zero:
    // an interior point keeps every slack ε > 0 at about μ_final, and η = 1e6 turns the 16
    // slacks into up to ~1e-7 of cost (observed up to 2e-8).
    const double full = r.objective + lifted.free_response_cost;
    CHECK(std::abs(full - ri.objective) <= 1e-6 * std::max(0.1, std::abs(full)));
    // The first moves, which the runner applies, agree to 1e-5 pu (0.2 % of the slew limit;
    // near-flat costs leave Ipopt a few 1e-6 pu off, observed 3e-6).
    CHECK((r.x.head(4) - ri.x.head(4)).cwiseAbs().maxCoeff() <= 1e-5);
    ++solved;
  }
  CHECK(solved == count);
}

TEST_CASE("backends agree on realistic KSA MPC QPs (condensed vs lifted), vectors 1-50",
          "[mpc][qp][ipopt]") {
  check_backends_agree(11, 50);
}
TEST_CASE("backends agree on realistic KSA MPC QPs (condensed vs lifted), vectors 51-100",
          "[mpc][qp][ipopt]") {
  check_backends_agree(12, 50);
}
TEST_CASE("backends agree on realistic KSA MPC QPs (condensed vs lifted), vectors 101-150",
          "[mpc][qp][ipopt]") {
  check_backends_agree(13, 50);
}
TEST_CASE("backends agree on realistic KSA MPC QPs (condensed vs lifted), vectors 151-200",
          "[mpc][qp][ipopt]") {
  check_backends_agree(14, 50);
}

TEST_CASE("controller.json: design, write, load round-trips every frozen number", "[mpc][io]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::MpcConfig cfg = mpc::load_mpc_config(
      std::string(FFR_SOURCE_DIR) + "/configs/mpc/ksa-2030.json", a.reduced.region_names);
  CHECK(cfg.mpc.q_diag == std::vector<double>{15, 15, 75, 15});
  const mpc::ControllerDesign d = mpc::design_controller(a.reduced, a.primary, cfg);
  const auto path = std::filesystem::temp_directory_path() / ("ffr-mpc-test-" + std::to_string(::getpid())) / "controller.json";
  io::write_file_atomic(path.string(), mpc::to_json(d.controller).dump(1));
  const mpc::Controller c = mpc::read_controller(path.string());
  const mpc::Controller& o = d.controller;
  // Exact: packed doubles are bit copies, decimal ones are written with 17 digits.
  CHECK(c.qp.H == o.qp.H);
  CHECK(c.qp.A == o.qp.A);
  CHECK(c.qp.E == o.qp.E);
  CHECK(c.qp.G == o.qp.G);
  CHECK(c.qp.c == o.qp.c);
  CHECK(c.qp.lower == o.qp.lower);
  CHECK(c.qp.upper == o.qp.upper);
  CHECK(c.qp.row_kind == o.qp.row_kind);
  CHECK(c.qp.structure_id != 0);
  CHECK(c.prediction.Phi == o.prediction.Phi);
  CHECK(c.prediction.C_nu == o.prediction.C_nu);
  CHECK(c.observer_gain == o.observer_gain);
  CHECK(c.observer_A == o.observer_A);
  CHECK(c.settings.q_diag == o.settings.q_diag);
  CHECK(c.grid_hash == a.reduced.grid_hash);
  CHECK(c.reduced.hash == a.reduced.hash);
  // The observer's error dynamics are Hurwitz, the certificate held, the exact embedding wins.
  CHECK(c.detectable);
  CHECK(c.observer_error_eigenvalues.real().maxCoeff() < 0.0);
  CHECK(c.prediction_error_exact_hz < 1e-9);
  CHECK(c.prediction_error_tustin_hz > 1e3 * c.prediction_error_exact_hz);
  // The loaded QP solves to the designed test solve's objective.
  auto gi = qp::make_goldfarb_idnani_solver();
  const qp::QpResult r = gi->solve(c.qp.instantiate(d.test_parameter), c.qp_settings);
  REQUIRE(r.status == qp::QpStatus::kSolved);
  CHECK(r.objective == Approx(d.test_solves[0].result.objective).epsilon(1e-12));
  // And the two backends' test solves agree (objective relative 1e-6).
  CHECK(d.test_solves[1].result.objective ==
        Approx(d.test_solves[0].result.objective).epsilon(1e-6));
}

TEST_CASE("MPC settings: one rule for ffr.mpc/1 files, controller.json and Validate", "[mpc][settings]") {
  // The rules are read_mpc_config's; Validate applies them to settings made in code (the
  // corpus cases mpc/03 and controller/18-19 show the same messages for the two files).
  mpc::MpcSettings s;  // defaults: horizon 30
  CHECK_NOTHROW(s.Validate());
  s.rocof_window_steps = 500;
  REQUIRE_THROWS_WITH(s.Validate(), Catch::Contains("/rocof_window_steps: got 500; expected an "
                                                    "integer in [1, 29]"));
  s.rocof_window_steps = 3;
  s.applied_steps = 30;
  REQUIRE_THROWS_WITH(s.Validate(),
                      Catch::Contains("/applied_steps: got 30; expected an integer in [1, 29]"));
  s.applied_steps = 20;
  s.slew_pu_per_step = 0.0;
  REQUIRE_THROWS_WITH(s.Validate(), Catch::Contains("/slew_pu_per_step: got 0.0; expected a number "
                                                    "in (0, 10] (pu per step)"));
  s.slew_pu_per_step = 0.005;
  s.q_diag = {15, 15, 75};  // three weights, four regions
  REQUIRE_THROWS_WITH(s.Validate(), Catch::Contains("expected one per region"));
  mpc::MpcConfig c;
  c.file = "my.mpc.json";
  c.mpc.dt_s = 0.0;
  REQUIRE_THROWS_WITH(c.Validate({"A", "B", "C", "D"}),
                      Catch::StartsWith("my.mpc.json: /dt_s: got 0.0; expected a number in (0, 60]"));
}

TEST_CASE("MPC settings: a dt_s below 0.01 s is refused, naming the moves and the horizon",
          "[mpc][settings][limits]") {
  mpc::MpcConfig c;
  c.file = "my.mpc.json";
  c.mpc.dt_s = 1e-6;
  REQUIRE_THROWS_AS(c.Validate({"A", "B", "C", "D"}), InputError);
  REQUIRE_THROWS_WITH(
      c.Validate({"A", "B", "C", "D"}),
      "my.mpc.json: /dt_s: got 1e-06; expected at least 0.01 s (a setpoint move every dt_s: "
      "1e+06 moves a second, each a sample of the run, where the metrics grid has 100; and the "
      "30 steps of the horizon would span 3e-05 s of a frequency response that lasts seconds; "
      "give dt_s >= 0.01, e.g. 0.2)");
  c.mpc.dt_s = 0.01;
  CHECK_NOTHROW(c.Validate({"A", "B", "C", "D"}));
}

namespace {

// The augmented prediction model of mpc/terminal.hpp, z = [ξ; u_{−1}], built here from its
// definition (not from the design's matrices).
struct Augmented {
  Eigen::MatrixXd A, B, G, Cf;
};
Augmented augmented(const mpc::PredictionModel& pm) {
  const Eigen::Index n = pm.Phi.rows(), N = pm.Gamma_u.cols();
  Augmented a;
  a.A = Eigen::MatrixXd::Zero(n + N, n + N);
  a.A.topLeftCorner(n, n) = pm.Phi;
  a.A.topRightCorner(n, N) = pm.Gamma_u;
  a.A.bottomRightCorner(N, N).setIdentity();
  a.B.resize(n + N, N);
  a.B << pm.Gamma_u, Eigen::MatrixXd::Identity(N, N);
  a.G = Eigen::MatrixXd::Zero(n + N, N);
  a.G.topRows(n) = pm.Gamma_d;
  a.Cf = Eigen::MatrixXd::Zero(N, n + N);
  a.Cf.leftCols(n) = pm.C_f;
  return a;
}

}  // namespace

TEST_CASE("terminal lqr: DARE residual on the KSA prediction model, the unseen equilibria",
          "[mpc][terminal]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::MpcSettings s;
  const mpc::TerminalDesign t = mpc::design_terminal(pm, s);
  const Augmented z = augmented(pm);
  const Eigen::Index N = pm.Gamma_u.cols();
  CAPTURE(t.dare_relative_residual, t.V2.cols(), t.unseen_sigma_max, t.seen_sigma_min);
  // The DARE residual by its definition, with the gain recomputed from P (SB02OD is backward
  // stable: round-off ~1e-15 on these 30 states; 1e-10 leaves room for their conditioning).
  const Eigen::MatrixXd R = Eigen::VectorXd::Ones(N).asDiagonal();
  const Eigen::MatrixXd K =
      (R + t.B1.transpose() * t.P * t.B1).ldlt().solve(t.B1.transpose() * t.P * t.A1);
  const Eigen::MatrixXd res = t.A1.transpose() * t.P * t.A1 - t.P -
                              t.A1.transpose() * t.P * t.B1 * K + t.Q1;
  CHECK(res.norm() / t.P.norm() < 1e-10);
  CHECK(t.dare_relative_residual < 1e-10);
  CHECK((K - t.K).norm() <= 1e-10 * K.norm());
  CHECK(lti::eigenvalues(t.A1 - t.B1 * K).cwiseAbs().maxCoeff() < 1.0);
  // The removed directions are equilibria (Ã v = v) that the frequency does not see (C_f v =
  // 0): the tie-line loop and the setpoint redistributions. 1e-12: the rounding of expm.
  REQUIRE(t.V2.cols() >= 1);
  CHECK((z.A * t.V2 - t.V2).norm() < 1e-12);
  CHECK((z.Cf * t.V2).norm() < 1e-12);
  // The gap between them and the rest is wide (the slowest kept direction is far from zero).
  CHECK(t.seen_sigma_min > 1e4 * t.unseen_sigma_max);
  // P is the cost-to-go: for a random e, the LQR's cost summed over 4000 steps.
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  Eigen::VectorXd e(t.P.rows());
  for (Eigen::Index i = 0; i < e.size(); ++i) e(i) = nd(rng);
  double cost = 0.0;
  Eigen::VectorXd x = e;
  for (int k = 0; k < 4000; ++k) {
    const Eigen::VectorXd du = -t.K * x;
    cost += x.dot(t.Q1 * x) + du.dot(R * du);
    x = t.A1 * x + t.B1 * du;
  }
  // 1e-9: the tail after 4000 steps (spectral radius < 1) and the sum's round-off.
  CHECK(cost == Approx(e.dot(t.P * e)).epsilon(1e-9));
}

TEST_CASE("terminal lqr: the set is invariant and keeps the hard limits (sampling), mu_inf",
          "[mpc][terminal]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::MpcSettings s;
  const mpc::TerminalDesign t = mpc::design_terminal(pm, s);
  const Eigen::Index n1 = t.P.rows(), N = pm.Gamma_u.cols();
  const Eigen::MatrixXd Acl = t.A1 - t.B1 * t.K;
  const Eigen::MatrixXd Tinv = t.T.inverse();
  std::mt19937 rng(11);
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  // Points in the ellipsoid eᵀPe <= alpha (uniform in the ball ||T e|| <= √alpha, and on its
  // boundary): the LQR successor stays in it, the slew and the headroom margin hold. 1e-9:
  // round-off on quantities of order 1 (no physical margin is involved).
  int outside = 0, grew = 0, slew = 0, headroom = 0;
  double worst_growth = 0.0;
  for (int i = 0; i < 4000; ++i) {
    Eigen::VectorXd y(n1);
    for (Eigen::Index j = 0; j < n1; ++j) y(j) = nd(rng);
    const double radius = i % 4 == 0 ? 1.0 : std::pow(ud(rng), 1.0 / static_cast<double>(n1));
    y *= std::sqrt(t.alpha) * radius / y.norm();
    const Eigen::VectorXd e = Tinv * y;
    if (e.dot(t.P * e) > t.alpha * (1 + 1e-9)) ++outside;
    const Eigen::VectorXd next = Acl * e;
    worst_growth = std::max(worst_growth, next.dot(t.P * next) / e.dot(t.P * e));
    if (next.dot(t.P * next) > e.dot(t.P * e) * (1 + 1e-9)) ++grew;
    if ((t.K * e).cwiseAbs().maxCoeff() > s.slew_pu_per_step * (1 + 1e-9)) ++slew;
    if (((t.R_mu * e).cwiseAbs() - t.beta).maxCoeff() > 1e-9 * t.beta.maxCoeff()) ++headroom;
  }
  CAPTURE(worst_growth, t.alpha, t.alpha_slew, t.alpha_headroom);
  CHECK(outside == 0);
  CHECK(grew == 0);
  CHECK(slew == 0);
  CHECK(headroom == 0);
  // The box the QP gets is inside: its corners are on the sphere.
  Eigen::VectorXd corner = Eigen::VectorXd::Constant(n1, t.box_bound);
  CHECK(corner.norm() == Approx(std::sqrt(t.alpha)).epsilon(1e-12));
  // μ_∞ and R_mu against a simulation of the whole augmented state under the LQR law, from a
  // random state with a random constant disturbance (the unseen part included).
  const Augmented z = augmented(pm);
  Eigen::VectorXd d(N), z0(z.A.rows());
  for (Eigen::Index i = 0; i < N; ++i) d(i) = 0.01 * nd(rng);
  for (Eigen::Index i = 0; i < z0.size(); ++i) z0(i) = 0.01 * nd(rng);
  const Eigen::VectorXd e0 = t.V1.transpose() * z0 - t.M * d;
  const Eigen::VectorXd mu_inf =
      t.H_mu * (t.V1 * t.M * d + t.V2 * (t.V2.transpose() * z0 + t.W * e0));
  std::vector<Eigen::VectorXd> mu, es;
  Eigen::VectorXd zk = z0;
  for (int k = 0; k < 6000; ++k) {
    const Eigen::VectorXd e = t.V1.transpose() * zk - t.M * d;
    const Eigen::VectorXd du = -t.K * e;
    mu.push_back(t.H_mu * zk + du);  // μ_k = C_ν ξ_k + u_{k−1} + Δu_k
    es.push_back(e);
    zk = z.A * zk + z.B * du + z.G * d;
  }
  // Converged (6000 steps of 0.2 s): Δf back to 0 and μ at μ_∞. 1e-10 relative to the 0.01
  // scale of the data: the tail and the round-off.
  CHECK((z.Cf * zk).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((mu.back() - mu_inf).cwiseAbs().maxCoeff() < 1e-12);
  for (int k : {0, 5, 50}) {
    CAPTURE(k);
    CHECK((mu[static_cast<std::size_t>(k)] - mu_inf - t.R_mu * es[static_cast<std::size_t>(k)])
              .cwiseAbs()
              .maxCoeff() < 1e-12);
  }
}

TEST_CASE("terminal lqr: the QP's added cost is the cost-to-go minus the stage cost at Omega",
          "[mpc][terminal]") {
  const Artifacts& a = ksa_artifacts();
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(a.reduced, a.primary, 0.2, mpc::PrimaryEmbedding::kExact);
  mpc::MpcSettings s;
  const mpc::CondensedQp plain = mpc::condense(pm, s, a.reduced.ibr_share, a.reduced.f0_hz);
  s.terminal = mpc::TerminalKind::kLqr;
  const mpc::TerminalDesign t = mpc::design_terminal(pm, s);
  mpc::CondensedQp term = plain;
  mpc::add_terminal(t, pm, s, term);
  REQUIRE(term.num_constraints() == plain.num_constraints() + t.num_terminal_rows);
  const Eigen::Index N = pm.Gamma_u.cols(), nxi = pm.Phi.rows(), Om = s.horizon_steps;
  std::mt19937 rng(3);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(plain.num_variables());
    Eigen::VectorXd p(plain.num_parameters());
    for (Eigen::Index i = 0; i < plain.num_moves; ++i) v(i) = 0.002 * nd(rng);
    for (Eigen::Index i = 0; i < p.size(); ++i) p(i) = 0.01 * nd(rng);
    // The prediction stepped move by move: ξ_Ω and u_{Ω−1}.
    Eigen::VectorXd xi = p.head(nxi), u = p.tail(N);
    const Eigen::VectorXd d = p.segment(nxi, N);
    for (Eigen::Index k = 0; k < Om; ++k) {
      u += v.segment(k * N, N);
      xi = pm.Phi * xi + pm.Gamma_u * u + pm.Gamma_d * d;
    }
    Eigen::VectorXd zO(nxi + N);
    zO << xi, u;
    const Eigen::VectorXd e = t.V1.transpose() * zO - t.M * d;
    // The same at v = 0 (the part of the objective that does not depend on v).
    Eigen::VectorXd xi0 = p.head(nxi);
    for (Eigen::Index k = 0; k < Om; ++k)
      xi0 = pm.Phi * xi0 + pm.Gamma_u * p.tail(N) + pm.Gamma_d * d;
    Eigen::VectorXd z0(nxi + N);
    z0 << xi0, p.tail(N);
    const Eigen::VectorXd e0 = t.V1.transpose() * z0 - t.M * d;
    const Eigen::MatrixXd D = t.P - t.Q1;
    // The terminal QP has one more variable, ε_T (last), zero here.
    Eigen::VectorXd vt = Eigen::VectorXd::Zero(term.num_variables());
    vt.head(v.size()) = v;
    auto objective = [&](const mpc::CondensedQp& q) {
      const Eigen::VectorXd& x = q.num_variables() == v.size() ? v : vt;
      return 0.5 * x.dot(q.H * x) + (q.G * p + q.c).dot(x);
    };
    const double added = objective(term) - objective(plain);
    const double expected = e.dot(D * e) - e0.dot(D * e0);
    CAPTURE(trial, added, expected);
    // 1e-9 relative: two routes to the same quadratic (condensed matrices vs stepping).
    CHECK(added == Approx(expected).epsilon(1e-9).margin(1e-15));
    // The terminal rows at (v, p): the box on T e and μ_∞ as the design defines it.
    // The terminal rows at (v, ε_T = 0, p): the box on T e (both one-sided halves) and μ_∞ as
    // the design defines it; the plain rows unchanged. 1e-12: round-off on 1e-2 quantities.
    const Eigen::VectorXd rows = term.A * vt + term.E * p;
    const Eigen::Index m0 = plain.num_constraints(), n1 = t.P.rows();
    CHECK((rows.head(m0) - (plain.A * v + plain.E * p)).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((rows.segment(m0, n1) - t.T * e).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((rows.segment(m0 + n1, n1) - t.T * e).cwiseAbs().maxCoeff() < 1e-12);
    const Eigen::VectorXd mu_inf =
        t.H_mu * (t.V1 * t.M * d + t.V2 * (t.V2.transpose() * zO + t.W * e));
    CHECK((rows.segment(m0 + 2 * n1, N) - mu_inf).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(term.row_kind.back() == "slack");
    CHECK(term.num_slacks == plain.num_slacks + 1);
  }
}

TEST_CASE("terminal: \"none\" writes the controller.json of before, \"lqr\" records the design",
          "[mpc][terminal][io]") {
  const Artifacts& a = ksa_artifacts();
  mpc::MpcConfig cfg = mpc::load_mpc_config(test::source_path("configs/mpc/ksa-2030.json"),
                                             a.reduced.region_names);
  const mpc::ControllerDesign plain = mpc::design_controller(a.reduced, a.primary, cfg, false);
  const io::Json j = mpc::to_json(plain.controller);
  // No trace of the key in a "none" file: neither in the settings nor in the record.
  CHECK_FALSE(j.at("settings").contains("terminal"));
  CHECK_FALSE(j.contains("terminal"));
  CHECK_FALSE(j.contains("closed_loop_certificate"));
  // The same settings with "terminal": "none" written out design the same controller, byte for
  // byte (the settings file's name and hash aside, which are the file's).
  io::Json text = io::parse_json_file(cfg.file);
  text["terminal"] = "none";
  const std::string path = g_scratch.path + "/terminal-none.json";
  io::write_file_atomic(path, text.dump(1));
  mpc::MpcConfig none = mpc::load_mpc_config(path, a.reduced.region_names);
  CHECK(none.mpc.terminal == mpc::TerminalKind::kNone);
  none.file = cfg.file;
  none.hash = cfg.hash;
  const mpc::ControllerDesign explicit_none =
      mpc::design_controller(a.reduced, a.primary, none, false);
  const bool same = mpc::to_json(explicit_none.controller) == j;
  CHECK(same);
  // "lqr": the test solve succeeds with the terminal rows, the record is written and read back.
  cfg.mpc.terminal = mpc::TerminalKind::kLqr;
  mpc::ControllerDesign lqr = mpc::design_controller(a.reduced, a.primary, cfg, false);
  REQUIRE(lqr.test_solves.front().result.status == qp::QpStatus::kSolved);
  const std::string out = g_scratch.path + "/controller-lqr.json";
  lqr.controller.file = out;
  io::write_file_atomic(out, mpc::to_json(lqr.controller).dump(1));
  const mpc::Controller back = mpc::read_controller(out);
  CHECK(back.settings.terminal == mpc::TerminalKind::kLqr);
  CHECK(back.qp.num_constraints() == plain.controller.qp.num_constraints() +
                                         lqr.terminal.num_terminal_rows);
  REQUIRE(back.record->contains("terminal"));
  const io::Json& rec = back.record->at("terminal");
  CHECK(rec.at("dare").at("relative_residual").get<double>() == lqr.terminal.dare_relative_residual);
  CHECK(rec.at("set").at("alpha").get<double>() == lqr.terminal.alpha);
  CHECK(rec.at("set").at("constraints").get<int>() == lqr.terminal.num_terminal_rows);
}

TEST_CASE("closed-loop certificate: its spectral radius is the decay of a long closed-loop run",
          "[mpc][certificate]") {
  const Artifacts& a = ksa_artifacts();
  const model::Model m = model::build_model(test::load_config("ksa-2030.json"));
  const mpc::ControllerDesign d = mpc::design_controller(a.reduced, a.primary, {}, false);
  const mpc::Controller& k = d.controller;
  const mpc::ClosedLoopCertificate c = mpc::certify_closed_loop(m, &a.primary, k);
  CAPTURE(c.spectral_radius, c.slowest_time_constant_s, c.slowest_damping, c.zero_modes,
          c.zero_mode_max_distance);
  REQUIRE(c.zero_modes == 1);  // KSA's one tie-line loop (Central-Southern-Western)
  CHECK(c.redistribution_modes == 3);  // N − 1 redistributions of the setpoints
  CHECK(c.zero_mode_max_distance < 1e-9);
  REQUIRE(c.spectral_radius < 1.0);
  // The oracle: the runner's own parts (the loop, the MPC runtime solving the constrained QP,
  // the exact propagator) from a small random state, over 26 SCADA periods. Every solve must
  // leave the hard and soft rows inactive (only the slacks' bounds active), so that the law is
  // the unconstrained one. The differences s_{k+1} − s_k have no component on the zero mode;
  // their norm decays as ρ^k.
  const closedloop::LoopSystem loop = closedloop::assemble_loop(m, &a.primary, &k, false);
  closedloop::MpcRuntime rt(k, loop.layout, "goldfarb-idnani");
  closedloop::ZohPropagator zoh(loop.A, loop.B_disturbance, loop.B_ibr);
  const Eigen::Index N = k.num_regions();
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  Eigen::VectorXd X(loop.layout.size), u = Eigen::VectorXd::Zero(N), dp = u;
  for (Eigen::Index i = 0; i < X.size(); ++i) X(i) = 1e-5 * nd(rng);
  std::vector<Eigen::VectorXd> samples;
  const int h = k.settings.applied_steps, periods = 26;
  for (int p = 0; p <= periods; ++p) {
    Eigen::VectorXd s(X.size() + N);
    s << X, u;
    samples.push_back(s);
    if (p == periods) break;
    const double now = p * h * k.settings.dt_s;
    const closedloop::SolveRecord rec = rt.solve(now, X, u, nullptr);
    REQUIRE(rec.applied);
    for (const auto& [kind, count] : rec.active) CHECK(kind == "slack");
    for (int j = 0; j < h; ++j) {
      rt.move(now + j * k.settings.dt_s, u);
      zoh.step(k.settings.dt_s, dp, u, X);
    }
  }
  // The decay per period of s_{k+1} − s_k: their norm ratio converges only slowly here (the
  // slowest modes come as a close pair, 0.68 and 0.67, with coefficients that cancel, so the
  // norm goes as k ρ^k for a long while: windows of 10-30 periods give 0.70-0.76). The
  // asymptotic rate is read instead by a linear fit of the snapshots (dynamic mode
  // decomposition: D1 ≈ A D0 on the span of D0), whose largest |eigenvalue| is the decay the
  // run shows once the slowest mode alone is left.
  const int K = periods - 2;
  Eigen::MatrixXd D0(samples[0].size(), K), D1(samples[0].size(), K);
  for (int j = 0; j < K; ++j) {
    D0.col(j) = samples[static_cast<std::size_t>(j + 1)] - samples[static_cast<std::size_t>(j)];
    D1.col(j) = samples[static_cast<std::size_t>(j + 2)] - samples[static_cast<std::size_t>(j + 1)];
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(D0, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Eigen::Index rank = 0;
  while (rank < K && svd.singularValues()(rank) > 1e-9 * svd.singularValues()(0)) ++rank;
  const Eigen::MatrixXd U = svd.matrixU().leftCols(rank), V = svd.matrixV().leftCols(rank);
  const Eigen::MatrixXd fit = U.transpose() * D1 * V *
                              svd.singularValues().head(rank).cwiseInverse().asDiagonal();
  const double observed = lti::eigenvalues(fit).cwiseAbs().maxCoeff();
  CAPTURE(observed, rank);
  // 1e-3 relative (0.1 % of ρ; 8e-5 is seen): the snapshots carry the QP's solution error
  // (about 1e-12 of the state's scale) and the fit's truncation, which the close pair amplifies
  // (an eigenvalue of a nearly defective pair moves as the square root of a perturbation).
  CHECK(observed == Approx(c.spectral_radius).epsilon(1e-3));
  // And the lifted map itself reproduces the run period by period (the same law, no QP).
  const mpc::LiftedLoop lifted = mpc::lifted_closed_loop(m, &a.primary, k);
  for (int p = 0; p < periods; ++p)
    CHECK((lifted.F * samples[static_cast<std::size_t>(p)] -
           samples[static_cast<std::size_t>(p + 1)])
              .norm() <= 1e-9 * samples[static_cast<std::size_t>(p)].norm());
}

TEST_CASE("terminal lqr: a mode at 1 the cost sees and no move reaches is refused by name",
          "[mpc][terminal][errors]") {
  // ξ₁ integrates nothing (a mode at 1 no input reaches) and is the frequency; ξ₂ is driven by
  // u. The equilibrium ξ₂ = 2u (Δf = 0) is removed; ξ₁'s mode is left and refused.
  mpc::PredictionModel pm;
  pm.Phi = Eigen::Matrix2d{{1.0, 0.0}, {0.0, 0.5}};
  pm.Gamma_u = Eigen::Vector2d{0.0, 1.0};
  pm.Gamma_d = Eigen::Vector2d{0.0, 1.0};
  pm.C_f = Eigen::RowVector2d{1.0, 0.0};
  pm.C_t = Eigen::MatrixXd::Zero(0, 2);
  pm.C_nu = Eigen::RowVector2d{0.0, 0.0};
  pm.num_reduced_states = 2;
  mpc::MpcSettings s;
  s.q_diag = {1.0};
  s.r_diag = {1.0};
  REQUIRE_THROWS_AS(mpc::design_terminal(pm, s), InputError);
  REQUIRE_THROWS_WITH(mpc::design_terminal(pm, s),
                      Catch::StartsWith("design-controller: terminal \"lqr\" on the prediction "
                                        "model [xi; u_-1]") &&
                          Catch::Contains("no stabilising solution: the mode at lambda = 1 "
                                          "(|lambda| = 1 >= 1) is not reached by B"));
}

TEST_CASE("the prediction model drops exactly the entries at or below its round-off",
          "[mpc][prediction]") {
  // Oracle: the zero-order hold of the continuous loop computed directly (lti), whose entries
  // at or below eps x its largest magnitude must be zero in the prediction model and every other
  // entry bit for bit the same. On an 8-region ring some entries are that small (the response
  // between distant regions over one step), so the rule is exercised (REQUIREd below).
  const model::Grid g = model::load_grid(test::source_path("tests/data/ring8.json"));
  primary::DesignSettings s;
  s.starts = 1;
  const reduce::ReducedArtifact red = reduce::to_artifact(reduce::reduce_model(g, {}));
  const primary::PrimaryArtifact prim = primary::to_artifact(primary::design_primary(g, s));
  const mpc::PredictionModel pm =
      mpc::make_prediction_model(red, prim, 0.2, mpc::PrimaryEmbedding::kExact);
  const mpc::ContinuousLoop c = mpc::continuous_loop(red, prim);
  const Eigen::Index N = red.num_regions();
  Eigen::MatrixXd B(c.A.rows(), 2 * N);
  B << c.B_u, c.B_d;
  const lti::ZeroOrderHold raw = lti::zero_order_hold(c.A, B, 0.2);
  int dropped = 0;
  auto check_matrix = [&](const Eigen::MatrixXd& got, const Eigen::MatrixXd& exact, const char* name) {
    INFO(name);
    REQUIRE(got.rows() == exact.rows());
    REQUIRE(got.cols() == exact.cols());
    const double floor = std::numeric_limits<double>::epsilon() * exact.cwiseAbs().maxCoeff();
    int wrong = 0;
    for (Eigen::Index i = 0; i < exact.rows(); ++i)
      for (Eigen::Index j = 0; j < exact.cols(); ++j) {
        const bool small = std::abs(exact(i, j)) <= floor;
        dropped += small && exact(i, j) != 0.0;
        wrong += small ? got(i, j) != 0.0 : got(i, j) != exact(i, j);
      }
    CHECK(wrong == 0);
  };
  check_matrix(pm.Phi, raw.Phi, "Phi");
  check_matrix(pm.Gamma_u, raw.Gamma.leftCols(N), "Gamma_u");
  check_matrix(pm.Gamma_d, raw.Gamma.rightCols(N), "Gamma_d");
  REQUIRE(dropped > 0);
}
