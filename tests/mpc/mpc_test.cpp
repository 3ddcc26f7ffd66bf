// The MPC groundwork: artifact readers, the two prediction models against the continuous closed
// loop, the condensed prediction against step-by-step simulation, and the KSA QP solved to KKT.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/atomic_write.hpp"
#include "mpc/condensed_qp.hpp"
#include "mpc/prediction.hpp"
#include "primary/primary_io.hpp"
#include "reduce/reduction_io.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

struct Artifacts {
  mpc::ReducedArtifact reduced;
  mpc::PrimaryArtifact primary;
};

const Artifacts& ksa_artifacts() {
  static const Artifacts a = [] {
    const model::Grid g = test::load_config("ksa-2030.json");
    const auto dir = std::filesystem::temp_directory_path() / "ffr-mpc-test";
    std::filesystem::create_directories(dir);
    const std::string red = (dir / "reduced.json").string(), prim = (dir / "primary.json").string();
    io::write_file_atomic(red, reduce::reduced_to_json(reduce::reduce_model(g, {})).dump());
    primary::DesignSettings s;
    s.starts = 2;
    io::write_file_atomic(prim, primary::primary_to_json(primary::design_primary(g, s)).dump());
    return Artifacts{mpc::load_reduced(red), mpc::load_primary(prim)};
  }();
  return a;
}

}  // namespace

TEST_CASE("artifact readers round-trip reduced.json and primary.json", "[mpc][io]") {
  const Artifacts& a = ksa_artifacts();
  const reduce::ReducedModel rm = reduce::reduce_model(test::load_config("ksa-2030.json"), {});
  // JSON numbers are written with 17 significant digits: exact round trip.
  CHECK((a.reduced.A - rm.A).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.reduced.B_ibr - rm.B_ibr).cwiseAbs().maxCoeff() == 0.0);
  CHECK(a.reduced.region_names ==
        std::vector<std::string>{"Central", "Eastern", "Southern", "Western"});
  CHECK(a.reduced.num_tie_lines() == 4);
  CHECK(a.primary.theta.size() == 4);
  CHECK(a.primary.converter.t_d_s == 0.1);
}

TEST_CASE("exact prediction matches the continuous loop; Tustin's does not", "[mpc][prediction]") {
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
  p.head(n) = aug.exp().topRightCorner(n, 1);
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
