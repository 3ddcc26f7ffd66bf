#pragma once
/// @file interconnected.hpp
/// The interconnected nadir constraint of the primary design (beyond the paper): on the
/// full-order model of the whole grid with every region's primary controller F_i closed at once
/// (close_primary_loop's closed loop), each region's dimensioning incident ΔP_k = -incident_k is
/// applied alone, and every region's frequency nadir must stay >= UFLS + margin: N incidents x N
/// regions constraints on all regions' θ together.
///
/// Evaluation, exact discretisation: with the incidents as N constant states,
/// ξ = [x; z; c_1..c_N], ξ' = F ξ, Φ = e^{F dt}; the response to incident k is ξ_k(s) = Φ^s e_k
/// and the nadir of region j is min_s f0 Δf_j(ξ_k(s)) over the samples s dt (dt = nadir_dt_s, the
/// same sampling as the isolated constraint).
/// Gradient, exact to rounding (piecewise smooth: at the sample s* of the minimum): with
/// λ_i = (Φᵀ)^i c_j and W_jk = Σ_{i<s*} λ_i ξ_k(s*-1-i)ᵀ, ∂y_jk/∂θ_p = <W_jk, L(F dt, ∂F/∂θ_p dt)>,
/// the Fréchet derivatives L by one complex exponential per parameter (4N in all).
#include <string>
#include <vector>

#include "model/grid.hpp"
#include "primary/local_solver.hpp"
#include "primary/primary_controller.hpp"

namespace ffr::primary {

struct InterconnectedProblem {
  Eigen::MatrixXd A, B_disturbance, B_ibr;  ///< the open-loop model (n states, N regions)
  std::vector<int> frequency_state;         ///< Δf_j's index in x
  std::vector<std::string> region_names;
  std::vector<double> incident_pu;  ///< ΔP_k of incident k (region k), negative for a loss
  double f0_hz = 60.0, dt_s = 0.01, horizon_s = 20.0;
  ConverterSettings converter;
};

/// The problem of `grid` (build_model's full model) with each region's dimensioning incident.
InterconnectedProblem make_interconnected_problem(const model::Grid& grid,
                                                  const ConverterSettings& converter,
                                                  double dt_s, double horizon_s);

/// nadir(j, k): the lowest sampled Δf (Hz) of region j for incident k. If `gradient` is given,
/// (*gradient)[j + N k] is ∂nadir(j, k)/∂θ, θ stacked per region (h_c, d_c, kbar_d, gamma).
Eigen::MatrixXd interconnected_nadirs(const InterconnectedProblem& problem,
                                      const std::vector<PrimaryParameters>& theta,
                                      std::vector<Eigen::VectorXd>* gradient = nullptr);

/// The same by the complex step on the whole evaluation (4N complex trajectories), the tests'
/// reference for the gradient.
Eigen::MatrixXd interconnected_nadirs_complex_step(const InterconnectedProblem& problem,
                                                   const std::vector<PrimaryParameters>& theta,
                                                   std::vector<Eigen::VectorXd>& gradient);

struct JointResult {
  std::vector<PrimaryParameters> theta;
  Eigen::MatrixXd nadir;  ///< at theta, (region j, incident k)
  int evaluations = 0;    ///< objective evaluations
  std::string status;     ///< NLopt's result name
  bool converged = false;
};

/// The joint design: minimise Σ_i J_i(θ_i) (each region's isolated cost, `costs[i]` with its
/// gradient) over all regions' θ within [lower, upper] subject to nadir(j, k) >= floor_hz for
/// every region j and incident k, by NLopt SLSQP from `start` (variables scaled to [0, 1]).
JointResult solve_interconnected(const InterconnectedProblem& problem,
                                 const std::vector<ValueAndGradient>& costs,
                                 const std::array<double, 4>& lower,
                                 const std::array<double, 4>& upper,
                                 const std::vector<PrimaryParameters>& start, double floor_hz,
                                 const LocalOptions& options);

}  // namespace ffr::primary
