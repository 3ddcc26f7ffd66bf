#pragma once
/// @file gramians.hpp
/// Lyapunov equations, Gramians and Hankel singular values of a stable system (Antoulas,
/// Approximation of Large-Scale Dynamical Systems, SIAM 2005, Ch. 4).
#include "lti/state_space.hpp"

namespace ffr::lti {

/// Solves A X + X A^T + Q = 0 for X (SLICOT SB03MD, Bartels-Stewart). Q symmetric.
/// Throws NumericalError if A and -A^T have (nearly) common eigenvalues (no unique solution).
Eigen::MatrixXd solve_continuous_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

/// W_c: A W_c + W_c A^T + B B^T = 0. Requires A Hurwitz (throws NumericalError otherwise).
Eigen::MatrixXd controllability_gramian(const StateSpace& sys);
/// W_o: A^T W_o + W_o A + C^T C = 0. Requires A Hurwitz.
Eigen::MatrixXd observability_gramian(const StateSpace& sys);

/// Hankel singular values σ_1 >= ... >= σ_n >= 0, the square roots of the eigenvalues of
/// W_c W_o (SLICOT AB13AD). Requires A Hurwitz; throws NumericalError naming the spectral
/// abscissa otherwise.
Eigen::VectorXd hankel_singular_values(const StateSpace& sys);

}  // namespace ffr::lti
