#pragma once
/// @file reduction.hpp
/// Model reduction of paper Sec. IV-C: per region, on the single-area model G_i(s) (eq. (17), the
/// region alone: input ΔP_i - λ_i u_i - ΔP_TL,i through B^(i), output Δf_i), a minimal
/// realisation, then balanced truncation to r_i; then the reduced regions are assembled with the
/// tie-lines exactly as in the full model (eqs. (53), (54); Remark 4).
///
/// Reduced model, with b̂_i, ĉ_i the reduced region's input and output vectors:
///   x̂_i' = Â_i x̂_i + b̂_i (ΔP_i + λ_i u_i - Σ_l ±(S_base / S_T(i)) ΔP_l)
///   ΔP_l' = k_l (ĉ_from x̂_from - ĉ_to x̂_to),   y = [ĉ_i x̂_i ..., ΔP_l ...]
/// State order: region by region (the grid's order), then the tie-lines.
#include <map>
#include <string>
#include <vector>

#include "lti/minimal_realization.hpp"
#include "lti/state_space.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"

namespace ffr::reduce {

/// How r_i is chosen in each region.
enum class OrderRule {
  kFixed,      ///< r_i = min(order, n_min,i)
  kEnergy,     ///< smallest r with ρ(r) = Σ_1^r σ / Σ σ >= energy
  kHinfBound,  ///< smallest r with 2 Σ_{k>r} σ_k <= hinf_bound
};

struct ReductionOptions {
  OrderRule rule = OrderRule::kFixed;
  int order = 3;  ///< case sheet: r_i = 3 -> 16 states for KSA
  double energy = 0.99;
  double hinf_bound = 1e-3;                  ///< pu of Δf per pu of input
  std::map<std::string, int> region_orders;  ///< fixed r_i per region, overriding the rule
  lti::MinimalRealizationOptions minimal;
  double step_magnitude_pu = -0.02;  ///< the step of the RMSE comparison (a 0.02 pu load step)
  double step_horizon_s = 30.0;
  double step_dt_s = 0.01;
  double hinf_relative_tolerance = 1e-10;
  std::string settings_file;  ///< where the options came from ("" = defaults and flags)

  /// Throws InputError naming the option if a value is out of range.
  void Validate() const;
};

struct RegionReduction {
  std::string name;
  double ibr_share = 0.0;  ///< λ_i of the region (B̂_ibr = λ_i B̂_disturbance)
  int order_full = 0, order_minimal = 0, order_reduced = 0;
  Eigen::VectorXd hsv;               ///< of the minimal realisation, decreasing (n_min values)
  std::vector<double> rho_by_order;  ///< ρ(r), r = 1..n_min
  std::vector<double> rho_squared_by_order;   ///< Σ_1^r σ² / Σ σ² (the paper's "99.99 %")
  std::vector<double> error_bound_by_order;   ///< 2 Σ_{k>r} σ_k, r = 1..n_min
  std::vector<double> step_rmse_by_order_hz;  ///< RMSE of the step response, r = 1..n_min
  double rho = 0.0, rho_squared = 0.0;        ///< at r_i
  double error_bound = 0.0;                   ///< 2 Σ_{k>r_i} σ_k
  double error_hinf = 0.0;                    ///< ||G_i - Ĝ_i||_∞ (AB13DD)
  double error_peak_rad_s = 0.0;
  double step_rmse_hz = 0.0;                         ///< at r_i
  double dc_gain_full = 0.0, dc_gain_reduced = 0.0;  ///< G_i(0), Ĝ_i(0): pu/pu
  lti::StateSpace full, minimal, reduced;            ///< SISO: B and C are one column / row
};

struct ReducedModel {
  std::string grid_name, grid_file, grid_hash;
  double f0_hz = 60.0;
  double system_base_gw = 0.0;
  ReductionOptions options;
  std::vector<RegionReduction> regions;
  std::vector<int> region_first_state;
  Eigen::MatrixXd A;              ///< r x r, r = Σ r_i + L
  Eigen::MatrixXd B_disturbance;  ///< r x N
  Eigen::MatrixXd B_ibr;          ///< r x N
  Eigen::MatrixXd C;              ///< (N + L) x r
  std::vector<std::string> state_names, output_names;
  int num_full_states = 0;     ///< of the full-order model (for the totals)
  int num_minimal_states = 0;  ///< Σ n_min,i + L
};

/// The step response Δf(t) (Hz) of a SISO region to a step `magnitude_pu` at t = 0, sampled
/// every dt_s over [0, horizon_s], exact (zero-order-hold discretisation by the matrix
/// exponential).
std::vector<double> step_response_hz(const lti::StateSpace& region, double magnitude_pu,
                                     double f0_hz, double horizon_s, double dt_s);

/// Reduces every region of the grid and assembles the reduced model. Throws NumericalError if a
/// region is not stable on its own or a SLICOT routine fails; InputError for bad options.
ReducedModel reduce_model(const model::Grid& grid, const ReductionOptions& options);

}  // namespace ffr::reduce
