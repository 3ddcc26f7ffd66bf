// The dense dual active-set QP solver against the KKT conditions (a certificate of optimality
// for a strictly convex QP), the unconstrained KKT solution, separable box problems with a
// closed-form answer, and infeasible problems.
#include <catch2/catch.hpp>
#include <algorithm>
#include <limits>
#include <random>

#include "qp/ipopt_qp.hpp"
#include "qp/qp.hpp"

using namespace ffr::qp;

namespace {


QpProblem random_problem(std::mt19937& rng, int n, int m, Eigen::VectorXd* feasible = nullptr) {
  std::normal_distribution<double> N01(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  QpProblem p;
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = N01(rng);
  p.H = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  p.g.resize(n);
  for (int i = 0; i < n; ++i) p.g(i) = 5.0 * N01(rng);
  p.A.resize(m, n);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) p.A(i, j) = N01(rng);
  // Bounds around a known feasible point, some one-sided, some equalities.
  Eigen::VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0(i) = 0.3 * N01(rng);
  const Eigen::VectorXd ax = p.A * x0;
  p.lower.resize(m);
  p.upper.resize(m);
  for (int i = 0; i < m; ++i) {
    const double kind = U(rng);
    p.lower(i) = ax(i) - 0.5 * U(rng);
    p.upper(i) = ax(i) + 0.5 * U(rng);
    if (kind < 0.2)
      p.lower(i) = -kInf;
    else if (kind < 0.4)
      p.upper(i) = kInf;
    else if (kind < 0.45)
      p.lower(i) = p.upper(i) = ax(i);
  }
  if (feasible) *feasible = x0;
  return p;
}

// KKT: stationarity H x + g = Aᵀ y, primal feasibility, dual sign (y_i > 0 only at the lower
// bound, y_i < 0 only at the upper), complementarity.
void check_kkt(const QpProblem& p, const QpResult& r, double tol) {
  REQUIRE(r.status == QpStatus::kSolved);
  const Eigen::VectorXd ax = p.A * r.x;
  const double scale = std::max(1.0, p.g.cwiseAbs().maxCoeff());
  CHECK((p.H * r.x + p.g - p.A.transpose() * r.y).cwiseAbs().maxCoeff() <= tol * scale);
  for (Eigen::Index i = 0; i < ax.size(); ++i) {
    CAPTURE(i, ax(i), p.lower(i), p.upper(i), r.y(i));
    CHECK(ax(i) >= p.lower(i) - tol * std::max(1.0, std::abs(p.lower(i))));
    CHECK(ax(i) <= p.upper(i) + tol * std::max(1.0, std::abs(p.upper(i))));
    if (r.y(i) > tol)
      CHECK(std::abs(ax(i) - p.lower(i)) <= tol * std::max(1.0, std::abs(p.lower(i))));
    if (r.y(i) < -tol)
      CHECK(std::abs(ax(i) - p.upper(i)) <= tol * std::max(1.0, std::abs(p.upper(i))));
  }
}

}  // namespace

TEST_CASE("QP: unconstrained optimum solves the KKT linear system", "[qp]") {
  std::mt19937 rng(1);
  QpProblem p = random_problem(rng, 12, 0);
  const QpResult r = make_goldfarb_idnani_solver()->solve(p, {});
  REQUIRE(r.status == QpStatus::kSolved);
  const Eigen::VectorXd x = p.H.ldlt().solve(-p.g);
  CHECK((r.x - x).cwiseAbs().maxCoeff() <= 1e-10 * x.cwiseAbs().maxCoeff());
  CHECK(r.iterations == 0);
}

TEST_CASE("QP: separable box problem has the clamped solution", "[qp]") {
  // min Σ ½ h_i x_i² + g_i x_i, l_i <= x_i <= u_i: x_i = clamp(-g_i / h_i, l_i, u_i).
  const int n = 30;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  QpProblem p;
  p.H = Eigen::MatrixXd::Zero(n, n);
  p.g.resize(n);
  p.A = Eigen::MatrixXd::Identity(n, n);
  p.lower = Eigen::VectorXd::Constant(n, -0.3);
  p.upper = Eigen::VectorXd::Constant(n, 0.4);
  Eigen::VectorXd expected(n);
  for (int i = 0; i < n; ++i) {
    p.H(i, i) = 1.0 + U(rng) * 0.5;
    p.g(i) = U(rng);
    expected(i) = std::clamp(-p.g(i) / p.H(i, i), -0.3, 0.4);
  }
  const QpResult r = make_goldfarb_idnani_solver()->solve(p, {});
  REQUIRE(r.status == QpStatus::kSolved);
  CHECK((r.x - expected).cwiseAbs().maxCoeff() <= 1e-12);
  check_kkt(p, r, 1e-10);
}

TEST_CASE("QP: random problems satisfy KKT and warm starts give the same answer", "[qp]") {
  std::mt19937 rng(3);
  auto solver = make_goldfarb_idnani_solver();
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 5 + trial % 20, m = 2 * n + trial % 7;
    const QpProblem p = random_problem(rng, n, m);
    CAPTURE(trial, n, m);
    const QpResult r = solver->solve(p, {});
    // 1e-8: the factors' conditioning (H has eigenvalues from 0.1 to ~100) times ε, with margin.
    check_kkt(p, r, 1e-8);
    CHECK(r.primal_residual <= 1e-8);
    CHECK(r.objective == Approx(0.5 * r.x.dot(p.H * r.x) + p.g.dot(r.x)).epsilon(1e-12));
    const QpResult w = solver->solve(p, {}, &r.active);
    REQUIRE(w.status == QpStatus::kSolved);
    CHECK(w.objective == Approx(r.objective).epsilon(1e-9));
    CHECK(w.iterations <= r.iterations);
  }
}

TEST_CASE("QP: infeasible constraints and the iteration limit are reported", "[qp]") {
  QpProblem p;
  p.H = Eigen::MatrixXd::Identity(2, 2);
  p.g = Eigen::Vector2d(1.0, -1.0);
  p.A.resize(2, 2);
  p.A << 1, 1, 1, 1;  // x1 + x2 >= 1 and x1 + x2 <= 0
  p.lower = Eigen::Vector2d(1.0, -kInf);
  p.upper = Eigen::Vector2d(kInf, 0.0);
  const QpResult r = make_goldfarb_idnani_solver()->solve(p, {});
  CHECK(r.status == QpStatus::kInfeasible);
  std::mt19937 rng(4);
  const QpProblem q = random_problem(rng, 20, 60);
  QpSettings tight;
  tight.max_iterations = 1;
  const QpResult s = make_goldfarb_idnani_solver()->solve(q, tight);
  CHECK(s.status == QpStatus::kMaxIterations);
  QpProblem bad = q;
  bad.lower(0) = 1.0;
  bad.upper(0) = 0.0;
  REQUIRE_THROWS_WITH(make_goldfarb_idnani_solver()->solve(bad, {}),
                      "QP: row 0 has bounds [1, 0]; expected lower <= upper");
}

TEST_CASE("QP: the Ipopt backend agrees with the active-set backend", "[qp][ipopt]") {
  std::mt19937 rng(6);
  auto gi = make_goldfarb_idnani_solver();
  auto ip = make_ipopt_qp_solver();
  for (int trial = 0; trial < 50; ++trial) {
    const QpProblem p = random_problem(rng, 6 + trial % 8, 15 + trial % 10);
    const QpResult a = gi->solve(p, {});
    const QpResult b = ip->solve(p, {});
    CAPTURE(trial, a.objective, b.objective, to_string(b.status));
    REQUIRE(b.status == QpStatus::kSolved);
    // Ipopt's tol 1e-10 on the scaled KKT error: objectives within 1e-6 relative (the issue's
    // agreement criterion), multipliers close enough to satisfy KKT at 1e-6.
    CHECK(b.objective == Approx(a.objective).epsilon(1e-6).margin(1e-9));
    CHECK(b.primal_residual <= 1e-8);
    CHECK(b.dual_residual <= 1e-6 * std::max(1.0, p.g.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("QP: a result is solved only within the stated dual tolerance, relative to the QP's scale",
          "[qp]") {
  // Extreme weights (1e12 apart): the absolute dual residual may be large, but the status must be
  // the verdict of the stated tolerance on the relative residual, recomputed here from (x, y).
  QpProblem p;
  p.H = Eigen::Vector3d(1e12, 1.0, 1e-3).asDiagonal();
  p.g = Eigen::Vector3d(3e11, -2.0, 1e-4);
  p.A = Eigen::MatrixXd::Identity(3, 3);
  p.lower = Eigen::Vector3d::Constant(-0.1);
  p.upper = Eigen::Vector3d::Constant(0.5);
  QpResult r = make_goldfarb_idnani_solver()->solve(p, {});
  REQUIRE(r.status == QpStatus::kSolved);
  auto norm = [](const Eigen::VectorXd& v) { return v.cwiseAbs().maxCoeff(); };
  const Eigen::VectorXd hx = p.H * r.x, aty = p.A.transpose() * r.y;
  const double scale = std::max({1.0, norm(hx), norm(p.g), norm(aty)});
  // The residual is recomputed independently; 1e-12 relative: the same sums in another order.
  CHECK(r.dual_residual_relative == Approx(norm(hx + p.g - aty) / scale).margin(1e-12));
  CHECK(r.dual_residual_relative <= kDualResidualTolerance);
  // A result that claims "solved" off the optimum becomes numerical_error, naming the residual.
  QpResult forged = r;
  forged.x(1) += 1.0;  // stationarity off by H(1,1) * 1 = 1 on a scale of 3e11: inside 1e-6
  check_solution(p, {}, forged, false);
  CHECK(forged.status == QpStatus::kSolved);
  forged = r;
  forged.x(0) += 1.0;  // off by 1e12 on a scale of 1e12: far outside
  check_solution(p, {}, forged, false);
  CHECK(forged.status == QpStatus::kNumericalError);
  CHECK_THAT(forged.message, Catch::StartsWith("dual residual ") &&
                                 Catch::Contains("above the tolerance 1e-06"));
  CHECK(forged.dual_residual_relative > kDualResidualTolerance);
}

namespace {

// A QP whose rows repeat linear forms as the distributed MPC's local QPs do: k leading columns
// ("moves") and n − k trailing ones ("slacks"); per base form two rows differing only in a ±1 on
// one trailing column, and every third form also a row of its own (the headroom row); then
// rows with one entry (the slew box, the slacks' signs). Returned with the same rows as dense A.
std::pair<QpProblem, QpProblem> shared_rows_problem(std::mt19937& rng, int k, int slacks, int forms) {
  std::normal_distribution<double> N01(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = k + slacks;
  QpProblem s;
  Eigen::MatrixXd M(k, k);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) M(i, j) = N01(rng);
  s.H = Eigen::MatrixXd::Identity(n, n);
  s.H.topLeftCorner(k, k) = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(k, k);
  s.g.resize(n);
  for (int i = 0; i < k; ++i) s.g(i) = 5.0 * N01(rng);
  for (int i = k; i < n; ++i) s.g(i) = 10.0 + U(rng);  // slacks cost more than they save
  SharedRows& R = s.shared;
  R.base.resize(forms, k);
  for (int b = 0; b < forms; ++b)
    for (int j = 0; j < k; ++j) R.base(b, j) = N01(rng);
  R.start.assign(1, 0);
  std::vector<double> lo, hi;
  auto row = [&](int b, int col, double v, double l, double u) {
    R.base_of.push_back(b);
    if (col >= 0) {
      R.col.push_back(col);
      R.value.push_back(v);
    }
    R.start.push_back(static_cast<int>(R.col.size()));
    lo.push_back(l);
    hi.push_back(u);
  };
  for (int b = 0; b < forms; ++b) {
    const int e = k + b % slacks;
    const double band = 0.2 + U(rng);
    row(b, e, -1.0, -kInf, band);  // form − ε <= band
    row(b, e, 1.0, -band, kInf);   // form + ε >= −band
    if (b % 3 == 0) row(b, -1, 0.0, -2.0 * band, 2.0 * band);
  }
  for (int t = 0; t < k; ++t) row(-1, t, 1.0, -0.5, 0.5);
  for (int j = k; j < n; ++j) row(-1, j, 1.0, 0.0, kInf);
  s.lower = Eigen::Map<Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
  s.upper = Eigen::Map<Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
  QpProblem d = s;
  d.shared = SharedRows{};
  d.A = Eigen::MatrixXd::Zero(s.num_rows(), n);
  for (Eigen::Index i = 0; i < s.num_rows(); ++i) {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    add_row(s, i, 1.0, r);
    d.A.row(i) = r.transpose();
  }
  return {s, d};
}

}  // namespace

TEST_CASE("QP: shared rows give the answers of the same rows stored dense", "[qp]") {
  // Oracle: the same problem with A dense (formed row by row, each row checked against its
  // definition), solved by the same backend: the same active set and iterations, and x and y
  // equal up to the rounding of the rows' products taken in another order (1e-10 of the
  // problem's scale, far below the 1e-9 feasibility tolerance); and the KKT conditions on the
  // dense problem.
  std::mt19937 rng(11);
  auto shared_solver = make_goldfarb_idnani_solver(), dense_solver = make_goldfarb_idnani_solver();
  for (int trial = 0; trial < 40; ++trial) {
    const int k = 4 + trial % 9, slacks = 1 + trial % 4, forms = 3 * k + trial % 5;
    auto [s, d] = shared_rows_problem(rng, k, slacks, forms);
    s.structure_id = d.structure_id = static_cast<std::uint64_t>(trial) + 1;
    CAPTURE(trial, k, slacks, forms);
    // The dense rows are the definition: base part, entries.
    const int i0 = 0;  // a soft row: base 0 in the leading columns, −1 on its slack
    CHECK((d.A.row(i0).head(k) - s.shared.base.row(0)).cwiseAbs().maxCoeff() == 0.0);
    CHECK(d.A(i0, k) == -1.0);
    const QpResult rs = shared_solver->solve(s, {}), rd = dense_solver->solve(d, {});
    REQUIRE(rs.status == QpStatus::kSolved);
    REQUIRE(rd.status == QpStatus::kSolved);
    const double scale = std::max(1.0, rd.y.cwiseAbs().maxCoeff());
    CHECK(rs.iterations == rd.iterations);
    CHECK((rs.x - rd.x).cwiseAbs().maxCoeff() <= 1e-10 * std::max(1.0, rd.x.cwiseAbs().maxCoeff()));
    CHECK((rs.y - rd.y).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    check_kkt(d, rs, 1e-8);
    // Warm-started from the answer: the same answer (the hot start's rows from the shared form).
    const QpResult ws = shared_solver->solve(s, {}, &rs.active);
    REQUIRE(ws.status == QpStatus::kSolved);
    CHECK((ws.x - rs.x).cwiseAbs().maxCoeff() <= 1e-10 * std::max(1.0, rs.x.cwiseAbs().maxCoeff()));
    double primal = 0.0, dual = 0.0;
    qp_residuals(s, rs.x, rs.y, primal, dual);
    double primal_d = 0.0, dual_d = 0.0;
    qp_residuals(d, rs.x, rs.y, primal_d, dual_d);
    CHECK(std::abs(primal - primal_d) <= 1e-12 * scale);
    CHECK(std::abs(dual - dual_d) <= 1e-12 * scale);
  }
}

TEST_CASE("QP: inconsistent shared rows are refused, and Ipopt takes A dense only", "[qp][ipopt]") {
  std::mt19937 rng(12);
  auto [s, d] = shared_rows_problem(rng, 4, 2, 6);
  QpProblem bad = s;
  bad.shared.base_of[1] = 99;  // beyond the base's 6 rows
  REQUIRE_THROWS_WITH(make_goldfarb_idnani_solver()->solve(bad, {}), Catch::Contains("shared rows are inconsistent"));
  bad = s;
  bad.shared.col[0] = 6;  // n = 6 columns: 0..5
  REQUIRE_THROWS_WITH(make_goldfarb_idnani_solver()->solve(bad, {}), Catch::Contains("shared rows are inconsistent"));
  bad = s;
  bad.A = Eigen::MatrixXd::Zero(s.num_rows(), 6);  // both forms at once
  REQUIRE_THROWS_WITH(make_goldfarb_idnani_solver()->solve(bad, {}), Catch::Contains("shared rows are inconsistent"));
  REQUIRE_THROWS_WITH(make_ipopt_qp_solver()->solve(s, {}), Catch::Contains("takes A dense"));
  CHECK(make_ipopt_qp_solver()->solve(d, {}).status == QpStatus::kSolved);
}

TEST_CASE("QP: the primal method from a feasible point reaches the dual method's answer", "[qp]") {
  // Oracles: the KKT conditions (a certificate for a strictly convex QP) and the dual method's
  // answer on the same problem (unique: H is positive definite).
  std::mt19937 rng(21);
  auto solver = make_goldfarb_idnani_solver();
  int primal_steps = 0, primal_moved = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const int n = 5 + trial % 20, m = 2 * n + trial % 7;
    Eigen::VectorXd x0;
    const QpProblem p = random_problem(rng, n, m, &x0);  // x0 meets every row, equalities too
    CAPTURE(trial, n, m);
    const QpResult dual = solver->solve(p, {});
    REQUIRE(dual.status == QpStatus::kSolved);
    const QpResult primal = solver->solve_from(p, {}, x0, nullptr);
    // 1e-8 as for the dual method above: the factors' conditioning times ε, with margin.
    check_kkt(p, primal, 1e-8);
    CHECK(primal.finished_by_primal);
    CHECK(primal.objective == Approx(dual.objective).epsilon(1e-9));
    CHECK((primal.x - dual.x).cwiseAbs().maxCoeff() <= 1e-7 * std::max(1.0, dual.x.cwiseAbs().maxCoeff()));
    primal_steps += primal.iterations;
    if (primal.finished_by_primal && dual.iterations > 0) ++primal_moved;
    // From the answer itself the primal method has nothing to do but confirm the multipliers
    // (a drop for each row at its bound with a zero multiplier); the dual method from no warm
    // set would take dual.iterations again: fewer shows the primal method ran.
    const QpResult again = solver->solve_from(p, {}, dual.x, nullptr);
    REQUIRE(again.status == QpStatus::kSolved);
    CHECK(again.finished_by_primal);
    CHECK((again.x - dual.x).cwiseAbs().maxCoeff() <= 1e-8 * std::max(1.0, dual.x.cwiseAbs().maxCoeff()));
    if (dual.iterations >= 4) CHECK(again.iterations < dual.iterations);
  }
  CHECK(primal_steps > 0);
  CHECK(primal_moved > 50);  // most trials' answers have active rows the start does not
}

TEST_CASE("QP: the primal method on shared rows, and its fallback from a point that is not feasible",
          "[qp]") {
  std::mt19937 rng(22);
  auto solver = make_goldfarb_idnani_solver();
  int past_bound = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int k = 4 + trial % 9, slacks = 1 + trial % 4, forms = 3 * k + trial % 5;
    auto [s, d] = shared_rows_problem(rng, k, slacks, forms);
    s.structure_id = static_cast<std::uint64_t>(trial) + 1;
    CAPTURE(trial, k, slacks, forms);
    const QpResult dual = solver->solve(s, {});
    REQUIRE(dual.status == QpStatus::kSolved);
    // Zero moves and zero slacks meet every row (the bands are positive).
    const Eigen::VectorXd origin = Eigen::VectorXd::Zero(s.g.size());
    for (const ActiveSet* warm : {static_cast<const ActiveSet*>(nullptr), &dual.active}) {
      const QpResult primal = solver->solve_from(s, {}, origin, warm);
      check_kkt(d, primal, 1e-8);
      CHECK(primal.finished_by_primal);
      CHECK(primal.objective == Approx(dual.objective).epsilon(1e-9));
    }
    // A start past a row by less than the tolerance counts as feasible (the row at its bound):
    // the answer with a variable at its bound (a move at its slew limit 0.5, or a slack at 0)
    // pushed out by a quarter of the 1e-9 tolerance (every other row moves by less than that
    // times its norm).
    for (Eigen::Index t = 0; t < s.g.size(); ++t) {
      const bool move = t < k;
      if (move ? std::abs(dual.x(t)) < 0.5 - 1e-12 : dual.x(t) > 1e-12) continue;
      Eigen::VectorXd inside = dual.x;
      inside(t) += (move && dual.x(t) > 0.0 ? 1.0 : -1.0) * 0.25e-9;
      const QpResult near = solver->solve_from(s, {}, inside, nullptr);
      check_kkt(d, near, 1e-8);
      CHECK(near.finished_by_primal);
      ++past_bound;
      break;
    }
    // A start past a slew bound (0.5) is not feasible: the dual method from no warm set, the
    // same path as solve(), to the iteration.
    Eigen::VectorXd outside = origin;
    outside(0) = 0.6;
    const QpResult fallback = solver->solve_from(s, {}, outside, nullptr);
    REQUIRE(fallback.status == QpStatus::kSolved);
    CHECK_FALSE(fallback.finished_by_primal);
    CHECK(fallback.iterations == dual.iterations);
    CHECK((fallback.x - dual.x).cwiseAbs().maxCoeff() == 0.0);
  }
  CHECK(past_bound > 20);  // most answers have a move at its slew limit or a slack at zero
}
