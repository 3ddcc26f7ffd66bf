#pragma once
/// @file qp.hpp
/// Dense convex QPs and one interface for their solvers (one file per backend):
///
///   minimise ½ xᵀ H x + gᵀ x   subject to   lower <= A x <= upper
///
/// H symmetric positive definite for the active-set backend (the condensed MPC Hessian is;
/// Ipopt also takes a semidefinite H, as in the lifted MPC QP), bounds may be ±infinity, and a
/// row with lower = upper is an equality. Every solve returns its status, iterations, objective,
/// residuals and time; a failed or iteration-limited solve is reported, never silent.
#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace ffr::qp {

/// A's rows given by their distinct dense parts and a list of further entries, for problems
/// whose rows repeat one linear form (the distributed MPC's local QPs: the two sides of a soft
/// row differ only in their slack's sign, and a region's scheduled-band and headroom rows share
/// their moves' part). Row i of A is [base.row(base_of[i]), 0] (nothing when base_of[i] < 0)
/// plus the entries start[i] .. start[i+1]−1 of (col, value).
struct SharedRows {
  Eigen::MatrixXd base;       ///< b x k: the distinct parts, in A's leading k columns
  std::vector<int> base_of;   ///< m: the base row of each row of A, or −1
  std::vector<int> start;     ///< m + 1: where each row's entries begin in col and value
  std::vector<int> col;       ///< the entries' columns (any of A's n)
  std::vector<double> value;  ///< the entries' values
};

struct QpProblem {
  Eigen::MatrixXd H;      ///< n x n, symmetric (positive definite: see above)
  Eigen::VectorXd g;      ///< n
  Eigen::MatrixXd A;      ///< m x n (0 x 0 when `shared` holds the rows)
  /// The rows, instead of A, when base_of is not empty (the active-set backend only; the
  /// others refuse it). Stored so, a local QP of the distributed MPC takes a quarter of A's
  /// memory and its row scans a half of the time.
  SharedRows shared;
  Eigen::VectorXd lower;  ///< m, may be -inf
  Eigen::VectorXd upper;  ///< m, may be +inf
  bool has_shared_rows() const { return !shared.base_of.empty(); }
  Eigen::Index num_rows() const {
    return has_shared_rows() ? static_cast<Eigen::Index>(shared.base_of.size()) : A.rows();
  }
  /// Non-zero: the caller promises that H and A are the same as in every earlier solve with
  /// this id, so a solver may reuse its factorisation of H and its checks of H and A (the MPC
  /// runner's sequence of QPs changes only g, lower and upper). Zero: nothing is reused.
  std::uint64_t structure_id = 0;
  /// Throws InputError on size mismatches, non-finite data, lower > upper.
  void Validate() const;
  /// The vector part of Validate (sizes, g finite, bounds ordered).
  void ValidateVectors() const;
};

struct QpSettings {
  int max_iterations = 1000;
  double feasibility_tolerance = 1e-9;  ///< allowed violation, relative to ||row|| (1, |bound|)
};

/// An absent bound (lower or upper) in a QP: the problems below take bounds as +-kInf.
inline constexpr double kInf = std::numeric_limits<double>::infinity();

enum class QpStatus { kSolved, kInfeasible, kMaxIterations, kNumericalError };
std::string to_string(QpStatus status);

/// The rows active at the solution: +1 lower, -1 upper (for warm starts).
struct ActiveSet {
  std::vector<int> rows;
  std::vector<int> sides;
};

struct QpResult {
  QpStatus status = QpStatus::kNumericalError;
  Eigen::VectorXd x;
  Eigen::VectorXd y;  ///< multipliers per row: > 0 lower bound active, < 0 upper bound active
  double objective = 0.0;
  int iterations = 0;
  double primal_residual = 0.0;  ///< max violation of lower <= A x <= upper
  double dual_residual = 0.0;    ///< ||H x + g - Aᵀ y||_∞
  /// dual_residual / max(1, ||H x||∞, ||g||∞, ||Aᵀ y||∞): what the 1e-6 tolerance of
  /// check_solution applies to (set by it; 0 when not checked).
  double dual_residual_relative = 0.0;
  double solve_time_s = 0.0;
  ActiveSet active;
  std::string message;
  /// solve_from only: the primal method reached the answer, rather than falling back on the
  /// dual method from the warm set.
  bool finished_by_primal = false;
};

class QpSolver {
 public:
  virtual ~QpSolver() = default;
  virtual std::string name() const = 0;
  /// Solves; `warm` (may be null) lists rows expected active (tried first).
  virtual QpResult solve(const QpProblem& problem, const QpSettings& settings,
                         const ActiveSet* warm = nullptr) = 0;
  /// Solves from x0, a point meeting every row to the feasibility tolerance, and `warm` (may
  /// be null): the active-set backend runs its primal method from x0 (few iterations when x0
  /// is near the answer), and where x0 is not feasible or that method stops, its dual method
  /// from `warm` (the iterations of both counted). Other backends solve as solve() does.
  virtual QpResult solve_from(const QpProblem& problem, const QpSettings& settings,
                              const Eigen::VectorXd& x0, const ActiveSet* warm) {
    (void)x0;
    return solve(problem, settings, warm);
  }
};

/// The Goldfarb-Idnani dual active-set solver (qp/goldfarb_idnani.cpp): the fast backend, in
/// the runtime libraries.
std::unique_ptr<QpSolver> make_goldfarb_idnani_solver();

/// The backends a program can choose by name (a scenario's control.qp_backend). The runtime
/// libraries know "goldfarb-idnani"; a program that links another backend registers it at start
/// (ffr registers "ipopt" with register_ipopt_qp_solver, qp/ipopt_qp.hpp; ffr-run does not).
using SolverMaker = std::unique_ptr<QpSolver> (*)();
void register_solver(const std::string& name, SolverMaker make);
/// The backend `name`. Throws InputError naming it and the backends this program has if it is
/// not built in.
std::unique_ptr<QpSolver> make_solver(const std::string& name);

/// Row i of A (dense A or shared rows alike): its product with x, `out += a × row`, and A x.
double row_dot(const QpProblem& problem, Eigen::Index i, const Eigen::VectorXd& x);
void add_row(const QpProblem& problem, Eigen::Index i, double a, Eigen::VectorXd& out);
/// out = A x (`work`: scratch for the shared rows' distinct products).
void multiply_rows(const QpProblem& problem, const Eigen::VectorXd& x, Eigen::VectorXd& out,
                   Eigen::VectorXd& work);
/// ‖row i‖ for every row.
Eigen::VectorXd row_norms(const QpProblem& problem);

/// Residuals of (x, y) for the problem: primal (max violation) and dual (stationarity).
void qp_residuals(const QpProblem& problem, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                  double& primal, double& dual);

/// Holds a result the backend reports solved to the tolerances: the dual residual
/// ||H x + g − Aᵀ y||∞ to 1e-6 × max(1, ||H x||∞, ||g||∞, ||Aᵀ y||∞) and, when `check_primal`,
/// each row's violation to settings.feasibility_tolerance × max(1, ||row||, |bound|). A result
/// outside them becomes numerical_error, its message naming the residual, the tolerance and the
/// scale.
constexpr double kDualResidualTolerance = 1e-6;
void check_solution(const QpProblem& problem, const QpSettings& settings, QpResult& result,
                    bool check_primal);

}  // namespace ffr::qp
