#pragma once
/// @file balanced_truncation.hpp
/// Balanced truncation by the square-root method (SLICOT AB09AD, JOB = 'B': the reduced model is
/// balanced). For a stable minimal G of order n with Hankel singular values σ_1..σ_n, the
/// truncation G_r of order r is stable, balanced with Gramians diag(σ_1..σ_r), and
///
///   σ_{r+1} <= ||G - G_r||_∞ <= 2 (σ_{r+1} + ... + σ_n)      (Antoulas 2005, Thm 7.9)
#include "lti/state_space.hpp"

namespace ffr::lti {

struct BalancedTruncation {
  StateSpace reduced;
  Eigen::VectorXd hsv;  ///< of the system given, decreasing
  int order = 0;
  double error_bound = 0.0;  ///< 2 Σ_{k > order} σ_k
};

/// Requires A Hurwitz and 0 <= order <= num_states; the order is lowered to the number of
/// Hankel singular values above n ε σ_1 if it exceeds that (a non-minimal input).
BalancedTruncation balanced_truncation(const StateSpace& sys, int order);

}  // namespace ffr::lti
