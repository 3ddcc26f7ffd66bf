#include "qp/qp.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "io/errors.hpp"

namespace ffr::qp {

void QpProblem::Validate() const {
  ValidateVectors();
  if (!H.allFinite() || !A.allFinite()) throw InputError("QP: H or A has a non-finite entry");
  if (has_shared_rows()) {
    const SharedRows& r = shared;
    const Eigen::Index n = g.size(), m = num_rows();
    bool ok = A.size() == 0 && r.base.cols() <= n && r.base.allFinite() &&
              static_cast<Eigen::Index>(r.start.size()) == m + 1 && r.start.front() == 0 &&
              r.col.size() == r.value.size() &&
              r.start.back() == static_cast<int>(r.col.size());
    for (Eigen::Index i = 0; ok && i < m; ++i)
      ok = r.base_of[static_cast<std::size_t>(i)] < r.base.rows() &&
           r.start[static_cast<std::size_t>(i)] <= r.start[static_cast<std::size_t>(i) + 1];
    for (std::size_t k = 0; ok && k < r.col.size(); ++k)
      ok = r.col[k] >= 0 && r.col[k] < n && std::isfinite(r.value[k]);
    if (!ok)
      throw InputError("QP: the shared rows are inconsistent (A empty, base k <= n columns, "
                       "base_of < its rows, start m + 1 offsets, columns < n, values finite)");
  }
}

void QpProblem::ValidateVectors() const {
  const Eigen::Index n = g.size(), m = num_rows();
  if (H.rows() != n || H.cols() != n || (m > 0 && !has_shared_rows() && A.cols() != n) ||
      lower.size() != m || upper.size() != m) {
    throw InputError("QP: inconsistent sizes (H n x n, g n, A m x n, lower and upper m)");
  }
  if (!g.allFinite()) throw InputError("QP: g has a non-finite entry");
  for (Eigen::Index i = 0; i < m; ++i) {
    if (std::isnan(lower(i)) || std::isnan(upper(i)) || lower(i) > upper(i)) {
      throw InputError("QP: row " + std::to_string(i) + " has bounds [" + format_number(lower(i)) +
                       ", " + format_number(upper(i)) + "]; expected lower <= upper");
    }
  }
}

std::string to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved:
      return "solved";
    case QpStatus::kInfeasible:
      return "infeasible";
    case QpStatus::kMaxIterations:
      return "max_iterations";
    case QpStatus::kNumericalError:
      return "numerical_error";
  }
  return "unknown";
}

double row_dot(const QpProblem& p, Eigen::Index i, const Eigen::VectorXd& x) {
  if (!p.has_shared_rows()) return p.A.row(i).dot(x);
  const SharedRows& r = p.shared;
  const std::size_t ii = static_cast<std::size_t>(i);
  const int b = r.base_of[ii];
  double v = b >= 0 ? r.base.row(b).dot(x.head(r.base.cols())) : 0.0;
  for (int k = r.start[ii]; k < r.start[ii + 1]; ++k)
    v += r.value[static_cast<std::size_t>(k)] * x(r.col[static_cast<std::size_t>(k)]);
  return v;
}

void add_row(const QpProblem& p, Eigen::Index i, double a, Eigen::VectorXd& out) {
  if (!p.has_shared_rows()) {
    out.noalias() += a * p.A.row(i).transpose();
    return;
  }
  const SharedRows& r = p.shared;
  const std::size_t ii = static_cast<std::size_t>(i);
  const int b = r.base_of[ii];
  if (b >= 0) out.head(r.base.cols()).noalias() += a * r.base.row(b).transpose();
  for (int k = r.start[ii]; k < r.start[ii + 1]; ++k)
    out(r.col[static_cast<std::size_t>(k)]) += a * r.value[static_cast<std::size_t>(k)];
}

void multiply_rows(const QpProblem& p, const Eigen::VectorXd& x, Eigen::VectorXd& out,
                   Eigen::VectorXd& work) {
  if (!p.has_shared_rows()) {
    out.noalias() = p.A * x;
    return;
  }
  const SharedRows& r = p.shared;
  const Eigen::Index m = p.num_rows();
  work.noalias() = r.base * x.head(r.base.cols());
  out.resize(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    const int b = r.base_of[ii];
    double v = b >= 0 ? work(b) : 0.0;
    for (int k = r.start[ii]; k < r.start[ii + 1]; ++k)
      v += r.value[static_cast<std::size_t>(k)] * x(r.col[static_cast<std::size_t>(k)]);
    out(i) = v;
  }
}

Eigen::VectorXd row_norms(const QpProblem& p) {
  if (!p.has_shared_rows()) return p.A.rowwise().norm();
  const Eigen::Index m = p.num_rows();
  Eigen::VectorXd norms(m), row(p.g.size());
  for (Eigen::Index i = 0; i < m; ++i) {
    row.setZero();
    add_row(p, i, 1.0, row);
    norms(i) = row.norm();
  }
  return norms;
}

void qp_residuals(const QpProblem& p, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                  double& primal, double& dual) {
  primal = 0.0;
  const Eigen::Index m = p.num_rows();
  if (m > 0) {
    Eigen::VectorXd ax, work;
    multiply_rows(p, x, ax, work);
    for (Eigen::Index i = 0; i < ax.size(); ++i) {
      primal = std::max({primal, p.lower(i) - ax(i), ax(i) - p.upper(i)});
    }
  }
  Eigen::VectorXd grad = p.H * x + p.g;
  if (m > 0) {
    if (p.has_shared_rows()) {
      for (Eigen::Index i = 0; i < m; ++i)
        if (y(i) != 0.0) add_row(p, i, -y(i), grad);
    } else {
      grad -= p.A.transpose() * y;
    }
  }
  dual = grad.cwiseAbs().maxCoeff();
}

void check_solution(const QpProblem& p, const QpSettings& settings, QpResult& r,
                    bool check_primal) {
  if (r.status != QpStatus::kSolved || r.x.size() != p.g.size()) return;
  const Eigen::Index m = p.num_rows();
  Eigen::VectorXd y = r.y.size() == m ? r.y : Eigen::VectorXd::Zero(m);
  const Eigen::VectorXd hx = p.H * r.x;
  // Aᵀy over the rows with a multiplier (an active-set answer has few among many rows).
  Eigen::VectorXd aty = Eigen::VectorXd::Zero(p.g.size());
  for (Eigen::Index i = 0; i < m; ++i)
    if (y(i) != 0.0) add_row(p, i, y(i), aty);
  auto inf_norm = [](const Eigen::VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; };
  const double dual = inf_norm(hx + p.g - aty);
  const double scale = std::max({1.0, inf_norm(hx), inf_norm(p.g), inf_norm(aty)});
  r.dual_residual = dual;
  r.dual_residual_relative = dual / scale;
  // 1e-6 relative: the realistic KSA QPs of the agreement test end near 1e-8 relative (0.06 on
  // their scale), the same as the QPs at weights 1e12 apart; the guard catches residuals
  // orders of magnitude beyond that, not those.
  constexpr double kDualTolerance = kDualResidualTolerance;
  if (!(dual <= kDualTolerance * scale)) {
    r.status = QpStatus::kNumericalError;
    r.message = "dual residual " + format_number(dual) + " above the tolerance " +
                format_number(kDualTolerance) + " x " + format_number(scale) +
                " (relative to max(1, |H x|, |g|, |A'y|)): not optimal, an ill-conditioned QP";
    return;
  }
  if (!check_primal || m == 0) return;
  Eigen::VectorXd ax, work;
  multiply_rows(p, r.x, ax, work);
  const Eigen::VectorXd norms = row_norms(p);
  for (Eigen::Index i = 0; i < m; ++i) {
    const double lo = p.lower(i), hi = p.upper(i);
    const double violation = std::max({0.0, lo - ax(i), ax(i) - hi});
    double b = 0.0;
    if (std::isfinite(lo)) b = std::max(b, std::abs(lo));
    if (std::isfinite(hi)) b = std::max(b, std::abs(hi));
    const double limit = settings.feasibility_tolerance * std::max({1.0, norms(i), b});
    if (!(violation <= limit)) {
      r.status = QpStatus::kNumericalError;
      r.message = "row " + std::to_string(i) + " violated by " + format_number(violation) +
                  ", above the feasibility tolerance " + format_number(limit) +
                  ": not a feasible solution";
      return;
    }
  }
}

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, SolverMaker> makers{{"goldfarb-idnani", &make_goldfarb_idnani_solver}};
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

void register_solver(const std::string& name, SolverMaker make) {
  Registry& r = registry();
  const std::lock_guard<std::mutex> lock(r.mutex);
  r.makers[name] = make;
}

std::unique_ptr<QpSolver> make_solver(const std::string& name) {
  Registry& r = registry();
  const std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.makers.find(name);
  if (it != r.makers.end()) return it->second();
  std::string have;
  for (const auto& [n, m] : r.makers) have += (have.empty() ? "\"" : ", \"") + n + "\"";
  throw InputError("the QP backend \"" + name + "\" is not built into this program (it has " +
                   have + "; ffr-run links only the runtime libraries: run the scenario with ffr "
                   "simulate, or choose one of those in control.qp_backend)");
}

}  // namespace ffr::qp
