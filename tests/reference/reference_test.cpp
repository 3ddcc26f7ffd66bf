// ffr against independent references: the KSA 2030 model's eigenvalues, the regions' Hankel
// singular values, the observer's filter Riccati solution and one MPC QP, each recomputed here
// with ffr's library from the configs (nothing read from artifacts ffr wrote) and compared with
// tests/reference/ksa-references.json, computed by scipy/numpy/cvxopt. Regenerate that file with
//   /usr/bin/python3 scripts/reference/make_references.py build/ffr
// (the script's header says what each value is and how it is computed).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "io/json_reader.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "mpc/controller_design.hpp"
#include "mpc/mpc_settings.hpp"
#include "observer/kalman_bucy.hpp"
#include "qp/qp.hpp"
#include "primary/primary_artifact.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

// ---- Tolerances, one per quantity, with the reason -------------------------------------------

// Eigenvalues of the 42-state A (LAPACK dgeev in scipy, Eigen's EigenSolver in ffr): both are
// backward stable, |δλ| <~ κ(λ) eps ||A||. ||A||_2 = 714, ρ(A) = 21.4 and κ <= 336 outside the
// defective cluster (the reference records all three), so the expected difference is <~ 5e-11,
// 2.5e-12 of ρ: 1e-9 of ρ leaves a margin of ~400 while any change to the model's parameters
// moves eigenvalues by far more. The same tolerance holds the mean of a defective cluster (the
// trace of a well-separated invariant subspace is well conditioned).
constexpr double kEigenvalueRelTol = 1e-9;  // × ρ(A), on |λ_ffr − λ_ref| (nearest pairing)
// The defective cluster at −20 (three 2x2 Jordan blocks: the Rowen gas model's b_s = y_s = 0.05 s
// in series, kept by the gas and CCGT blocks of Central, Eastern and Western; nullities 3 and 6
// recorded), κ ~ 1e10: any backward-stable method splits a 2x2 Jordan block by
// ~ sqrt(eps ||A|| ...), measured 3.1e-7 (1.4e-8 of ρ) in scipy and 1.1e-7 apart from ffr's.
// Its members are only required to lie within 1e-6 of ρ (2e-5) of the cluster's mean, a margin
// of ~70 over the split and still far below what a parameter change (e.g. b_s) would move them.
constexpr double kDefectiveMemberRelTol = 1e-6;  // × ρ(A), on |λ_ffr − mean_ref|

// HSVs of the minimal realisation (SLICOT AB13AD in ffr) against scipy's Bartels-Stewart
// Gramians of the non-minimal region: the accuracy docs/reduction.md states for the HSVs,
// 1e-9 σ_1 each (the product P Q of two computed Gramians loses accuracy in the small σ; absolute
// in σ_1 is the meaningful scale). Measured 4.6e-12; scipy's own two routes (eig(P Q) and the
// square-root method) differ by as much, and ffr's artifact agrees with the latter.
constexpr double kHsvRelTol = 1e-9;  // × σ_1 of the region, on every σ_k

// Filter Riccati solution Σ (SLICOT SB02OD, Schur method, in ffr; scipy's solve_continuous_are,
// also a Schur/QZ method, with balancing). Both residuals are ~1e-16 relative; the solution's
// own condition (A_a has N + 1 eigenvalues at 0 that the gain must move) amplifies round-off.
// 1e-9 of max |Σ| (no estimate of the CARE's condition is made here; measured 2.6e-15).
constexpr double kSigmaRelTol = 1e-9;  // × max |Σ_ref|, elementwise

// The test parameter p (1 s after the step): ffr takes expm of the continuous loop at t = 1 s,
// the script sums five ZOH steps of ffr's Φ, Γ_d (dt = 0.2 s): the same quantity through
// different round-off paths, 1e-12 of max |p|.
constexpr double kParameterRelTol = 1e-12;  // × max |p_ref|

// MPC QP. ffr's Goldfarb-Idnani solution is an active-set solution, exact up to the round-off of
// its factorisations. (1) Against cvxopt's interior-point x (stopped at abstol = reltol =
// feastol = 1e-13, recorded gap and complementarity ~1e-10): an interior iterate sits ~µ/z off
// each active row and weakly active rows converge like sqrt(µ), so 1e-6 of max(1, max |x|)
// (measured 4.0e-7, the same as cvxopt's distance to its own polished point). (2) Against the
// polished reference (cvxopt's active set, KKT system solved by numpy with refinement, checked
// feasible with multipliers >= 0, i.e. the exact optimum): both solve the same KKT system
// (condition 8.4e3, multipliers up to 3.7e6 next to x ~ 5e-3), 1e-9 of max(1, max |x|).
// (3) The objective (1.04e5, dominated by η ε) is first-order insensitive to x at the optimum:
// 1e-9 relative.
constexpr double kQpXInteriorTol = 1e-6;   // × max(1, max |x_ref|), against cvxopt's x
constexpr double kQpXPolishedTol = 1e-9;   // × max(1, max |x_ref|), against the polished x
constexpr double kQpObjectiveRelTol = 1e-9;  // × max(1, |objective_ref|)

// ---- The answer file and the in-memory pipeline ------------------------------------------------

const io::Json& references() {
  static const io::Json j =
      io::parse_json_file(test::source_path("tests/reference/ksa-references.json"));
  return j;
}

Eigen::MatrixXd rows_matrix(const io::Json& rows) {
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size());
  const Eigen::Index n = m ? static_cast<Eigen::Index>(rows[0].size()) : 0;
  Eigen::MatrixXd out(m, n);
  for (Eigen::Index i = 0; i < m; ++i) {
    REQUIRE(rows[static_cast<std::size_t>(i)].size() == static_cast<std::size_t>(n));
    for (Eigen::Index k = 0; k < n; ++k)
      out(i, k) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)].get<double>();
  }
  return out;
}

Eigen::VectorXd vector_of(const io::Json& v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) out(static_cast<Eigen::Index>(i)) = v[i].get<double>();
  return out;
}

const model::Grid& ksa_grid() {
  static const model::Grid g = test::load_config("ksa-2030.json");
  return g;
}

const reduce::ReducedModel& ksa_reduced() {
  static const reduce::ReducedModel rm = reduce::reduce_model(ksa_grid(), {});  // defaults, as the CLI
  return rm;
}

// The primary design with the θ the answer file records (primary.json's), so that the primary
// optimisation is not rerun here.
primary::PrimaryArtifact primary_artifact(const reduce::ReducedModel& rm) {
  const io::Json& t = references().at("primary_theta");
  primary::PrimaryArtifact a;
  a.file = "(in memory: theta of tests/reference/ksa-references.json)";
  a.grid_name = rm.grid_name;
  a.grid_hash = rm.grid_hash;
  a.grid_file = rm.grid_file;
  a.converter.t_d_s = t.at("converter").at("t_d_s").get<double>();
  a.converter.t_c_s = t.at("converter").at("t_c_s").get<double>();
  a.converter.r_d_pu = t.at("converter").at("r_d_pu").get<double>();
  for (const auto& r : t.at("regions")) {
    a.region_names.push_back(r.at("name").get<std::string>());
    primary::PrimaryParameters p;
    p.h_c = r.at("h_c").get<double>();
    p.d_c = r.at("d_c").get<double>();
    p.kbar_d = r.at("kbar_d").get<double>();
    p.gamma = r.at("gamma").get<double>();
    a.theta.push_back(p);
  }
  return a;
}

struct ControllerFixture {
  mpc::MpcConfig config;
  mpc::ControllerDesign design;
};

const ControllerFixture& ksa_controller() {
  static const ControllerFixture f = [] {
    const reduce::ReducedModel& rm = ksa_reduced();
    const reduce::ReducedArtifact ra = reduce::to_artifact(rm);
    const primary::PrimaryArtifact pa = primary_artifact(rm);
    ControllerFixture out;
    out.config = mpc::load_mpc_config(test::source_path("configs/mpc/ksa-2030.json"), ra.region_names);
    out.design = mpc::design_controller(ra, pa, out.config, /*reference_solve=*/false);
    return out;
  }();
  return f;
}

// Pairs two multisets of eigenvalues by nearest distance (all pairs, shortest first, each value
// used once) and returns the largest paired distance.
double max_paired_distance(const std::vector<std::complex<double>>& a,
                           const std::vector<std::complex<double>>& b) {
  REQUIRE(a.size() == b.size());
  struct Pair {
    double d;
    std::size_t i, k;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t k = 0; k < b.size(); ++k) pairs.push_back({std::abs(a[i] - b[k]), i, k});
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) { return x.d < y.d; });
  std::vector<bool> used_a(a.size()), used_b(b.size());
  double worst = 0.0;
  std::size_t matched = 0;
  for (const Pair& p : pairs) {
    if (used_a[p.i] || used_b[p.k]) continue;
    used_a[p.i] = used_b[p.k] = true;
    worst = std::max(worst, p.d);
    ++matched;
  }
  REQUIRE(matched == a.size());
  return worst;
}

}  // namespace

TEST_CASE("KSA model eigenvalues match scipy (multiset, nearest pairing)", "[reference][model]") {
  const io::Json& ref = references().at("model_eigenvalues");
  const model::Model m = model::build_model(ksa_grid());
  REQUIRE(m.num_states() == ref.at("num_states").get<int>());
  const Eigen::VectorXcd ev = lti::eigenvalues(m.A);
  std::vector<std::complex<double>> mine(ev.data(), ev.data() + ev.size()), theirs;
  for (const auto& z : ref.at("values")) theirs.emplace_back(z[0].get<double>(), z[1].get<double>());
  REQUIRE(mine.size() == theirs.size());
  const double radius = ref.at("spectral_radius").get<double>();
  // Defective clusters first: ffr's eigenvalues near the cluster's mean, as many as its members,
  // their mean equal to the reference mean; then both sets without them.
  std::vector<bool> mine_used(mine.size()), theirs_used(theirs.size());
  double worst_mean = 0.0, worst_member = 0.0;
  for (const auto& c : ref.at("defective_clusters")) {
    const std::complex<double> mean_ref(c.at("mean")[0].get<double>(), c.at("mean")[1].get<double>());
    std::complex<double> sum = 0.0;
    int count = 0;
    for (std::size_t i = 0; i < mine.size(); ++i) {
      const double d = std::abs(mine[i] - mean_ref);
      if (!mine_used[i] && d <= kDefectiveMemberRelTol * radius) {
        mine_used[i] = true;
        sum += mine[i];
        ++count;
        worst_member = std::max(worst_member, d);
      }
    }
    for (const auto& k : c.at("members")) theirs_used[k.get<std::size_t>()] = true;
    CAPTURE(mean_ref, count);
    REQUIRE(count == c.at("multiplicity").get<int>());
    worst_mean = std::max(worst_mean, std::abs(sum / static_cast<double>(count) - mean_ref));
  }
  std::vector<std::complex<double>> mine_rest, theirs_rest;
  for (std::size_t i = 0; i < mine.size(); ++i)
    if (!mine_used[i]) mine_rest.push_back(mine[i]);
  for (std::size_t i = 0; i < theirs.size(); ++i)
    if (!theirs_used[i]) theirs_rest.push_back(theirs[i]);
  const double worst = max_paired_distance(mine_rest, theirs_rest);
  std::printf("reference: eigenvalues: max |λ_ffr - λ_scipy| = %.3e (%.3e of ρ(A) = %.6g; tol %.0e) "
              "over %zu; defective cluster: mean %.3e (tol %.0e), members within %.3e of ρ of "
              "the mean (tol %.0e)\n",
              worst, worst / radius, radius, kEigenvalueRelTol, mine_rest.size(),
              worst_mean / radius, kEigenvalueRelTol, worst_member / radius,
              kDefectiveMemberRelTol);
  CAPTURE(worst, worst_mean, worst_member, radius);
  CHECK(worst <= kEigenvalueRelTol * radius);
  CHECK(worst_mean <= kEigenvalueRelTol * radius);
}

TEST_CASE("regional Hankel singular values match scipy's Gramians", "[reference][reduce]") {
  const io::Json& ref = references().at("hsv").at("regions");
  const reduce::ReducedModel& rm = ksa_reduced();
  REQUIRE(rm.regions.size() == ref.size());
  double worst_all = 0.0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const reduce::RegionReduction& r = rm.regions[i];
    const io::Json& rr = ref[i];
    CAPTURE(r.name);
    REQUIRE(r.name == rr.at("name").get<std::string>());
    CHECK(r.order_full == rr.at("order_full").get<int>());
    const Eigen::VectorXd sref = vector_of(rr.at("hsv"));
    REQUIRE(r.hsv.size() == sref.size());
    const double worst = (r.hsv - sref).cwiseAbs().maxCoeff() / sref(0);
    worst_all = std::max(worst_all, worst);
    CAPTURE(worst);
    CHECK(worst <= kHsvRelTol);
  }
  std::printf("reference: HSVs: max |σ_ffr - σ_scipy| / σ_1 = %.3e (tol %.0e)\n", worst_all,
              kHsvRelTol);
}

TEST_CASE("the observer's filter Riccati solution matches scipy's CARE", "[reference][observer]") {
  const io::Json& ref = references().at("observer");
  const observer::KalmanBucyObserver& o = ksa_controller().design.observer;
  const Eigen::MatrixXd sref = rows_matrix(ref.at("Sigma"));
  REQUIRE(o.Sigma.rows() == sref.rows());
  REQUIRE(o.Sigma.cols() == sref.cols());
  const double scale = sref.cwiseAbs().maxCoeff();
  const double worst = (o.Sigma - sref).cwiseAbs().maxCoeff() / scale;
  std::printf("reference: Sigma: max |Σ_ffr - Σ_scipy| / max|Σ| = %.3e (tol %.0e; ffr residual %.1e, "
              "scipy residual %.1e)\n",
              worst, kSigmaRelTol, o.riccati_relative_residual,
              ref.at("relative_residual").get<double>());
  CAPTURE(worst, scale);
  CHECK(worst <= kSigmaRelTol);
}

TEST_CASE("the MPC QP at the test parameter matches cvxopt", "[reference][mpc][qp]") {
  const io::Json& ref = references().at("qp");
  const ControllerFixture& f = ksa_controller();
  const mpc::CondensedQp& q = f.design.controller.qp;
  const Eigen::VectorXd pref = vector_of(ref.at("p"));
  REQUIRE(pref.size() == q.num_parameters());
  // The reference's p is design-controller's test parameter.
  const double p_diff =
      (f.design.test_parameter - pref).cwiseAbs().maxCoeff() / pref.cwiseAbs().maxCoeff();
  CAPTURE(p_diff);
  CHECK(p_diff <= kParameterRelTol);
  // Solved at the reference's p, so that only the solvers differ.
  const qp::QpProblem problem = q.instantiate(pref);
  const qp::QpResult r = qp::make_goldfarb_idnani_solver()->solve(problem, f.config.qp);
  REQUIRE(r.status == qp::QpStatus::kSolved);
  const Eigen::VectorXd x_interior = vector_of(ref.at("x"));
  const Eigen::VectorXd x_polished = vector_of(ref.at("x_polished"));
  REQUIRE(r.x.size() == x_interior.size());
  REQUIRE(r.x.size() == x_polished.size());
  const double obj_ref = ref.at("objective_polished").get<double>();
  const double xscale = std::max(1.0, x_polished.cwiseAbs().maxCoeff());
  const double x_diff_interior = (r.x - x_interior).cwiseAbs().maxCoeff() / xscale;
  const double x_diff_polished = (r.x - x_polished).cwiseAbs().maxCoeff() / xscale;
  const double obj_diff = std::abs(r.objective - obj_ref) / std::max(1.0, std::abs(obj_ref));
  std::printf("reference: QP: p %.3e (tol %.0e); x vs cvxopt %.3e (tol %.0e), vs polished %.3e "
              "(tol %.0e); objective %.3e relative (tol %.0e): %.17g vs %.17g\n",
              p_diff, kParameterRelTol, x_diff_interior, kQpXInteriorTol, x_diff_polished,
              kQpXPolishedTol, obj_diff, kQpObjectiveRelTol, r.objective, obj_ref);
  CAPTURE(x_diff_interior, x_diff_polished, obj_diff, r.objective, obj_ref);
  CHECK(x_diff_interior <= kQpXInteriorTol);
  CHECK(x_diff_polished <= kQpXPolishedTol);
  CHECK(obj_diff <= kQpObjectiveRelTol);
}
