#pragma once
/// @file riccati.hpp
/// The continuous algebraic Riccati equation (SLICOT SB02OD, generalised Schur method on the
/// extended pencil; Van Dooren 1981):
///
///   Q + Aᵀ X + X A − X B R⁻¹ Bᵀ X = 0,   X = Xᵀ >= 0 stabilising (A − B R⁻¹ Bᵀ X Hurwitz).
#include <Eigen/Dense>

namespace ffr::lti {

struct CareSolution {
  Eigen::MatrixXd X;
  double relative_residual = 0.0;  ///< ||Q + AᵀX + XA − X B R⁻¹ Bᵀ X|| / (||Q|| + 2||A|| ||X||)
  double rcond = 0.0;              ///< SB02OD's condition estimate of the system solved for X
};

/// @param A  n x n;  B  n x m;  Q  n x n symmetric >= 0;  R  m x m symmetric > 0.
/// Throws InputError for bad sizes or a non-symmetric / non-definite R, NumericalError if there
/// is no stabilising solution (e.g. (A, B) not stabilisable) or SB02OD fails.
CareSolution solve_continuous_care(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

}  // namespace ffr::lti
