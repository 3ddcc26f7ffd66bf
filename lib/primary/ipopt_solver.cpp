// Ipopt backend (interior point, Wächter & Biegler 2006) with a limited-memory quasi-Newton
// Hessian. MUMPS (Ipopt's linear solver in Debian) is not thread-safe, so the caller runs Ipopt
// solves one at a time.
#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpTNLP.hpp>
#include <cmath>
#include <mutex>

#include "io/errors.hpp"
#include "primary/local_solver.hpp"

namespace ffr::primary {
namespace internal {

namespace {

class Tnlp : public Ipopt::TNLP {
 public:
  Tnlp(const LocalProblem& p, const std::array<double, 4>& start) : p_(p), start_(start) {
    for (int i = 0; i < 4; ++i) {
      span_[i] = p.upper[i] > p.lower[i] ? p.upper[i] - p.lower[i] : 1.0;
    }
  }
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = 4;
    m = p_.constraint ? 1 : 0;
    nnz_jac = 4 * m;
    nnz_h = 0;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    for (int i = 0; i < 4; ++i) {
      xl[i] = 0.0;
      xu[i] = p_.upper[i] > p_.lower[i] ? 1.0 : 0.0;
    }
    if (m == 1) {
      gl[0] = -2e19;  // Ipopt's -infinity
      gu[0] = 0.0;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < 4; ++i) {
      x[i] = p_.upper[i] > p_.lower[i] ? std::clamp((start_[i] - p_.lower[i]) / span_[i], 0.0, 1.0)
                                       : 0.0;
    }
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* y, bool, Ipopt::Number& f) override {
    evaluate(y);
    f = f_;
    return std::isfinite(f_);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* y, bool, Ipopt::Number* g) override {
    evaluate(y);
    for (int i = 0; i < 4; ++i) g[i] = g_[i] * span_[i];
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* y, bool, Ipopt::Index m,
              Ipopt::Number* c) override {
    if (m == 1) {
      std::array<double, 4> g{};
      c[0] = p_.constraint(unscale(y), g);
    }
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* y, bool, Ipopt::Index m, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (m == 0) return true;
    if (!values) {
      for (int i = 0; i < 4; ++i) {
        rows[i] = 0;
        cols[i] = i;
      }
      return true;
    }
    std::array<double, 4> g{};
    p_.constraint(unscale(y), g);
    for (int i = 0; i < 4; ++i) values[i] = g[i] * span_[i];
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* y,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number obj,
                         const Ipopt::IpoptData* data, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = data ? data->iter_count() : 0;
    x_final_ = unscale(y);
    f_final_ = obj;
  }
  std::array<double, 4> x_final_{};
  double f_final_ = 0.0;
  int evaluations_ = 0;
  int iterations_ = 0;

 private:
  std::array<double, 4> unscale(const Ipopt::Number* y) const {
    std::array<double, 4> x;
    for (int i = 0; i < 4; ++i) x[i] = p_.lower[i] + span_[i] * y[i];
    return x;
  }
  void evaluate(const Ipopt::Number* y) {
    std::array<double, 4> x = unscale(y);
    if (has_cache_ && x == cached_x_) return;
    f_ = p_.objective(x, g_);
    ++evaluations_;
    cached_x_ = x;
    has_cache_ = true;
  }
  const LocalProblem& p_;
  std::array<double, 4> start_, span_{}, cached_x_{}, g_{};
  double f_ = 0.0;
  bool has_cache_ = false;
};

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "Ipopt_Error";
  }
}

std::mutex g_ipopt_mutex;

}  // namespace

LocalResult solve_ipopt(const LocalProblem& p, const std::array<double, 4>& start,
                        const LocalOptions& o) {
  const std::lock_guard<std::mutex> lock(g_ipopt_mutex);
  Ipopt::SmartPtr<Tnlp> nlp = new Tnlp(p, start);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  // Ipopt's tol is on the scaled KKT error, not on f: 1e-8 reaches the NLopt optimum to 1e-9 in
  // cost on KSA (both solvers agree there) without the hundreds of iterations a tighter tol costs
  // on the flat directions of the identifiability set.
  app->Options()->SetNumericValue("tol", std::max(o.relative_tolerance, 1e-8));
  app->Options()->SetIntegerValue("acceptable_iter", 5);
  app->Options()->SetNumericValue("constr_viol_tol", o.constraint_tolerance);
  app->Options()->SetIntegerValue("max_iter", o.max_evaluations);
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  // The cost is ~1e-4: let Ipopt scale it by its gradient.
  app->Options()->SetStringValue("nlp_scaling_method", "gradient-based");
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw NumericalError("Ipopt: initialisation failed");
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
  LocalResult r;
  r.x = nlp->x_final_;
  for (int i = 0; i < 4; ++i) r.x[i] = std::clamp(r.x[i], p.lower[i], p.upper[i]);
  r.f = nlp->f_final_;
  r.evaluations = nlp->evaluations_;
  r.iterations = nlp->iterations_;
  r.status = status_name(status);
  r.converged = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  return r;
}

}  // namespace internal

}  // namespace ffr::primary
