#pragma once
/// @file primary_controller.hpp
/// The IBR primary controller of paper Sec. IV-A (eq. (44)), acting on e = -Δf_i with
/// output u_prim,i (pu of the region's IBR rating):
///
///   F_i(s) = (1 - γ) K̄_d / (1 + T_d s) + γ (2 H_c s + D_c) / (1 + T_c s)
///
/// a capacity-weighted mix of droop (share 1 - γ, K̄_d = K_d / R_d) and VSM (share γ) converters.
/// Realisation (two states: droop lag z_d, VSM lag z_c), using
/// (2 H_c s + D_c)/(1 + T_c s) = 2 H_c / T_c + (D_c - 2 H_c / T_c) / (1 + T_c s):
///
///   T_d z_d' = -z_d + (1 - γ) K̄_d e,   T_c z_c' = -z_c + e
///   u = z_d + γ (2 H_c / T_c) e + γ (D_c - 2 H_c / T_c) z_c
///
/// With T_d = T_c = T the controller depends only on K_eff = (1 - γ) K̄_d + γ D_c and
/// M_eff = 2 γ H_c: F(s) = (K_eff + M_eff s) / (1 + T s).
#include <Eigen/Dense>
#include <complex>
#include <vector>

#include "model/model_builder.hpp"

namespace ffr::primary {

/// θ = (H_c, D_c, K̄_d, γ) of one region.
struct PrimaryParameters {
  double h_c = 0.0;     ///< virtual inertia of the VSM converters, s
  double d_c = 0.0;     ///< VSM damping, pu
  double kbar_d = 0.0;  ///< droop gain K_d / R_d, pu/pu
  double gamma = 0.0;   ///< share of VSM converters in [0, 1]
};

struct ConverterSettings {
  double t_d_s = 0.1;    ///< droop converter time constant (case sheet assumption)
  double t_c_s = 0.1;    ///< VSM converter time constant
  double r_d_pu = 0.04;  ///< droop coefficient R_d (K_d = K̄_d R_d)
};

/// State-space form of F_i: z' = A z + B e, u = C z + D e (Scalar: double, or complex for
/// complex-step derivatives).
template <class Scalar>
struct PrimaryBlock {
  Eigen::Matrix<Scalar, 2, 2> A;
  Eigen::Matrix<Scalar, 2, 1> B;
  Eigen::Matrix<Scalar, 1, 2> C;
  Scalar D;
};

template <class Scalar>
PrimaryBlock<Scalar> primary_block(Scalar h_c, Scalar d_c, Scalar kbar_d, Scalar gamma,
                                   const ConverterSettings& c) {
  PrimaryBlock<Scalar> b;
  const Scalar one(1.0);
  b.A << Scalar(-1.0 / c.t_d_s), Scalar(0.0), Scalar(0.0), Scalar(-1.0 / c.t_c_s);
  b.B << (one - gamma) * kbar_d / c.t_d_s, Scalar(1.0 / c.t_c_s);
  b.C << one, gamma * (d_c - Scalar(2.0) * h_c / c.t_c_s);
  b.D = gamma * Scalar(2.0) * h_c / c.t_c_s;
  return b;
}

/// F_i(s) in closed form (for tests and documentation).
std::complex<double> primary_transfer_function(const PrimaryParameters& p,
                                               const ConverterSettings& c, std::complex<double> s);

/// The closed loop of a model with primary control in every region: states [x; z_1; ...; z_N]
/// (two per region, in region order), same disturbance input, and outputs the model's outputs
/// followed by u_prim of every region. Throws InputError if the sizes do not match.
struct ClosedLoop {
  Eigen::MatrixXd A;              ///< (n + 2N) x (n + 2N)
  Eigen::MatrixXd B_disturbance;  ///< (n + 2N) x N
  Eigen::MatrixXd C;              ///< (N + L + N) x (n + 2N): y, then u_prim
  Eigen::MatrixXd B_ibr;          ///< (n + 2N) x N: an additional IBR input (e.g. the MPC's)
};
ClosedLoop close_primary_loop(const model::Model& model,
                              const std::vector<PrimaryParameters>& parameters,
                              const ConverterSettings& converter);

/// The same on bare matrices: x' = A x + B_d ΔP + B_ibr u, Δf_i = C_frequency.row(i) x (pu),
/// outputs C_outputs x; the closed loop's outputs are C_outputs x followed by u_prim.
ClosedLoop close_primary_loop(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B_disturbance,
                              const Eigen::MatrixXd& B_ibr, const Eigen::MatrixXd& C_frequency,
                              const Eigen::MatrixXd& C_outputs,
                              const std::vector<PrimaryParameters>& parameters,
                              const ConverterSettings& converter);

}  // namespace ffr::primary
