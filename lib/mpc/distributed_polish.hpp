#pragma once
/// @file distributed_polish.hpp
/// The coordinator's polish of the distributed MPC (docs/controller.md, "Distributed MPC",
/// "The polish"): where the cooperative iterations stop at a point no single neighbourhood can
/// improve (coupled soft rows binding: their slacks are shared, and each local QP splits their
/// multipliers its own way), the optimum is the solution of the KKT system of the whole
/// problem's active set. Starting from the rows at their bounds at the iterations' answer,
/// the primal active-set method solves that system, steps towards its solution as far as
/// every row allows (a blocking row joins the working set) and, at the working set's optimum,
/// drops the row with the most negative multiplier, until none is negative: the KKT
/// conditions of a convex QP, hence its optimum.
///
/// The problem is the one the local QPs share (the blocks' superposed step responses), in the
/// variables z = [vec(D) (region-major: region i's moves at i Ω .. i Ω + Ω − 1); ε_f (N);
/// ε_r (N); ε_t (L); ε_u (N)]: ½ zᵀ P z + qᵀ z with P = 2 Σ_j q_j S_jᵀ S_j + 2 R ⊕ 2 w I
/// (constant: factorised once), every row e·z <= h. The trajectories are the free response
/// plus the sparse maps G_f, G_m, G_t (built from the blocks) times vec(D). P is held and
/// factorised dense (the reach makes it mostly full): the polish is for grids whose whole
/// problem has at most coordination.polish_max_variables variables.
#include <Eigen/Core>
#include <memory>
#include <string>

#include "mpc/distributed_qp.hpp"

namespace ffr::mpc {

/// A row is taken as active (at its bound) within this fraction of the bound; the polish runs
/// only where such a row couples regions (distributed_qp.cpp).
constexpr double kPolishActiveRelative = 1e-6;

struct PolishResult {
  bool solved = false;      ///< an answer meeting the KKT conditions was found
  int rounds = 0;           ///< KKT systems solved
  int active_rows = 0;      ///< rows in the last active set
  std::string why;          ///< when not solved: what stopped it
  Eigen::MatrixXd moves;    ///< N x Ω (when solved)
};

class ActiveSetPolish {
 public:
  /// @param sched_bound  per region, the scheduled band in pu of IBR rating
  /// @param feasibility  rows are met to this (the QP settings' tolerance × 10, as the runtime)
  ActiveSetPolish(const DistributedQp& d, const MpcSettings& s, const Eigen::VectorXd& sched_bound,
                  double f0_hz, double feasibility);
  ~ActiveSetPolish();
  ActiveSetPolish(const ActiveSetPolish&) = delete;
  ActiveSetPolish& operator=(const ActiveSetPolish&) = delete;
  /// The optimum near `moves` (N x Ω) and their smallest slacks (ε_f, ε_r, ε_t, ε_u), given
  /// the free response: F (N x Ω+1, pu), M (N x Ω), T (L x Ω+1).
  PolishResult polish(const Eigen::MatrixXd& free_f, const Eigen::MatrixXd& free_m,
                      const Eigen::MatrixXd& free_t, const Eigen::MatrixXd& moves,
                      const Eigen::VectorXd& slacks, int max_rounds);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ffr::mpc
