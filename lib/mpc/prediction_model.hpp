#pragma once
/// @file prediction_model.hpp
/// The MPC prediction model (paper eqs. (33), (35)): the reduced model with the
/// primary control of every region inside, discretised at Δt, in one of two ways:
///
///  - exact: the continuous primary F_i(s) closed around the reduced model, then a zero-order
///    hold of the whole loop (exact at the samples for piecewise-constant u and constant ΔP);
///  - tustin (the paper's): the reduced model alone by ZOH, the primary F_i by Tustin's
///    s ≈ (2/Δt)(z − 1)/(z + 1), its states appended, ν_k = F̃_i applied to −Δf_k.
///
/// Both as ξ_{k+1} = Φ ξ_k + Γ_u u_k + Γ_d ΔP with outputs Δf_k = C_f ξ_k (pu), tie flows
/// C_t ξ_k (pu of S_base) and the primary output ν_k = C_ν ξ_k (pu of IBR rating); u is the
/// secondary (MPC) setpoint, μ_k = u_k + ν_k the total IBR injection. The model is made by
/// mpc/prediction.hpp (design) and frozen in controller.json (the runner only steps it).
#include <Eigen/Core>

namespace ffr::mpc {

enum class PrimaryEmbedding { kExact, kTustin };

struct PredictionModel {
  PrimaryEmbedding embedding = PrimaryEmbedding::kExact;
  double dt_s = 0.2;
  Eigen::MatrixXd Phi, Gamma_u, Gamma_d;  ///< n_ξ x n_ξ, n_ξ x N, n_ξ x N
  Eigen::MatrixXd C_f, C_t, C_nu;         ///< N x n_ξ, L x n_ξ, N x n_ξ
  int num_reduced_states = 0;             ///< the first states of ξ are the reduced model's
};

}  // namespace ffr::mpc
