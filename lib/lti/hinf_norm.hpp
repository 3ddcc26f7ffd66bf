#pragma once
/// @file hinf_norm.hpp
/// H∞ norm of a stable system, max over ω of σ_max(G(jω)) (SLICOT AB13DD, Bruinsma-Steinbuch
/// two-step algorithm on the Hamiltonian's imaginary eigenvalues).
#include "lti/state_space.hpp"

namespace ffr::lti {

struct HinfNorm {
  double norm = 0.0;  ///< the true norm lies in [norm, (1 + tolerance) norm]
  double peak_frequency_rad_s = 0.0;
};

/// Requires A Hurwitz (throws NumericalError otherwise: the L∞ norm of an unstable system is not
/// its H∞ norm). relative_tolerance in (0, 1).
HinfNorm hinf_norm(const StateSpace& sys, double relative_tolerance = 1e-10);

}  // namespace ffr::lti
