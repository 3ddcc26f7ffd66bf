#pragma once
/// @file pi_agc.hpp
/// The conventional secondary control baseline: an integral AGC per region (docs/closed_loop.md),
///
///   ACE_i = ΔP_TL,i + β_i Δf_i              (pu of region i's base; Δf in pu)
///   ΔP_TL,i = Σ_l ±P_l S_base / S_T(i)      (+ for lines leaving i, − for lines entering it)
///   u_i = −K_I ∫ACE_i dt / λ_i              (dispatched at the SCADA instants, held between)
///
/// u_i is clipped so that the total IBR injection μ_i = u_prim,i + u_i stays in the headroom
/// [−P*, 1 − P*] (pu of the region's IBR rating).
#include <Eigen/Core>
#include <vector>

#include "model/model_builder.hpp"

namespace ffr::closedloop {

/// The rows d/dt ∫ACE = ACE(x) of the loop matrix: writes into A's rows first_row ..
/// first_row + N − 1, columns of the plant states (the model's state order).
/// @param A  at least first_row + N rows and model.num_states() columns
void add_ace_integrators(const model::Model& model, Eigen::Index first_row, Eigen::MatrixXd& A);

class PiAgc {
 public:
  /// @param ibr_share  λ_i per region (a share below 1e-9 is taken as 1e-9)
  PiAgc(double integral_gain, double p_star, std::vector<double> ibr_share);
  /// The dispatch: `u` (N) from ∫ACE (N) and the primary output u_prim (N).
  void dispatch(const Eigen::VectorXd& integral_ace, const Eigen::VectorXd& u_primary,
                Eigen::VectorXd& u) const;

 private:
  double gain_, p_star_;
  std::vector<double> ibr_share_;
};

}  // namespace ffr::closedloop
