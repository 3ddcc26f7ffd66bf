#pragma once
/// @file terminal.hpp
/// The terminal ingredients of the MPC problem (`"terminal": "lqr"`, docs/controller.md
/// "Terminal cost and set"): the LQR cost-to-go of the prediction model with the MPC's stage
/// weights as the terminal cost, and a terminal set in which the LQR law keeps the hard limits
/// (slew, headroom) for ever, both on the last predicted state.
///
/// The LQR is on the augmented state z = [ξ; u_{−1}] with the move Δu as its input (the QP's
/// decision variables), so that the stage cost ||Δf||²_Q + ||Δu||²_R is an LQR cost:
///
///   z⁺ = Ã z + B̃ Δu + G̃ ΔP,   Ã = [[Φ, Γ_u], [0, I]],  B̃ = [Γ_u; I],  G̃ = [Γ_d; 0],
///   ℓ(z, Δu) = ||Q^½ C̃ z||² + ||Δu||²_R,  C̃ = [C_f, 0].
///
/// Ã has equilibria the cost does not see (Ã v = v, C̃ v = 0): the tie-line loop's circulation
/// and the redistributions of the setpoints among the regions that change only tie flows. They
/// make the DARE on z unsolvable (undetectable modes on the unit circle); they do not change
/// the cost, so the DARE is solved on the quotient by them, z₁ = V₁ᵀ z (V₂ spans them, V₁ its
/// orthogonal complement), whose dynamics do not depend on V₂ᵀ z. A constant disturbance moves
/// the equilibrium: the cost-to-go is (z₁ − M ΔP)ᵀ P (z₁ − M ΔP), M ΔP the steady state with
/// Δf = 0.
#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "mpc/condensed_qp.hpp"
#include "mpc/mpc_settings.hpp"
#include "mpc/prediction_model.hpp"

namespace ffr::mpc {

struct TerminalDesign {
  int num_augmented = 0;       ///< n_ξ + N
  Eigen::MatrixXd V1, V2;      ///< orthonormal: the quotient's basis, the unseen equilibria
  Eigen::MatrixXd A1, B1, Q1;  ///< the quotient: z₁⁺ = A1 z₁ + B1 Δu (+ V1ᵀ G̃ ΔP), cost Q1
  Eigen::MatrixXd A21, B2;     ///< V2ᵀ Ã V1, V2ᵀ B̃: how the quotient drives the unseen part
  Eigen::MatrixXd P, K;  ///< the DARE's solution and the LQR gain: Δu = −K e, e = z₁ − M ΔP
  Eigen::MatrixXd M;     ///< n₁ x N: the steady state with Δf = 0, z₁ = M ΔP
  Eigen::MatrixXd H_mu;  ///< [C_ν, I]: μ_k = H_mu z_k + Δu_k
  /// μ_∞, the headroom use the LQR law converges to, is a linear function of (z, e, ΔP):
  /// μ_∞ = H_mu (V1 M ΔP + V2 (V2ᵀ z + W e)); the deviation μ_k − μ_∞ = R_mu e_k.
  Eigen::MatrixXd W, R_mu;
  double dare_relative_residual = 0.0, dare_rcond = 0.0;
  double target_relative_residual = 0.0;    ///< of the steady-state equations for M
  double unseen_sigma_max = 0.0;            ///< largest singular value taken as zero
  double seen_sigma_min = 0.0;              ///< smallest one kept (the gap's other side)
  double unseen_invariance_residual = 0.0;  ///< ||Ã V2 − V2||
  double spectral_radius = 0.0;             ///< of A1 − B1 K
  /// The set {e : eᵀ P e <= alpha} ∩ {lo + beta <= μ_∞ <= hi − beta}: alpha the largest level
  /// at which |K e| <= slew (alpha_slew) and the headroom margin beta stays within a quarter
  /// of the headroom on the nearer side of μ = 0, min(P*, 1 − P*) / 4 (alpha_headroom).
  double alpha = 0.0, alpha_slew = 0.0, alpha_headroom = 0.0;
  Eigen::VectorXd beta;  ///< N: sup over the ellipsoid of |μ_k − μ_∞|, per region
  /// The polytope the QP gets, inside the ellipsoid: |T e|_∞ <= box_bound with T = Λ^½ Uᵀ
  /// (P = U Λ Uᵀ), the box inscribed in the ball ||T e|| <= √alpha; soft, by one slack ε_T
  /// weighted as the frequency band (eta_frequency), the μ_∞ rows hard.
  Eigen::MatrixXd T;
  double box_bound = 0.0;
  int num_terminal_rows = 0;  ///< rows added to the QP (2 per box row, N on μ_∞, ε_T >= 0)
  std::string p_hash;         ///< SHA-256 of P's bytes
};

/// Designs the terminal cost and set for the prediction model `model` with the weights and hard
/// limits of `settings`. Throws InputError (exit 2: the design's inputs admit no terminal
/// ingredients) naming the mode if the DARE has no stabilising solution (a mode the stage cost sees that no move reaches, or an undamped mode the cost
/// does not see besides the equilibria above), or if there is no steady state with Δf = 0.
TerminalDesign design_terminal(const PredictionModel& model, const MpcSettings& settings);

/// Adds the terminal cost (the stage cost at Ω replaced by the cost-to-go), the terminal slack
/// ε_T (the last variable, the last slack) and the terminal set's rows (kinds "terminal",
/// "terminal_headroom", and "slack" for ε_T >= 0) to the condensed QP built by condense() from
/// the same model and settings.
void add_terminal(const TerminalDesign& terminal, const PredictionModel& model,
                  const MpcSettings& settings, CondensedQp& qp);

/// The record written into controller.json ("terminal").
nlohmann::json terminal_to_json(const TerminalDesign& terminal);

}  // namespace ffr::mpc
