// Ipopt backend of the QP interface: the general reference (interior point, exact constant
// Hessian and Jacobian). Ipopt's multipliers λ of g(x) = A x follow L = f + λᵀ g, so ffr's y
// (H x + g = Aᵀ y, y > 0 at a lower bound) is −λ. MUMPS is not thread-safe: one solve at a time.
#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpTNLP.hpp>
#include <Eigen/Sparse>
#include <chrono>
#include <cmath>
#include <mutex>
#include <utility>
#include <vector>

#include "io/errors.hpp"
#include "qp/ipopt_qp.hpp"

namespace ffr::qp {
namespace {

constexpr double kIpoptInf = 2e19;

// The QP's dense matrices are passed to Ipopt by their non-zero entries (the lifted MPC QP
// is sparse; a dense condensed QP stays dense), A held as a sparse matrix for the evaluations.
class QpTnlp : public Ipopt::TNLP {
 public:
  QpTnlp(const QpProblem& p, const Eigen::VectorXd& x0) : p_(p), x0_(x0) {
    std::vector<Eigen::Triplet<double>> t;
    for (Eigen::Index j = 0; j < p.A.cols(); ++j)
      for (Eigen::Index i = 0; i < p.A.rows(); ++i)
        if (p.A(i, j) != 0.0) t.emplace_back(static_cast<int>(i), static_cast<int>(j), p.A(i, j));
    A_.resize(p.A.rows(), p.A.cols());
    A_.setFromTriplets(t.begin(), t.end());
    A_.makeCompressed();
    for (Eigen::Index i = 0; i < p.H.rows(); ++i)
      for (Eigen::Index j = 0; j <= i; ++j)
        if (p.H(i, j) != 0.0 || i == j) h_.emplace_back(static_cast<int>(i), static_cast<int>(j));
    H_ = p.H.sparseView();
  }
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = static_cast<Ipopt::Index>(p_.g.size());
    m = static_cast<Ipopt::Index>(p_.A.rows());
    nnz_jac = static_cast<Ipopt::Index>(A_.nonZeros());
    nnz_h = static_cast<Ipopt::Index>(h_.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    for (Ipopt::Index i = 0; i < n; ++i) {
      xl[i] = -kIpoptInf;
      xu[i] = kIpoptInf;
    }
    for (Ipopt::Index i = 0; i < m; ++i) {
      gl[i] = std::isfinite(p_.lower(i)) ? p_.lower(i) : -kIpoptInf;
      gu[i] = std::isfinite(p_.upper(i)) ? p_.upper(i) : kIpoptInf;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    for (Ipopt::Index i = 0; i < n; ++i) x[i] = x0_.size() == n ? x0_(i) : 0.0;
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    Eigen::Map<const Eigen::VectorXd> v(x, n);
    f = 0.5 * v.dot(H_ * v) + p_.g.dot(v);
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    Eigen::Map<const Eigen::VectorXd> v(x, n);
    Eigen::Map<Eigen::VectorXd>(g, n) = H_ * v + p_.g;
    return true;
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m,
              Ipopt::Number* g) override {
    Eigen::Map<const Eigen::VectorXd> v(x, n);
    Eigen::Map<Eigen::VectorXd>(g, m) = A_ * v;
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    Ipopt::Index k = 0;
    for (Eigen::Index j = 0; j < A_.outerSize(); ++j) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(A_, j); it; ++it, ++k) {
        if (values) {
          values[k] = it.value();
        } else {
          rows[k] = static_cast<Ipopt::Index>(it.row());
          cols[k] = static_cast<Ipopt::Index>(it.col());
        }
      }
    }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    for (std::size_t k = 0; k < h_.size(); ++k) {
      if (values) {
        values[k] = obj_factor * p_.H(h_[k].first, h_[k].second);
      } else {
        rows[k] = h_[k].first;
        cols[k] = h_[k].second;
      }
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number obj,
                         const Ipopt::IpoptData* data, Ipopt::IpoptCalculatedQuantities*) override {
    x_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    y_ = -Eigen::Map<const Eigen::VectorXd>(lambda, m);
    objective_ = obj;
    iterations_ = data ? data->iter_count() : 0;
  }
  Eigen::VectorXd x_, y_;
  double objective_ = 0.0;
  int iterations_ = 0;

 private:
  const QpProblem& p_;
  Eigen::VectorXd x0_;
  Eigen::SparseMatrix<double> A_, H_;
  std::vector<std::pair<int, int>> h_;
};

std::mutex g_mutex;

class IpoptQp final : public QpSolver {
 public:
  std::string name() const override { return "ipopt"; }
  QpResult solve(const QpProblem& p, const QpSettings& s, const ActiveSet*) override {
    const auto t0 = std::chrono::steady_clock::now();
    p.Validate();
    if (p.has_shared_rows())
      throw InputError("QP: the ipopt backend takes A dense, not as shared rows (qp.hpp)");
    const std::lock_guard<std::mutex> lock(g_mutex);
    Ipopt::SmartPtr<QpTnlp> nlp = new QpTnlp(p, Eigen::VectorXd());
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    app->Options()->SetIntegerValue("print_level", 0);
    app->Options()->SetStringValue("sb", "yes");
    app->Options()->SetStringValue("hessian_constant", "yes");
    app->Options()->SetStringValue("jac_c_constant", "yes");
    app->Options()->SetStringValue("jac_d_constant", "yes");
    app->Options()->SetStringValue("mu_strategy", "adaptive");
    app->Options()->SetNumericValue("tol", 1e-10);
    // No gradient scaling: the MPC's slack weights (η = 1e6) would scale the objective by 1e-6
    // and loosen the tolerance on the cost that matters by as much.
    app->Options()->SetStringValue("nlp_scaling_method", "none");
    // No bound relaxation: the default 1e-8 lets slacks go slightly negative, which the linear
    // slack penalties (1e6) turn into a visibly lower, infeasible objective.
    app->Options()->SetNumericValue("bound_relax_factor", 0.0);
    app->Options()->SetNumericValue("constr_viol_tol", s.feasibility_tolerance);
    app->Options()->SetIntegerValue("max_iter", s.max_iterations);
    QpResult res;
    if (app->Initialize() != Ipopt::Solve_Succeeded) {
      res.status = QpStatus::kNumericalError;
      res.message = "Ipopt initialisation failed";
      return res;
    }
    const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
    res.x = nlp->x_;
    res.y = nlp->y_;
    res.iterations = nlp->iterations_;
    res.objective = nlp->objective_;
    switch (st) {
      case Ipopt::Solve_Succeeded:
      case Ipopt::Solved_To_Acceptable_Level:
        res.status = QpStatus::kSolved;
        break;
      case Ipopt::Infeasible_Problem_Detected:
        res.status = QpStatus::kInfeasible;
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
        res.status = QpStatus::kMaxIterations;
        break;
      default:
        res.status = QpStatus::kNumericalError;
        break;
    }
    res.message = "Ipopt status " + std::to_string(static_cast<int>(st));
    if (res.x.size() == p.g.size() && res.y.size() == p.A.rows()) {
      qp_residuals(p, res.x, res.y, res.primal_residual, res.dual_residual);
      // Active set from the multipliers (for warm starts of the active-set backend).
      for (Eigen::Index i = 0; i < res.y.size(); ++i) {
        if (std::abs(res.y(i)) > 1e-9 * std::max(1.0, p.g.cwiseAbs().maxCoeff())) {
          res.active.rows.push_back(static_cast<int>(i));
          res.active.sides.push_back(res.y(i) > 0 ? 1 : -1);
        }
      }
      // Held to the same dual tolerance as every backend (the rows are Ipopt's own
      // constr_viol_tol, the feasibility tolerance, measured on its reformulation).
      check_solution(p, s, res, /*check_primal=*/false);
    } else {
      res.status = QpStatus::kNumericalError;
    }
    res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
  }
};

}  // namespace

std::unique_ptr<QpSolver> make_ipopt_qp_solver() { return std::make_unique<IpoptQp>(); }

void register_ipopt_qp_solver() { register_solver("ipopt", &make_ipopt_qp_solver); }

}  // namespace ffr::qp
