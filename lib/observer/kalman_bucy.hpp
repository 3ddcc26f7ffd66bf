#pragma once
/// @file kalman_bucy.hpp
/// The reduced-order observer of paper Sec. IV-C: a continuous-time Kalman-Bucy filter on the
/// disturbance-augmented reduced model, the disturbance modelled as constant (a random walk
/// driven by process noise):
///
///   z = [x̂; ΔP̂],  z' = A_a z + B_a u,  y = C_a z,
///   A_a = [[Â, B̂_d], [0, 0]],  B_a = [B̂_u; 0],  C_a = [Ĉ, 0]
///
///   ẑ' = A_a ẑ + B_a u + M (y − C_a ẑ),   M = Σ C_aᵀ R_ν⁻¹   (the continuous FILTER gain)
///   A_a Σ + Σ A_aᵀ + Q_ω − Σ C_aᵀ R_ν⁻¹ C_a Σ = 0           (filter Riccati equation)
///
/// Detectability of (A_a, C_a) is certified by the Hautus test at every eigenvalue with
/// Re λ >= 0 (the N disturbance integrators and the tie-line loop's zero eigenvalue included:
/// the paper's argument through Â⁻¹ fails when Â is singular), with the rank of the Rosenbrock
/// matrix [[Â, B̂_d], [Ĉ, 0]] at s = 0 (the static-gain condition) reported beside it.
#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "observer/observer_settings.hpp"

namespace ffr::observer {

/// The model the observer runs on (a reduced model, or any model of the same form).
struct ObserverModel {
  Eigen::MatrixXd A, B_disturbance, B_ibr, C;  ///< r x r, r x N, r x N, p x r
  std::vector<std::string> state_names, output_names, region_names;
};

struct HautusMode {
  std::complex<double> eigenvalue;
  double sigma_min_relative = 0.0;  ///< σ_min([A_a − λI; C_a]) / ||[A_a; C_a]||
  bool detectable = true;
};

struct DetectabilityCertificate {
  bool detectable = true;
  std::vector<HautusMode> modes;  ///< every eigenvalue with Re >= -tolerance, clustered
  int rosenbrock_rank_at_zero = 0;
  int rosenbrock_full_rank = 0;  ///< r + N
  std::string message;           ///< one line: what was certified, or the undetectable mode
};

struct KalmanBucyObserver {
  Eigen::MatrixXd A, B_ibr, C;  ///< the augmented model (A_a, B_a, C_a)
  Eigen::MatrixXd Q, R;
  Eigen::MatrixXd Sigma;               ///< the stabilising solution of the filter Riccati equation
  Eigen::MatrixXd gain;                ///< M = Σ C_aᵀ R⁻¹, (r + N) x p
  Eigen::VectorXcd error_eigenvalues;  ///< of A_a − M C_a
  double riccati_relative_residual = 0.0;
  DetectabilityCertificate certificate;
  std::vector<std::string> state_names;  ///< x̂ names then dP_<region>
};

/// The certificate alone.
DetectabilityCertificate certify_detectability(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                                               const std::vector<std::string>& state_names,
                                               const std::vector<std::string>& output_names,
                                               int num_regions, double tolerance);

/// Designs the observer. Throws InputError for sizes that do not fit; NumericalError, with the
/// undetectable mode named (eigenvalue, the states it lives on, which outputs would see it), if
/// (A_a, C_a) is not detectable, or if the Riccati equation has no stabilising solution.
KalmanBucyObserver design_kalman_bucy(const ObserverModel& model, const ObserverSettings& settings);

}  // namespace ffr::observer
