#pragma once
/// @file lifted_qp.hpp
/// The same MPC problem as condensed_qp.hpp, but not condensed: the predicted states and the
/// setpoints are decision variables tied by the prediction model as equality rows,
///
///   w = [v; u_0 .. u_{Ω-1}; ξ_1 .. ξ_Ω],   v = [Δu; ε] as in the condensed QP,
///   u_k − u_{k−1} − Δu_k = 0,   ξ_{k+1} − Φ ξ_k − Γ_u u_k = Γ_d ΔP̂   (ξ_0, u_{−1} from p),
///
/// so that its matrices are sparse and an interior-point solver (Ipopt) handles it in
/// milliseconds where the dense condensed QP takes seconds. It is an independent derivation of
/// the same optimum: the tests compare the two formulations solved by the two backends. Its
/// objective is the full cost Σ ||Δf_k||²_Q + ..., so objective(lifted) = objective(condensed)
/// + constant(p), the cost of the free response (all moves and slacks zero).
#include <Eigen/Dense>

#include "mpc/condensed_qp.hpp"
#include "qp/qp.hpp"

namespace ffr::mpc {

struct LiftedQp {
  int num_condensed_variables = 0;  ///< the first entries of w are the condensed QP's v
  qp::QpProblem problem;
  /// The v-independent part of the cost: Σ_k ||Δf_k||²_Q of the free response.
  double free_response_cost = 0.0;
};

LiftedQp lift(const PredictionModel& model, const MpcSettings& settings,
              const std::vector<double>& ibr_share, double f0_hz, const Eigen::VectorXd& p);

}  // namespace ffr::mpc
