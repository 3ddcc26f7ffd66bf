#pragma once
/// @file certificate.hpp
/// The closed-loop certificate on the full-order plant (docs/controller.md "Closed-loop
/// certificate"): the sampled-data linear loop of the full model with its continuous primary
/// control, the continuous Kalman-Bucy observer and the unconstrained MPC law (the condensed
/// QP's optimum with no constraint active and the slacks at zero), lifted over one SCADA period
/// T_s = h Δt: s⁺ = F s, s = [X; u_{−1}] (X the loop state of closedloop::assemble_loop, u_{−1}
/// the setpoint in force), the h moves applied through the zero-order hold at Δt.
#include <Eigen/Core>
#include <complex>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "model/model_builder.hpp"
#include "mpc/controller.hpp"
#include "primary/primary_artifact.hpp"

namespace ffr::mpc {

/// The unconstrained law of the condensed QP: the moves Δu_0..Δu_{Ω−1} = −gain p (the slacks
/// at their bound 0; they do not couple with the moves in H). Throws NumericalError if H's move
/// block is not positive definite or couples with the slacks.
Eigen::MatrixXd unconstrained_gain(const CondensedQp& qp);

/// F of the header, and where the loop's blocks sit in X. `primary`: the plant's primary
/// control (null: none, as for a controller designed without primary in its prediction).
struct LiftedLoop {
  Eigen::MatrixXd F;
  Eigen::Index loop_states = 0;  ///< X's size; s has N more (u_{−1})
  int plant_zero_modes = 0;      ///< eigenvalues of the plant (with primary) at 0: tie-line loops
};
LiftedLoop lifted_closed_loop(const model::Model& model, const primary::PrimaryArtifact* primary,
                              const Controller& controller);

struct ClosedLoopCertificate {
  double scada_period_s = 0.0;
  int states = 0;
  Eigen::VectorXcd eigenvalues;  ///< of F, by decreasing |λ|
  /// The equilibria (eigenvalue 1 of F, the dimension of null(F − I)), reported apart and left
  /// out of the spectral radius: the tie-line loop modes (the plant's zero eigenvalues,
  /// e^{0 T_s} = 1 whatever the controller: no input moves them) and the redistributions of the
  /// setpoints among the regions that change only tie flows (Δf = 0 and Δu = 0: the MPC's cost
  /// does not see them).
  int zero_modes = 0, redistribution_modes = 0;
  double zero_mode_max_distance = 0.0;  ///< max |λ − 1| over the eigenvalues taken for them
  double spectral_radius = 0.0;         ///< the largest |λ| of the other modes
  std::complex<double> slowest;         ///< that mode
  /// Its continuous equivalent s = ln(λ) / T_s: time constant −1/Re s, damping −Re s / |s|.
  double slowest_time_constant_s = 0.0, slowest_damping = 0.0, slowest_frequency_hz = 0.0;
  std::complex<double> least_damped;  ///< the mode of least damping (|λ| < 1)
  double least_damping = 0.0, least_damped_time_constant_s = 0.0;
};

ClosedLoopCertificate certify_closed_loop(const model::Model& model,
                                          const primary::PrimaryArtifact* primary,
                                          const Controller& controller);

nlohmann::json certificate_to_json(const ClosedLoopCertificate& certificate,
                                   const std::string& grid_file);
std::string format_certificate(const ClosedLoopCertificate& certificate);

}  // namespace ffr::mpc
