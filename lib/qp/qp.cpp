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
}

void QpProblem::ValidateVectors() const {
  const Eigen::Index n = g.size(), m = A.rows();
  if (H.rows() != n || H.cols() != n || (m > 0 && A.cols() != n) || lower.size() != m ||
      upper.size() != m) {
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

void qp_residuals(const QpProblem& p, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                  double& primal, double& dual) {
  primal = 0.0;
  if (p.A.rows() > 0) {
    const Eigen::VectorXd ax = p.A * x;
    for (Eigen::Index i = 0; i < ax.size(); ++i) {
      primal = std::max({primal, p.lower(i) - ax(i), ax(i) - p.upper(i)});
    }
  }
  Eigen::VectorXd grad = p.H * x + p.g;
  if (p.A.rows() > 0) grad -= p.A.transpose() * y;
  dual = grad.cwiseAbs().maxCoeff();
}

void check_solution(const QpProblem& p, const QpSettings& settings, QpResult& r,
                    bool check_primal) {
  if (r.status != QpStatus::kSolved || r.x.size() != p.g.size()) return;
  const Eigen::Index m = p.A.rows();
  Eigen::VectorXd y = r.y.size() == m ? r.y : Eigen::VectorXd::Zero(m);
  const Eigen::VectorXd hx = p.H * r.x;
  // Aᵀy over the rows with a multiplier (an active-set answer has few among many rows).
  Eigen::VectorXd aty = Eigen::VectorXd::Zero(p.g.size());
  for (Eigen::Index i = 0; i < m; ++i)
    if (y(i) != 0.0) aty.noalias() += y(i) * p.A.row(i).transpose();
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
  const Eigen::VectorXd ax = p.A * r.x;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double lo = p.lower(i), hi = p.upper(i);
    const double violation = std::max({0.0, lo - ax(i), ax(i) - hi});
    double b = 0.0;
    if (std::isfinite(lo)) b = std::max(b, std::abs(lo));
    if (std::isfinite(hi)) b = std::max(b, std::abs(hi));
    const double limit = settings.feasibility_tolerance * std::max({1.0, p.A.row(i).norm(), b});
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
