#pragma once
/// @file prediction.hpp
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
/// secondary (MPC) setpoint, μ_k = u_k + ν_k the total IBR injection.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "mpc/prediction_model.hpp"
#include "primary/primary_artifact.hpp"
#include "reduce/reduced_artifact.hpp"

namespace ffr::mpc {

/// @throws InputError if the primary artifact's regions do not match the reduced model's.
PredictionModel make_prediction_model(const reduce::ReducedArtifact& reduced,
                                      const primary::PrimaryArtifact& primary, double dt_s,
                                      PrimaryEmbedding embedding);

/// The continuous closed loop (reduced model + continuous primary): states [x̂; z].
struct ContinuousLoop {
  Eigen::MatrixXd A, B_u, B_d, C_f, C_t, C_nu;
};
ContinuousLoop continuous_loop(const reduce::ReducedArtifact& reduced, const primary::PrimaryArtifact& primary);

/// Largest |Δf| error (Hz) over steps 0..steps of the prediction against the continuous closed
/// loop sampled at k Δt (matrix exponential), for a step ΔP = magnitude_pu in each region in
/// turn, u = 0, from rest.
double prediction_error_hz(const reduce::ReducedArtifact& reduced, const primary::PrimaryArtifact& primary,
                           const PredictionModel& model, double magnitude_pu, int steps);

/// prediction_error_hz of each model (all at one Δt), the continuous reference computed once;
/// the regions' steps are split over `threads` worker threads (0: the machine's cores). Each
/// region's step is its own column, so the split changes only how the dense products are
/// blocked (round-off).
/// @throws std::invalid_argument if the models' Δt differ.
std::vector<double> prediction_errors_hz(const reduce::ReducedArtifact& reduced,
                                         const primary::PrimaryArtifact& primary,
                                         const std::vector<const PredictionModel*>& models,
                                         double magnitude_pu, int steps, int threads = 0);

}  // namespace ffr::mpc
