// Dense dual active-set QP solver after D. Goldfarb and A. Idnani, "A numerically stable dual
// method for solving strictly convex quadratic programs", Math. Programming 27 (1983) 1-33.
//
// Each two-sided row l <= aᵀx <= u becomes up to two one-sided constraints nᵀx >= b (n = a,
// b = l; n = -a, b = -u). With H = L Lᵀ the method keeps J (JᵀHJ = I) and an upper-triangular R
// with Jᵀ N_active = [R; 0], starts from the unconstrained minimiser and adds the most violated
// constraint, taking primal steps z = J₂ J₂ᵀ n_p and dual steps r = R⁻¹ J₁ᵀ n_p, dropping active
// constraints whose multiplier would turn negative. Every iterate is dual feasible; the first
// primal feasible one is optimal. An unbounded dual step proves infeasibility.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "io/errors.hpp"
#include "qp/qp.hpp"

namespace ffr::qp {
namespace {

struct Constraint {
  int row;
  int side;  // +1: a x >= lower; -1: -a x >= -upper
};

class GoldfarbIdnani final : public QpSolver {
 public:
  std::string name() const override { return "goldfarb-idnani"; }

  QpResult solve(const QpProblem& p, const QpSettings& s, const ActiveSet* warm) override {
    const auto t0 = std::chrono::steady_clock::now();
    QpResult res;
    if (!prepare(p, res, t0)) return res;
    run(p, s, warm, res);
    finish(p, s, res, t0);
    return res;
  }

  QpResult solve_from(const QpProblem& p, const QpSettings& s, const Eigen::VectorXd& x0,
                      const ActiveSet* warm) override {
    const auto t0 = std::chrono::steady_clock::now();
    QpResult res;
    if (!prepare(p, res, t0)) return res;
    // The primal method gets at most half the iterations, so that the dual method's fallback
    // keeps the other half.
    QpSettings first = s;
    first.max_iterations = std::max(1, s.max_iterations / 2);
    QpResult found;
    const int primal_iterations = primal(p, first, x0, warm, found);
    if (primal_iterations >= 0) {
      // Not handed to the dual method for its refinement: its hot start recomputes the point
      // from the unconstrained minimiser, whose slacks are −η/2 (−5e5 in the MPC), and on
      // ring-8 s4 that cancellation left a move 1.2e-4 pu off where the primal answer was
      // exact. The primal method's steps start from a point of the answer's size.
      res = std::move(found);
      res.finished_by_primal = true;
    } else if (const int spent = -primal_iterations - 1; spent < s.max_iterations) {
      // Not feasible, or the primal method stopped: the dual method from the warm set with
      // the iterations left.
      QpSettings rest = s;
      rest.max_iterations = s.max_iterations - spent;
      run(p, rest, warm, res);
      res.iterations += spent;
    } else {
      res.status = QpStatus::kMaxIterations;
      res.message = "iteration limit reached";
      res.iterations = spent;
      res.x = x0;
      res.y = Eigen::VectorXd::Zero(p.num_rows());
    }
    finish(p, s, res, t0);
    return res;
  }

 private:
  // Validates the problem (its vectors only when H and A are the cached ones) and factorises H
  // unless cached; false (res says why) when H is not positive definite.
  bool prepare(const QpProblem& p, QpResult& res, std::chrono::steady_clock::time_point t0) {
    const bool reuse = p.structure_id != 0 && p.structure_id == cached_id_ &&
                       cached_n_ == p.g.size() && cached_m_ == p.num_rows();
    if (reuse)
      p.ValidateVectors();
    else
      p.Validate();
    residuals_known_ = false;
    if (!reuse && !factorise(p, res)) {
      res.solve_time_s = seconds_since(t0);
      return false;
    }
    return true;
  }

  void finish(const QpProblem& p, const QpSettings& s, QpResult& res,
              std::chrono::steady_clock::time_point t0) {
    if (!residuals_known_ && res.x.size() == p.g.size())
      qp_residuals(p, res.x, res.y, res.primal_residual, res.dual_residual);
    // The final scan makes every row feasible to the tolerance; the dual residual is checked.
    check_solution(p, s, res, /*check_primal=*/false);
    res.solve_time_s = seconds_since(t0);
  }

  static double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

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

  // Columns i, j of M become c M_i + s M_j and -s M_i + c M_j (contiguous: vectorised).
  static void rotate_columns(Eigen::MatrixXd& M, Eigen::Index i, Eigen::Index j, double c,
                             double s) {
    double* a = M.col(i).data();
    double* b = M.col(j).data();
    for (Eigen::Index r = 0; r < M.rows(); ++r) {
      const double ar = a[r], br = b[r];
      a[r] = c * ar + s * br;
      b[r] = -s * ar + c * br;
    }
  }

  // The part that depends on H and A only: the Cholesky factor, J0 = L^-T, the row norms.
  bool factorise(const QpProblem& p, QpResult& res) {
    const Eigen::Index n = p.g.size();
    cached_id_ = 0;
    llt_.compute(p.H);
    if (llt_.info() != Eigen::Success) {
      res.status = QpStatus::kNumericalError;
      res.message = "the Hessian is not positive definite";
      return false;
    }
    J0_ = llt_.matrixU().solve(Eigen::MatrixXd::Identity(n, n));
    hot_rows_.clear();
    hot_id_ = 0;
    row_norms_ = row_norms(p);
    // Trailing columns with few non-zeros (the MPC's slacks: one per row of theirs) are kept as
    // a list, and the scan's A x uses the dense leading block only (shared rows: their own
    // structure, qp.hpp).
    const Eigen::Index m = p.num_rows();
    dense_cols_ = n;
    sparse_.clear();
    while (!p.has_shared_rows() && dense_cols_ > 0) {
      const Eigen::Index c = dense_cols_ - 1;
      const Eigen::Index nonzeros = (p.A.col(c).array() != 0.0).count();
      if (nonzeros * 10 > m) break;
      --dense_cols_;
    }
    for (Eigen::Index c = dense_cols_; c < n && !p.has_shared_rows(); ++c)
      for (Eigen::Index i = 0; i < m; ++i)
        if (p.A(i, c) != 0.0) sparse_.push_back({i, c, p.A(i, c)});
    cached_id_ = p.structure_id;
    cached_n_ = n;
    cached_m_ = m;
    return true;
  }

  // Adds constraint c to the active set's factorisation: d = Jᵀ n is rotated to a multiple of
  // e_q in its trailing part, the rotations applied to J's columns; d's head becomes R's column.
  void add_to_factorisation(Eigen::VectorXd& d, Eigen::Index n) {
    const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
    for (Eigen::Index i = n - 1; i > q; --i) {
      double c, s;
      givens(d(i - 1), d(i), c, s);
      d(i - 1) = c * d(i - 1) + s * d(i);
      d(i) = 0.0;
      rotate_columns(J_, i - 1, i, c, s);
    }
    R_.col(q).head(q + 1) = d.head(q + 1);
  }

  // Removes active constraint k, restoring R upper triangular by rotations applied to J.
  void remove_from_factorisation(std::size_t k) {
    const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
    for (Eigen::Index j = static_cast<Eigen::Index>(k); j + 1 < q; ++j) R_.col(j) = R_.col(j + 1);
    R_.col(q - 1).setZero();
    for (Eigen::Index j = static_cast<Eigen::Index>(k); j + 1 < q; ++j) {
      double c, s;
      givens(R_(j, j), R_(j + 1, j), c, s);
      for (Eigen::Index col = j; col < q - 1; ++col) {
        const double a = R_(j, col), b = R_(j + 1, col);
        R_(j, col) = c * a + s * b;
        R_(j + 1, col) = -s * a + c * b;
      }
      rotate_columns(J_, j, j + 1, c, s);
    }
    is_active_[static_cast<std::size_t>(active_[k].row)] = 0;
    active_.erase(active_.begin() + static_cast<std::ptrdiff_t>(k));
  }

  // Hot start from the warm active set: the equality-constrained optimum on those rows,
  //   u = (RᵀR)⁻¹ (b − Nᵀ x0),  x = x0 + J₁ R u;
  // the factorisation of the same set as in the last hot start is reused. Rows with a negative
  // multiplier are left in: the caller drops them one at a time (a dual feasible start), which
  // keeps the rest of the set. Returns false (and leaves a cold start) when no set is installed.
  bool hot_start(const QpProblem& p, const ActiveSet& warm) {
    const Eigen::Index n = p.g.size(), m = p.num_rows();
    std::vector<Constraint> rows;
    for (std::size_t k = 0; k < warm.rows.size() && k < warm.sides.size(); ++k) {
      const int row = warm.rows[k];
      if (row < 0 || row >= m) continue;
      const int side = warm.sides[k] >= 0 ? 1 : -1;
      const double b = side_bound(p, row, side);
      if (!std::isfinite(b)) continue;
      rows.push_back({row, side});
    }
    if (rows.empty() || static_cast<Eigen::Index>(rows.size()) >= n) return false;
    const bool same = rows.size() == hot_rows_.size() &&
                      std::equal(rows.begin(), rows.end(), hot_rows_.begin(),
                                 [](const Constraint& a, const Constraint& b) {
                                   return a.row == b.row && a.side == b.side;
                                 });
    const bool related = hot_id_ == cached_id_ && cached_id_ != 0 && !hot_rows_.empty();
    if (same && related) {
      J_ = hot_J_;
      R_ = hot_R_;
      active_ = hot_rows_;
    } else {
      // From the last hot start's factorisation when there is one (and it has not been updated
      // kHotRefresh times since it was built from J0): its rows not in the new set dropped, the
      // new ones added; otherwise from the unconstrained start.
      if (related && hot_updates_ < kHotRefresh) {
        J_ = hot_J_;
        R_ = hot_R_;
        active_ = hot_rows_;
        for (const Constraint& c : active_) is_active_[static_cast<std::size_t>(c.row)] = 1;
        for (std::size_t k = active_.size(); k-- > 0;) {
          const Constraint& c = active_[k];
          const bool keep = std::any_of(rows.begin(), rows.end(), [&](const Constraint& r) {
            return r.row == c.row && r.side == c.side;
          });
          if (!keep) remove_from_factorisation(k);
        }
        ++hot_updates_;
      } else {
        hot_updates_ = 0;
      }
      for (const Constraint& c : rows) {
        if (is_active_[static_cast<std::size_t>(c.row)]) continue;
        set_row(p, c, np_);
        d_.noalias() = J_.transpose() * np_;
        const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
        // Skip a row dependent on those already in (its trailing part vanishes).
        if (d_.tail(n - q).norm() <= 1e-10 * std::max(1.0, np_.norm())) continue;
        add_to_factorisation(d_, n);
        active_.push_back(c);
        is_active_[static_cast<std::size_t>(c.row)] = 1;
      }
      hot_rows_ = active_;
      hot_J_ = J_;
      hot_R_ = R_;
      hot_id_ = cached_id_;
    }
    const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
    Eigen::VectorXd r(q);
    for (Eigen::Index j = 0; j < q; ++j) {
      const Constraint& c = active_[static_cast<std::size_t>(j)];
      const double b = side_bound(p, c.row, c.side);
      r(j) = b - c.side * row_dot(p, c.row, x_);
    }
    const auto Rq = R_.topLeftCorner(q, q).triangularView<Eigen::Upper>();
    const Eigen::VectorXd w = Rq.transpose().solve(r);  // R⁻ᵀ r
    const Eigen::VectorXd uq = Rq.solve(w);             // (RᵀR)⁻¹ r
    if (!uq.allFinite()) {
      // Not solvable: back to the unconstrained start.
      J_ = J0_;
      R_.setZero();
      for (const Constraint& c : active_) is_active_[static_cast<std::size_t>(c.row)] = 0;
      active_.clear();
      return false;
    }
    x_.noalias() += J_.leftCols(q) * w;  // J₁ R u = J₁ R⁻ᵀ r
    for (auto& c : active_) is_active_[static_cast<std::size_t>(c.row)] = 1;
    u_.assign(uq.data(), uq.data() + q);
    return true;
  }

  void run(const QpProblem& p, const QpSettings& st, const ActiveSet* warm, QpResult& res) {
    const Eigen::Index n = p.g.size(), m = p.num_rows();
    J_ = J0_;
    R_.setZero(n, n);
    x_ = -llt_.solve(p.g);
    d_.resize(n);
    z_.resize(n);
    np_.resize(n);
    ax_.resize(m);
    active_.clear();
    u_.clear();
    is_active_.assign(static_cast<std::size_t>(m), 0);
    auto rhs = [&](const Constraint& c) { return side_bound(p, c.row, c.side); };
    auto tolerance = [&](int row, double b) { return row_tolerance(st, row, b); };
    const bool hot = warm && hot_start(p, *warm);
    // Removes active constraint k and its multiplier.
    auto drop = [&](std::size_t k) {
      remove_from_factorisation(k);
      u_.erase(u_.begin() + static_cast<std::ptrdiff_t>(k));
    };
    // Iterative refinement of the active set's KKT point. Rows whose slacks cost eta per unit
    // have multipliers of eta's size (1e6 in the MPC), and the stationarity H x + g − N u = 0
    // cancels terms that large: after many updates of J and R its residual z is near 1e-8 of
    // that scale, 1e-2 in the moves' rows, where H is only 2(SᵀQS + R), so moves 1e-3 pu off.
    // One Newton step on the linear KKT system of the active set with the same factorisation
    // (HΔx − NΔu = −z, NᵀΔx = r_A with r_A = b − Nᵀx on the active rows):
    //   Δu = R⁻¹(R⁻ᵀ r_A + J₁ᵀ z),  Δx = J₁ R⁻ᵀ r_A − J₂ J₂ᵀ z.
    // A multiplier it turns negative marks a row that is not active at the accurate point: the
    // most negative is dropped and the step taken again on the smaller set. Returns whether x
    // moved (the caller then scans the rows again, adding any the accurate point violates).
    Eigen::VectorXd rz(n), rzn(n), rxn;
    const double g_scale = std::max(1.0, n > 0 ? p.g.cwiseAbs().maxCoeff() : 0.0);
    std::vector<double> run_u;
    auto kkt_residual = [&](const Eigen::VectorXd& x, const std::vector<double>& u, Eigen::VectorXd& z) {
      z.noalias() = p.H * x;
      z += p.g;
      for (std::size_t k = 0; k < active_.size(); ++k)
        add_row(p, active_[k].row, -(active_[k].side * u[k]), z);
      return n > 0 ? z.cwiseAbs().maxCoeff() : 0.0;
    };
    auto refine = [&](auto&& drop_row) {
      bool moved = false, dropped = false;
      double norm = kkt_residual(x_, u_, rz);
      // Already at round-off of the QP's scale with dual feasible multipliers: nothing to
      // refine (and no scan to repeat).
      if (norm <= 1e-13 * g_scale &&
          std::all_of(u_.begin(), u_.end(), [](double u) { return u >= 0.0; }))
        return false;
      while (true) {
        const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
        Eigen::VectorXd w(q), v(q);
        for (Eigen::Index k = 0; k < q; ++k) {
          const Constraint& c = active_[static_cast<std::size_t>(k)];
          w(k) = rhs(c) - c.side * row_dot(p, c.row, x_);
        }
        if (q > 0) {
          const auto Rq = R_.topLeftCorner(q, q).triangularView<Eigen::Upper>();
          Rq.transpose().solveInPlace(w);  // R⁻ᵀ r_A
          v.noalias() = J_.leftCols(q).transpose() * rz;
          v += w;
          Rq.solveInPlace(v);  // Δu
        }
        const Eigen::VectorXd t = J_.rightCols(n - q).transpose() * rz;
        rxn = x_;
        rxn.noalias() -= J_.rightCols(n - q) * t;
        if (q > 0) rxn.noalias() += J_.leftCols(q) * w;
        if (!rxn.allFinite() || !v.allFinite()) return moved;
        run_u = u_;
        Eigen::Index most = -1;
        for (Eigen::Index k = 0; k < q; ++k) {
          run_u[static_cast<std::size_t>(k)] += v(k);
          if (run_u[static_cast<std::size_t>(k)] < 0.0 &&
              (most < 0 || run_u[static_cast<std::size_t>(k)] < run_u[static_cast<std::size_t>(most)]))
            most = k;
        }
        if (most >= 0) {
          x_ = rxn;
          u_ = run_u;
          drop_row(static_cast<std::size_t>(most));
          norm = kkt_residual(x_, u_, rz);
          moved = dropped = true;
          continue;
        }
        const double norm_new = kkt_residual(rxn, run_u, rzn);
        if (!dropped && !(norm_new < norm)) return moved;
        x_ = rxn;
        u_ = run_u;
        return true;
      }
    };
    auto fail = [&](QpStatus status, std::string message, int iterations) {
      res.status = status;
      res.message = std::move(message);
      res.x = x_;
      res.iterations = iterations;
      res.y = Eigen::VectorXd::Zero(m);
    };

    int iterations = 0;
    int refinements = 3;  // refinement rounds (each followed by a scan of the rows)
    // A hot start with negative multipliers: drop them (most negative first, the optimum of the
    // smaller set recomputed each time) until the start is dual feasible.
    if (hot && std::any_of(u_.begin(), u_.end(), [](double u) { return u < 0.0; })) refine(drop);
    double primal = 0.0;  // the final scan's largest violation
    while (true) {
      // Step 1: the most violated constraint.
      if (m > 0 && p.has_shared_rows()) {
        multiply_rows(p, x_, ax_, bx_);
      } else if (m > 0) {
        ax_.noalias() = p.A.leftCols(dense_cols_) * x_.head(dense_cols_);
        for (const SparseEntry& e : sparse_) ax_(e.row) += e.value * x_(e.col);
      }
      Constraint pick{-1, 0};
      double worst = 0.0;
      primal = 0.0;
      for (Eigen::Index i = 0; i < m; ++i) {
        const double lo = p.lower(i), hi = p.upper(i), a = ax_(i);
        primal = std::max({primal, lo - a, a - hi});
        if (is_active_[static_cast<std::size_t>(i)]) continue;
        for (int side = 1; side >= -1; side -= 2) {
          const double b = side > 0 ? lo : -hi;
          if (!std::isfinite(b)) continue;
          const double slack = side * a - b;
          if (slack >= -tolerance(static_cast<int>(i), b)) continue;
          const double scaled = slack / std::max(1.0, row_norms_(i));
          if (scaled < worst) {
            worst = scaled;
            pick = {static_cast<int>(i), side};
          }
        }
      }
      if (pick.row < 0) {  // primal feasible: optimal, once refined
        if (refinements-- > 0 && refine(drop)) continue;
        break;
      }
      set_row(p, pick, np_);
      const double b_pick = rhs(pick);
      double u_new = 0.0;
      // Step 2: steps towards satisfying the picked constraint.
      while (true) {
        if (++iterations > st.max_iterations) {
          fail(QpStatus::kMaxIterations, "iteration limit reached", iterations - 1);
          return;
        }
        const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
        d_.noalias() = J_.transpose() * np_;
        z_.noalias() = J_.rightCols(n - q) * d_.tail(n - q);
        double t1 = kInf;
        std::size_t k_block = 0;
        if (q > 0) {
          r_ = R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d_.head(q));
          for (Eigen::Index j = 0; j < q; ++j) {
            if (r_(j) > 1e-14 && u_[static_cast<std::size_t>(j)] / r_(j) < t1) {
              t1 = u_[static_cast<std::size_t>(j)] / r_(j);
              k_block = static_cast<std::size_t>(j);
            }
          }
        }
        const double zn = z_.dot(np_);
        const double t2 =
            zn > 1e-14 * std::max(1.0, np_.squaredNorm()) ? -(np_.dot(x_) - b_pick) / zn : kInf;
        const double t = std::min(t1, t2);
        if (!std::isfinite(t)) {
          fail(QpStatus::kInfeasible,
               "the constraints are infeasible (row " + std::to_string(pick.row) +
                   " cannot be satisfied together with the active set)",
               iterations);
          return;
        }
        if (t2 < kInf) x_ += t * z_;
        for (Eigen::Index j = 0; j < q; ++j) u_[static_cast<std::size_t>(j)] -= t * r_(j);
        u_new += t;
        if (t2 <= t1) {
          add_to_factorisation(d_, n);
          active_.push_back(pick);
          u_.push_back(u_new);
          is_active_[static_cast<std::size_t>(pick.row)] = 1;
          break;
        }
        // A partial step: drop the blocking constraint and try again.
        drop(k_block);
      }
    }
    report_solved(p, iterations, res);
    // Residuals: primal from the final scan; dual ||H x + g − Aᵀ y||∞ over the active rows.
    res.primal_residual = std::max(0.0, primal);
    res.dual_residual = kkt_residual(x_, u_, z_);
    residuals_known_ = true;
  }

  // The primal active-set method (Nocedal and Wright, Numerical Optimization, 2nd ed., alg. 16.3)
  // from a point x0 feasible to the tolerance, on the same factorisation as the dual method:
  // with Jᵀ N_W = [R; 0] for the working set W, the step to the minimiser on W's rows is
  // p = −J₂ J₂ᵀ ∇f (J₂ᵀ H J₂ = I), and at that minimiser ∇f = N_W u with u = R⁻¹ J₁ᵀ ∇f. The
  // working set starts with the rows at their bounds at x0 (the warm set's first), a step
  // blocked by a row adds it (Harris's two-pass ratio test: the rows may cross their bounds by
  // the tolerance, and of those that would, the one the step meets most steeply is taken), and
  // at a minimiser the most negative multiplier is dropped. From a start near the answer
  // (the distributed MPC's iterate) it needs about as many iterations as the active set
  // changes by; the dual method from the unconstrained minimiser may add and drop the same
  // bound many times (the local QPs' slew rows: docs/controller.md). Returns the iterations
  // (res solved) or −(iterations + 1) when x0 is not feasible, the limit is reached, a step
  // fails or the end point misses a row by more than the tolerance (res untouched: the caller
  // falls back on the dual method).
  int primal(const QpProblem& p, const QpSettings& st, const Eigen::VectorXd& x0,
             const ActiveSet* warm, QpResult& res) {
    const Eigen::Index n = p.g.size(), m = p.num_rows();
    if (x0.size() != n || !x0.allFinite()) return -1;
    auto tolerance = [&](Eigen::Index row, double b) { return row_tolerance(st, row, b); };
    // Whether x_ meets every row to the tolerance (the products afresh into ax_).
    auto meets_every_row = [&] {
      multiply_rows(p, x_, ax_, bx_);
      for (Eigen::Index i = 0; i < m; ++i)
        if (ax_(i) < p.lower(i) - tolerance(i, p.lower(i)) || ax_(i) > p.upper(i) + tolerance(i, p.upper(i)))
          return false;
      return true;
    };
    x_ = x0;
    if (!meets_every_row()) return -1;
    J_ = J0_;
    R_.setZero(n, n);
    d_.resize(n);
    z_.resize(n);
    np_.resize(n);
    active_.clear();
    u_.clear();
    is_active_.assign(static_cast<std::size_t>(m), 0);
    // Adds c to the working set unless its row is (numerically) dependent on those in it.
    auto try_add = [&](const Constraint& c) {
      if (is_active_[static_cast<std::size_t>(c.row)] || static_cast<Eigen::Index>(active_.size()) >= n)
        return false;
      set_row(p, c, np_);
      d_.noalias() = J_.transpose() * np_;
      const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
      if (d_.tail(n - q).norm() <= 1e-10 * std::max(1.0, np_.norm())) return false;
      add_to_factorisation(d_, n);
      active_.push_back(c);
      is_active_[static_cast<std::size_t>(c.row)] = 1;
      return true;
    };
    auto at_bound = [&](Eigen::Index i, int side) {
      const double b = side_bound(p, i, side);
      return std::isfinite(b) && side * ax_(i) - b <= tolerance(i, b);
    };
    if (warm)
      for (std::size_t k = 0; k < warm->rows.size() && k < warm->sides.size(); ++k) {
        const int row = warm->rows[k], side = warm->sides[k] >= 0 ? 1 : -1;
        if (row >= 0 && row < m && at_bound(row, side)) try_add({row, side});
      }
    for (Eigen::Index i = 0; i < m; ++i)
      for (int side = 1; side >= -1; side -= 2)
        if (!is_active_[static_cast<std::size_t>(i)] && at_bound(i, side))
          try_add({static_cast<int>(i), side});
    Eigen::VectorXd grad(n), step(n), ap(m);
    const double g_scale = std::max(1.0, n > 0 ? p.g.cwiseAbs().maxCoeff() : 0.0);
    bool at_minimiser = false;
    int iterations = 0;
    while (true) {
      if (iterations >= st.max_iterations) return -(iterations + 1);
      const Eigen::Index q = static_cast<Eigen::Index>(active_.size());
      grad.noalias() = p.H * x_;
      grad += p.g;
      if (!at_minimiser && q < n) {
        d_.tail(n - q).noalias() = J_.rightCols(n - q).transpose() * grad;
        step.noalias() = -(J_.rightCols(n - q) * d_.tail(n - q));
        at_minimiser = !(step.cwiseAbs().maxCoeff() > 1e-15 * std::max(1.0, x_.cwiseAbs().maxCoeff()));
      } else {
        at_minimiser = true;
      }
      if (at_minimiser) {
        // The multipliers; the most negative (beyond round-off of the gradient's scale) goes.
        Eigen::VectorXd u = J_.leftCols(q).transpose() * grad;
        if (q > 0) R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solveInPlace(u);
        if (!u.allFinite()) return -(iterations + 1);
        Eigen::Index most = -1;
        for (Eigen::Index k = 0; k < q; ++k)
          if (u(k) < -1e-12 * g_scale && (most < 0 || u(k) < u(most))) most = k;
        if (most < 0) {
          u_.assign(u.data(), u.data() + q);
          break;
        }
        ++iterations;
        remove_from_factorisation(static_cast<std::size_t>(most));
        at_minimiser = false;
        continue;
      }
      ++iterations;
      multiply_rows(p, step, ap, bx_);
      // A row the step leaves unchanged to round-off of its norm times the step's does not
      // block (a row dependent on the working set's would otherwise block at once and be
      // refused).
      const double step_norm = step.cwiseAbs().maxCoeff();
      auto falls = [&](Eigen::Index i, double rate) {
        return rate < -1e-13 * std::max(1.0, row_norms_(i)) * step_norm;
      };
      // fn(row, side, b, slack, rate) for each side of each row outside the working set that the
      // step moves towards its bound.
      auto for_each_falling = [&](auto&& fn) {
        for (Eigen::Index i = 0; i < m; ++i) {
          if (is_active_[static_cast<std::size_t>(i)]) continue;
          for (int side = 1; side >= -1; side -= 2) {
            const double b = side_bound(p, i, side);
            const double rate = side * ap(i);
            if (std::isfinite(b) && falls(i, rate)) fn(i, side, b, side * ax_(i) - b, rate);
          }
        }
      };
      // Pass 1: the longest step that keeps every row within its tolerance (not negative: a
      // row already past it by rounding blocks at once).
      double reach = 1.0;
      for_each_falling([&](Eigen::Index i, int, double b, double slack, double rate) {
        reach = std::min(reach, (slack + tolerance(i, b)) / -rate);
      });
      reach = std::max(reach, 0.0);
      // Pass 2: of the rows that step would reach their bounds, the steepest (per unit norm).
      Constraint block{-1, 0};
      double alpha = 1.0, steepest = 0.0;
      for_each_falling([&](Eigen::Index i, int side, double, double slack, double rate) {
        const double to_bound = std::max(0.0, slack) / -rate;
        const double slope = -rate / std::max(1.0, row_norms_(i));
        if (to_bound <= reach && slope > steepest) {
          steepest = slope;
          block = {static_cast<int>(i), side};
          alpha = to_bound;
        }
      });
      if (block.row < 0) alpha = reach;
      x_ += alpha * step;
      ax_ += alpha * ap;
      if (block.row < 0) {
        at_minimiser = alpha == 1.0;
        continue;
      }
      if (!try_add(block)) return -(iterations + 1);
    }
    // Every row to the tolerance at the end (the products afresh, not the running ones).
    if (!x_.allFinite() || !meets_every_row()) return -(iterations + 1);
    report_solved(p, iterations, res);  // the residuals: finish() computes both
    return iterations;
  }

  // The bound b of one side of row i as a constraint side·aᵀx >= b (±inf when absent).
  static double side_bound(const QpProblem& p, Eigen::Index i, int side) {
    return side > 0 ? p.lower(i) : -p.upper(i);
  }

  // A row's allowed violation: the tolerance relative to max(1, ‖row‖, |b|).
  double row_tolerance(const QpSettings& st, Eigen::Index row, double b) const {
    return st.feasibility_tolerance * std::max({1.0, row_norms_(row), std::abs(b)});
  }

  // res: solved at x_ with the active set's multipliers u_, and the objective.
  void report_solved(const QpProblem& p, int iterations, QpResult& res) const {
    res.status = QpStatus::kSolved;
    res.x = x_;
    res.iterations = iterations;
    res.y = Eigen::VectorXd::Zero(p.num_rows());
    res.active = ActiveSet{};
    for (std::size_t k = 0; k < active_.size(); ++k) {
      res.y(active_[k].row) += active_[k].side * u_[k];
      res.active.rows.push_back(active_[k].row);
      res.active.sides.push_back(active_[k].side);
    }
    res.objective = 0.5 * x_.dot(p.H * x_) + p.g.dot(x_);
  }

  // n = side × (constraint's row of A).
  static void set_row(const QpProblem& p, const Constraint& c, Eigen::VectorXd& n) {
    if (!p.has_shared_rows()) {
      n = static_cast<double>(c.side) * p.A.row(c.row).transpose();
      return;
    }
    n.setZero(p.g.size());
    add_row(p, c.row, static_cast<double>(c.side), n);
  }

  // Factorisation cache (valid while cached_id_ matches a problem's structure_id).
  std::uint64_t cached_id_ = 0;
  Eigen::Index cached_n_ = -1, cached_m_ = -1;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::MatrixXd J0_;
  Eigen::VectorXd row_norms_;
  struct SparseEntry {
    Eigen::Index row, col;
    double value;
  };
  Eigen::Index dense_cols_ = 0;       ///< A's leading columns used dense in the scan
  std::vector<SparseEntry> sparse_;  ///< the non-zeros of the trailing ones
  // Workspace (reused between solves: no allocation once sized).
  Eigen::MatrixXd J_, R_;
  Eigen::VectorXd x_, d_, z_, np_, r_, ax_, bx_;
  std::vector<Constraint> active_;
  bool residuals_known_ = false;
  // The last hot start's active set and factorisation (reused when the set repeats).
  std::vector<Constraint> hot_rows_;
  Eigen::MatrixXd hot_J_, hot_R_;
  std::uint64_t hot_id_ = 0;
  // Hot starts updated from the last one's factorisation since it was built from J0 (every
  // kHotRefresh-th is built afresh, so that rounding in J and R does not accumulate).
  static constexpr int kHotRefresh = 20;
  int hot_updates_ = 0;
  std::vector<double> u_;
  std::vector<char> is_active_;
};

}  // namespace

std::unique_ptr<QpSolver> make_goldfarb_idnani_solver() {
  return std::make_unique<GoldfarbIdnani>();
}

}  // namespace ffr::qp
