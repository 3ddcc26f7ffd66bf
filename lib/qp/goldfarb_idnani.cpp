// Dense dual active-set QP solver after D. Goldfarb and A. Idnani, "A numerically stable dual
// method for solving strictly convex quadratic programs", Math. Programming 27 (1983) 1-33.
//
// Each two-sided row l <= aᵀx <= u becomes up to two one-sided constraints nᵀx >= b (n = a,
// b = l; n = -a, b = -u). With H = L Lᵀ the method keeps J (JᵀHJ = I) and an upper-triangular R
// with Jᵀ N_active = [R; 0], starts from the unconstrained minimiser and adds the most violated
// constraint, taking primal steps z = J₂ J₂ᵀ n_p and dual steps r = R⁻¹ J₁ᵀ n_p, dropping active
// constraints whose multiplier would turn negative. Every iterate is dual feasible; the first
// primal feasible one is optimal. An unbounded dual step proves infeasibility.
#include <chrono>
#include <cmath>
#include <limits>

#include "io/errors.hpp"
#include "qp/qp.hpp"

namespace ffr::qp {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Constraint {
  int row;
  int side;  // +1: a x >= lower; -1: -a x >= -upper
};

class GoldfarbIdnani final : public QpSolver {
 public:
  std::string name() const override { return "goldfarb-idnani"; }

  QpResult solve(const QpProblem& p, const QpSettings& s, const ActiveSet* warm) override {
    const auto t0 = std::chrono::steady_clock::now();
    p.Validate();
    QpResult res = run(p, s, warm);
    double primal = 0.0, dual = 0.0;
    if (res.x.size() == p.g.size()) qp_residuals(p, res.x, res.y, primal, dual);
    res.primal_residual = primal;
    res.dual_residual = dual;
    res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
  }

 private:
  // Givens rotation zeroing b in (a, b): returns c, s with [c s; -s c] [a; b] = [h; 0].
  static void givens(double a, double b, double& c, double& s) {
    const double h = std::hypot(a, b);
    if (h == 0.0) {
      c = 1.0;
      s = 0.0;
    } else {
      c = a / h;
      s = b / h;
    }
  }

  QpResult run(const QpProblem& p, const QpSettings& st, const ActiveSet* warm) {
    const Eigen::Index n = p.g.size(), m = p.A.rows();
    QpResult res;
    Eigen::LLT<Eigen::MatrixXd> llt(p.H);
    if (llt.info() != Eigen::Success) {
      res.status = QpStatus::kNumericalError;
      res.message = "the Hessian is not positive definite";
      return res;
    }
    const Eigen::MatrixXd L = llt.matrixL();
    // J = L^-T.
    Eigen::MatrixXd J =
        L.transpose().triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(n, n));
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd x = -llt.solve(p.g);
    std::vector<Constraint> active;
    std::vector<double> u;  // multipliers of the active constraints
    auto normal = [&](const Constraint& c) -> Eigen::VectorXd {
      return c.side > 0 ? Eigen::VectorXd(p.A.row(c.row).transpose())
                        : Eigen::VectorXd(-p.A.row(c.row).transpose());
    };
    auto rhs = [&](const Constraint& c) { return c.side > 0 ? p.lower(c.row) : -p.upper(c.row); };
    const Eigen::VectorXd row_norms = p.A.rowwise().norm();
    auto tolerance = [&](const Constraint& c) {
      return st.feasibility_tolerance * std::max({1.0, row_norms(c.row), std::abs(rhs(c))});
    };
    auto is_active = [&](int row) {
      for (const auto& c : active)
        if (c.row == row) return true;
      return false;
    };
    std::vector<Constraint> preferred;
    if (warm) {
      for (std::size_t k = 0; k < warm->rows.size(); ++k) {
        if (warm->rows[k] >= 0 && warm->rows[k] < m)
          preferred.push_back({warm->rows[k], warm->sides[k] >= 0 ? 1 : -1});
      }
    }
    // Removes active constraint k, restoring R upper triangular by rotations applied to J.
    auto drop = [&](std::size_t k) {
      const Eigen::Index q = static_cast<Eigen::Index>(active.size());
      for (Eigen::Index j = static_cast<Eigen::Index>(k); j + 1 < q; ++j) R.col(j) = R.col(j + 1);
      R.col(q - 1).setZero();
      for (Eigen::Index j = static_cast<Eigen::Index>(k); j + 1 < q; ++j) {
        double c, s;
        givens(R(j, j), R(j + 1, j), c, s);
        for (Eigen::Index col = j; col < q - 1; ++col) {
          const double a = R(j, col), b = R(j + 1, col);
          R(j, col) = c * a + s * b;
          R(j + 1, col) = -s * a + c * b;
        }
        const Eigen::VectorXd ja = J.col(j), jb = J.col(j + 1);
        J.col(j) = c * ja + s * jb;
        J.col(j + 1) = -s * ja + c * jb;
      }
      active.erase(active.begin() + static_cast<std::ptrdiff_t>(k));
      u.erase(u.begin() + static_cast<std::ptrdiff_t>(k));
    };

    int iterations = 0;
    while (true) {
      // Step 1: the most violated constraint (a warm-start row first, if violated).
      Constraint pick{-1, 0};
      double worst = 0.0;
      auto consider = [&](const Constraint& c) {
        if (!std::isfinite(rhs(c)) || is_active(c.row)) return false;
        const double slack = normal(c).dot(x) - rhs(c);
        if (slack < -tolerance(c) && slack / std::max(1.0, row_norms(c.row)) < worst) {
          worst = slack / std::max(1.0, row_norms(c.row));
          pick = c;
        }
        return true;
      };
      for (const auto& c : preferred) consider(c);
      if (pick.row < 0) {
        for (Eigen::Index i = 0; i < m; ++i) {
          consider({static_cast<int>(i), 1});
          consider({static_cast<int>(i), -1});
        }
      }
      if (pick.row < 0) break;  // primal feasible: optimal
      const Eigen::VectorXd np = normal(pick);
      double u_new = 0.0;
      // Step 2: steps towards satisfying the picked constraint.
      while (true) {
        if (++iterations > st.max_iterations) {
          res.status = QpStatus::kMaxIterations;
          res.message = "iteration limit reached";
          res.x = x;
          res.iterations = iterations - 1;
          res.y = Eigen::VectorXd::Zero(m);
          return res;
        }
        const Eigen::Index q = static_cast<Eigen::Index>(active.size());
        const Eigen::VectorXd d = J.transpose() * np;
        const Eigen::VectorXd z = J.rightCols(n - q) * d.tail(n - q);
        Eigen::VectorXd r;
        if (q > 0) r = R.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d.head(q));
        double t1 = kInf;
        std::size_t k_block = 0;
        for (Eigen::Index j = 0; j < q; ++j) {
          if (r(j) > 1e-14 && u[static_cast<std::size_t>(j)] / r(j) < t1) {
            t1 = u[static_cast<std::size_t>(j)] / r(j);
            k_block = static_cast<std::size_t>(j);
          }
        }
        const double zn = z.dot(np);
        const double t2 =
            zn > 1e-14 * std::max(1.0, np.squaredNorm()) ? -(np.dot(x) - rhs(pick)) / zn : kInf;
        const double t = std::min(t1, t2);
        if (!std::isfinite(t)) {
          res.status = QpStatus::kInfeasible;
          res.message = "the constraints are infeasible (row " + std::to_string(pick.row) +
                        " cannot be satisfied together with the active set)";
          res.x = x;
          res.iterations = iterations;
          res.y = Eigen::VectorXd::Zero(m);
          return res;
        }
        if (t2 < kInf) x += t * z;
        for (Eigen::Index j = 0; j < q; ++j) u[static_cast<std::size_t>(j)] -= t * r(j);
        u_new += t;
        if (t2 <= t1) {
          // Add the constraint: rotate d(q:) to a multiple of e_q, apply to J's columns.
          Eigen::VectorXd dd = d;
          for (Eigen::Index i = n - 1; i > q; --i) {
            double c, s;
            givens(dd(i - 1), dd(i), c, s);
            dd(i - 1) = c * dd(i - 1) + s * dd(i);
            dd(i) = 0.0;
            const Eigen::VectorXd ja = J.col(i - 1), jb = J.col(i);
            J.col(i - 1) = c * ja + s * jb;
            J.col(i) = -s * ja + c * jb;
          }
          R.col(q).head(q + 1) = dd.head(q + 1);
          active.push_back(pick);
          u.push_back(u_new);
          break;
        }
        // A partial step: drop the blocking constraint and try again.
        drop(k_block);
      }
    }
    res.status = QpStatus::kSolved;
    res.x = x;
    res.iterations = iterations;
    res.y = Eigen::VectorXd::Zero(m);
    for (std::size_t k = 0; k < active.size(); ++k) {
      res.y(active[k].row) += active[k].side * u[k];
      res.active.rows.push_back(active[k].row);
      res.active.sides.push_back(active[k].side);
    }
    res.objective = 0.5 * x.dot(p.H * x) + p.g.dot(x);
    return res;
  }
};

}  // namespace

std::unique_ptr<QpSolver> make_goldfarb_idnani_solver() {
  return std::make_unique<GoldfarbIdnani>();
}

}  // namespace ffr::qp
