#pragma once
/// @file loop_system.hpp
/// The closed loop as one linear system between breakpoints (docs/closed_loop.md):
///
///   X = [x (plant) ; z (primary filters, 2 per region) ; ẑ = [x̂; ΔP̂] (observer) ; ∫ACE (AGC)]
///   X' = A X + B_d ΔP + B_u u
///
/// with the blocks present as the scenario asks (primary control, an MPC's observer, a PI-AGC).
/// The plant with its primary filters has outputs y = C_y [x; z] (Δf in pu, tie flows in pu of
/// S_base) and the primary output u_prim = C_ν [x; z]; the observer is driven by y and by the
/// total IBR injection μ = u_prim + u:  ẑ' = (A_o − M C_o) ẑ + M y + B_o μ.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/model_builder.hpp"
#include "mpc/controller.hpp"
#include "primary/primary_artifact.hpp"

namespace ffr::closedloop {

/// Where each block sits in X (first index and size; size 0 when the block is absent).
struct StateLayout {
  struct Block {
    Eigen::Index first = 0, size = 0;
  };
  Block plant;                 ///< x, the model's states in its order
  Block primary;               ///< z_d, z_c of every region
  Block observer;              ///< ẑ = [x̂; ΔP̂]
  Block reduced_estimate;      ///< x̂, the first states of ẑ
  Block disturbance_estimate;  ///< ΔP̂ (N), the last states of ẑ
  Block agc;                   ///< ∫ACE (N)
  Eigen::Index size = 0;
  /// The plant with its primary filters: [x; z].
  Block plant_and_primary() const { return {plant.first, plant.size + primary.size}; }
};

struct LoopSystem {
  StateLayout layout;
  Eigen::MatrixXd A, B_disturbance, B_ibr;  ///< the loop: size x size, size x N, size x N
  /// The plant with its primary filters: A_p, B_d,p, B_u,p ([x; z]), outputs C_y, u_prim C_ν.
  Eigen::MatrixXd plant_A, plant_B_disturbance, plant_B_ibr, C_outputs, C_primary;
  std::vector<std::string> state_names;  ///< "primary.<region>.z_d", "observer.<name>", ...
  /// "X[j] \"name\"" (for messages).
  std::string describe_state(Eigen::Index j) const;
};

/// Assembles the loop of `model` with the primary filters of `primary` (null: none), the
/// observer of `controller` (null: none) and, with `agc`, the ACE integrators.
LoopSystem assemble_loop(const model::Model& model, const primary::PrimaryArtifact* primary,
                         const mpc::Controller* controller, bool agc);

// ---- Remark 3 hand-over (Remark 3) --------------------------------------------------------------
/// The loop with its primary inputs cut (docs/closed_loop.md §6): the filters of region i take
/// e_i instead of −Δf_i. E's column i is the loop's response to a unit e_i (the filter input
/// B_i, and the feed-through D_i into the plant's and the observer's IBR input), so that
/// loop.A = A_open − Σ_i E_i e_{f,i}ᵀ; u_prim = C_primary_open [x; z] + D ∘ e.
struct PrimaryInputs {
  Eigen::MatrixXd A_open, E, C_primary_open;
  Eigen::VectorXd D;
};
/// Throws std::logic_error if a region's Δf is not one state of the plant.
PrimaryInputs cut_primary_inputs(const LoopSystem& loop, const model::Model& model,
                                 const primary::PrimaryArtifact& primary,
                                 const mpc::Controller* controller);

}  // namespace ffr::closedloop
