#pragma once
/// @file condensed_qp.hpp
/// The MPC problem of paper eqs. (32)-(42), condensed into a dense
/// parametric QP in the moves and slacks:
///
///   v = [Δu_0 .. Δu_{Ω-1} (N Ω); ε_f (N); ε_r (N); ε_t (L); ε_u (N)],   p = [ξ_0; ΔP̂; u_{-1}]
///   minimise ½ vᵀ H v + (G p + c)ᵀ v   s.t.   lower − E p <= A v <= upper − E p
///
/// Indices (the paper's index sets disagree; these are ffr's): moves Δu_0..Δu_{Ω-1} with
/// u_k = u_{-1} + Σ_{j<=k} Δu_j applied on [k Δt, (k+1) Δt); predicted states ξ_1..ξ_Ω. Cost
/// Σ_{k=1}^{Ω} ||Δf_k||²_Q (pu) + Σ_{k=0}^{Ω-1} ||Δu_k||²_R + ηᵀ ε + ρ ||ε||² (ρ small: keeps H
/// positive definite in the slack directions). Constraints: frequency band |f0 Δf_k| <= band + ε_f
/// (k = 1..Ω), averaged RoCoF |f0 (Δf_{k+n_r} − Δf_k) / (n_r Δt)| <= M + ε_r (k = 0..Ω−n_r),
/// tie flows |P_l,k| <= limit + ε_t (k = 1..Ω), scheduled power |μ_k| <= band_u / λ + ε_u
/// (k = 0..Ω−1): soft; slew |Δu_k| <= slew and headroom −P* <= μ_k <= 1 − P* (k = 0..Ω−1): hard;
/// ε >= 0. μ_k = u_k + ν_k is the total IBR injection, ν_k the predicted primary output.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "mpc/mpc_settings.hpp"
#include "qp/qp.hpp"

namespace ffr::mpc {

struct CondensedQp {
  int num_moves = 0, num_slacks = 0;
  Eigen::MatrixXd H;             ///< n_v x n_v
  Eigen::MatrixXd G;             ///< n_v x n_p
  Eigen::VectorXd c;             ///< n_v
  Eigen::MatrixXd A;             ///< m x n_v
  Eigen::MatrixXd E;             ///< m x n_p
  Eigen::VectorXd lower, upper;  ///< m (±inf where one-sided)
  std::vector<std::string>
      row_kind;  ///< per row: frequency, rocof, tie, scheduled, slew, headroom, slack
  /// Prediction maps: ξ_k = Sx[k] v + Px[k] p, k = 0..Ω (for tests and the runner's logs).
  std::vector<Eigen::MatrixXd> Sx, Px;
  int num_variables() const { return static_cast<int>(H.rows()); }
  int num_constraints() const { return static_cast<int>(A.rows()); }
  int num_parameters() const { return static_cast<int>(G.cols()); }
  /// Identifies H and A (a hash of their bytes) for the solvers' factorisation cache.
  std::uint64_t structure_id = 0;
  /// The QP for parameter p.
  qp::QpProblem instantiate(const Eigen::VectorXd& p) const;
  /// Re-targets an instantiated QP to parameter p: only g, lower and upper change.
  void update(const Eigen::VectorXd& p, qp::QpProblem& problem) const;
  /// The rows ε >= 0 as an active set: the warm start of a first solve (a slack is zero
  /// unless a soft constraint is violated, so these rows are active at most optima).
  qp::ActiveSet slack_bounds() const;
  /// Sets structure_id from H and A (condense and the controller loader call it).
  void compute_structure_id();
};

/// The condensed QP's size for N regions and L tie-lines: variables N Ω + 3N + L, rows.
struct QpSize {
  long long variables = 0, constraints = 0;
  double dense_bytes() const { return 8.0 * static_cast<double>(variables) * static_cast<double>(constraints); }
};
QpSize condensed_size(const MpcSettings& settings, int num_regions, int num_tie_lines);

/// The largest constraint matrix condense() builds (8 bytes per entry): 2.5e7 entries, 200 MB.
inline constexpr double kMaxDenseQpEntries = 2.5e7;

}  // namespace ffr::mpc
