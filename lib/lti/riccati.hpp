#pragma once
/// @file riccati.hpp
/// The algebraic Riccati equations (SLICOT SB02OD, generalised Schur method on the extended
/// pencil; Van Dooren 1981), continuous and discrete time:
///
///   CARE  Q + Aᵀ X + X A − X B R⁻¹ Bᵀ X = 0,                  A − B R⁻¹ Bᵀ X Hurwitz;
///   DARE  Aᵀ X A − X − Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A + Q = 0,   A − B K Schur,
///         K = (R + Bᵀ X B)⁻¹ Bᵀ X A (the LQR gain of u = −K x),
///
/// X = Xᵀ >= 0 the stabilising solution.
#include <Eigen/Dense>

namespace ffr::lti {

struct CareSolution {
  Eigen::MatrixXd X;
  /// CARE: ||Q + AᵀX + XA − X B R⁻¹ Bᵀ X|| / (||Q|| + 2||A|| ||X||);
  /// DARE: ||Aᵀ X A − X − Aᵀ X B K + Q|| / (||Q|| + ||X|| + ||A||² ||X||) (Frobenius norms).
  double relative_residual = 0.0;
  double rcond = 0.0;  ///< SB02OD's condition estimate of the system solved for X
  Eigen::MatrixXd K;   ///< DARE only: the LQR gain (R + Bᵀ X B)⁻¹ Bᵀ X A
};
using DareSolution = CareSolution;

/// @param A  n x n;  B  n x m;  Q  n x n symmetric >= 0;  R  m x m symmetric > 0.
/// Throws InputError for bad sizes or a non-symmetric / non-definite R, NumericalError if there
/// is no stabilising solution (e.g. (A, B) not stabilisable) or SB02OD fails.
CareSolution solve_continuous_care(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

/// The discrete-time equation (DARE above), with the same checks: a mode of A on or outside the
/// unit circle that B does not reach is refused by name (Hautus test), before SB02OD runs.
DareSolution solve_discrete_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                 const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

}  // namespace ffr::lti
