#pragma once
/// @file distributed_qp.hpp
/// The distributed MPC (docs/controller.md, "Distributed MPC"): the MPC problem of
/// condensed_qp.hpp split by region, each region owning its own moves Δu_i,0..Ω−1, and solved by
/// cooperative Jacobi iterations (Venkat, Hiskens, Rawlings and Wright 2008; Doan, Keviczky,
/// Necoara, Diehl and De Schutter 2009): every region minimises the WHOLE grid's objective over
/// its own moves (and the slacks of the rows its moves reach), the others' moves held at the
/// current iterate; the iterate then moves by a convex combination of the regions' answers.
///
/// What is frozen per region i (a RegionBlock, linear in N): the regions 𝒩(i) and tie-lines
/// 𝓛(i) its moves reach over the horizon, and their step responses to a unit step of u_i (the
/// prediction model's, by superposition: the response at step k to a move at step t is the step
/// response at k − t). Responses below coupling_tolerance × the region's own are dropped: the
/// distributed problem is the centralised one with those couplings set to zero (with a tolerance
/// of 0 it is exactly the centralised problem).
///
/// Why the iterates stay feasible and the objective never rises: the blocks are coloured so that
/// two blocks of one colour share no row and no variable; the simultaneous update of one colour
/// is then feasible and lowers the objective by the sum of its blocks' decreases (no cross
/// terms), and the step x + (1/χ) Σ_i (x_i − x) (χ colours) is the average of the χ colour
/// updates: a convex combination of feasible points of a convex set, whose objective is at most
/// the average of theirs (convexity).
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <string>
#include <vector>

#include "mpc/mpc_settings.hpp"
#include "mpc/prediction_model.hpp"
#include "qp/qp.hpp"

namespace ffr::mpc {

/// What region i's moves reach, and how (unit step of u_i at step 0; columns n = 0..Ω), and
/// whose moves region i's local QP optimises (its own and its tie-line neighbours' within
/// coordination.neighbourhood_hops).
struct RegionBlock {
  int region = 0;
  std::vector<int> movers;   ///< 𝒱(i), region i first
  std::vector<int> regions;  ///< 𝒩(i), region i first
  std::vector<int> lines;    ///< 𝓛(i)
  Eigen::MatrixXd f;         ///< |𝒩| x (Ω + 1): Δf_j (pu) at step n
  Eigen::MatrixXd nu;        ///< |𝒩| x (Ω + 1): the primary output ν_j (pu of IBR rating)
  Eigen::MatrixXd tie;       ///< |𝓛| x (Ω + 1): tie flow (pu of S_base)
};

struct DistributedQp {
  int num_regions = 0, num_lines = 0, horizon_steps = 0;
  std::vector<RegionBlock> blocks;
  std::vector<int> colour;  ///< per region; two regions of one colour share no row, no slack
  int num_colours = 0;
  /// Entries of the blocks' responses (the artifact's size grows with it).
  long long num_response_entries() const;
};

/// Builds the blocks from the prediction model: step responses by the recursion
/// σ(n + 1) = Φ σ(n) + Γ_u (all regions at once), the reach by coupling_tolerance, the colours
/// greedily in region order.
/// `ties`: each tie-line's two end regions (the neighbourhoods' graph).
DistributedQp make_distributed_qp(const PredictionModel& model, const MpcSettings& settings,
                                  const std::vector<std::pair<int, int>>& ties);

/// Throws InputError (naming `where` and the block) if the blocks do not fit N regions, L lines
/// and the horizon, or two regions of one colour share a region or a line.
void check_distributed_qp(const DistributedQp& d, int num_regions, int num_lines, int horizon,
                          const std::string& where);

/// One SCADA instant's answer of the distributed MPC.
struct DistributedResult {
  qp::QpStatus status = qp::QpStatus::kSolved;
  std::string message;
  Eigen::MatrixXd moves;  ///< N x Ω: Δu_i,k
  Eigen::VectorXd slacks;  ///< ε_f (N), ε_r (N), ε_t (L), ε_u (N), as the centralised QP's
  double objective = 0.0;  ///< the centralised QP's objective ½vᵀHv + (Gp + c)ᵀv at the iterate
  int coordination_iterations = 0;
  int qp_iterations_max = 0;       ///< the most iterations of one local QP solve
  int qp_iterations_total = 0;
  /// The local QP solves of this instant, and those the primal method finished (the dual
  /// method from the warm set had not ended in its first iterations: solve_local).
  int local_solves = 0, local_primal_finishes = 0;
  double area_solve_time_max_s = 0.0;  ///< a region's local solves summed over the iterations
  double wall_time_s = 0.0;
  bool start_feasible = true;  ///< the first iterate met the hard rows
  double primal_residual = 0.0;  ///< the largest headroom violation (0 when met), pu
  double dual_residual = 0.0;    ///< the largest of the last iteration's local dual residuals
  std::vector<double> objective_by_iteration;  ///< J at iterates 0..coordination_iterations
  /// The coordinator's polish (coordination.polish): tried when the iterations stopped before
  /// their cap; `polished` when its answer met the KKT conditions and was kept.
  bool polish_tried = false, polished = false;
  int polish_rounds = 0;
  std::string polish_note;  ///< why a tried polish was not kept
};

/// The runtime: each region's local QP (matrices frozen at construction), a solver per region
/// (its factorisation kept: only the bounds and the linear term change), the iterate of the
/// last instant for the next instant's warm start.
class DistributedSolver {
 public:
  /// @param threads  worker threads for the regions' solves (0: the machine's cores)
  DistributedSolver(const DistributedQp& d, const PredictionModel& model,
                    const MpcSettings& settings, const std::vector<double>& ibr_share, double f0_hz,
                    const qp::QpSettings& qp_settings, int threads = 0);
  ~DistributedSolver();
  DistributedSolver(const DistributedSolver&) = delete;
  DistributedSolver& operator=(const DistributedSolver&) = delete;
  /// Solves for p = [ξ_0; ΔP̂; u_{−1}], starting from `start` (N x Ω moves; empty: the last
  /// answer shifted by `shift` steps, zero-padded, or zero moves if that breaks a hard row).
  /// `max_iterations` < 1: the settings' coordination.max_iterations.
  DistributedResult solve(const Eigen::VectorXd& p, int shift, int max_iterations = 0,
                          const Eigen::MatrixXd* start = nullptr);
  /// The centralised objective of `moves` (N x Ω) at p, the slacks the smallest they meet.
  double objective(const Eigen::VectorXd& p, const Eigen::MatrixXd& moves);
  /// Forgets the last answer (the next solve starts from zero moves).
  void reset();

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace ffr::mpc
