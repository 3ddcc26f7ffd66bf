#pragma once
/// @file minimal_realization.hpp
/// Minimal realisation: removes the uncontrollable and unobservable parts (SLICOT TB01PD,
/// orthogonal staircase reductions, after balancing the triple by diagonal scaling).
///
/// The tolerance is a lower bound on the reciprocal condition number used in the rank
/// decisions of the staircase form: a block whose estimated reciprocal condition number is
/// below `tolerance` is rank deficient. ffr's default 1e-8 (docs/reduction.md) sits in the wide
/// plateau where every KSA region keeps exactly its true McMillan degree (5/7/5/7): the
/// cancelled states (identical gas and CCGT blocks; the steam valve and compressor poles both at
/// 5 rad/s) leave residues at round-off level ~1e-16, real states at 1e-3 and above.
#include "lti/state_space.hpp"

namespace ffr::lti {

struct MinimalRealizationOptions {
  double tolerance = 1e-8;
  bool equilibrate = true;  ///< diagonal scaling first (TB01PD EQUIL = 'S')
};

struct MinimalRealization {
  StateSpace system;  ///< the minimal triple (A in upper block Hessenberg form)
  int order_full = 0;
  int order_minimal = 0;
  double tolerance = 0.0;
};

MinimalRealization minimal_realization(const StateSpace& sys,
                                       const MinimalRealizationOptions& options = {});

}  // namespace ffr::lti
