#pragma once
/// @file model_builder.hpp
/// The full-order system frequency response (SFR) model of paper Sec. III:
///
///   x' = A x + B_d ΔP + B_u u,    y = C x
///
/// per region i (paper eqs. (3), (8), (12), (18), with the sign convention of
/// docs/conventions.md, u = IBR injection increase):
///
///   2 H_i Δf_i' = -D_i Δf_i + Σ_m κ_m ΔP_m,m + ΔP_i + λ_i u_i - ΔP_TL,i
///   x_m' = A_m x_m + B_m (-Δf_i),  ΔP_m,m = C_m x_m       (one aggregated machine per type)
///   ΔP_l' = 2π k_f T_l / S_base (Δf_from - Δf_to)         (pu of S_base; k_f = 1, or f0 if
///                                                           tie_line_model.frequency_unit = hz)
///   ΔP_TL,i = Σ_l ±ΔP_l S_base / S_T(i)                    (+ out of `from`, - into `to`)
///
/// State order (paper Appendix A): region by region in the grid's order, each region's Δf then
/// its machines in unit-type registry order (steam, gas, ccgt, hydro), then the tie-lines in the
/// grid's order. Outputs: the N frequencies, then the L tie flows.
///
/// Aggregation (paper eq. (23)): the units of one type in a region (with governor) form one
/// machine of capacity Σ S_m and parameters Σ S_m χ_m / Σ S_m; κ = Σ S_m / S_T. Droops (R of
/// steam, R_p and R_t of hydro) are averaged as gains, 1/R = Σ S_m (1/R_m) / Σ S_m, so that the
/// machine keeps the units' total static gain (the physically right reading of eq. (23) for a
/// parameter that enters as its inverse; the gas model's W is already a gain).
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "model/grid.hpp"

namespace ffr::model {

struct MachineSummary {
  std::string type;
  std::string model;
  double capacity_gw;
  double kappa;                ///< S / S_T(i)
  double static_gain;          ///< G_m(0), pu/pu
  ParameterValues parameters;  ///< aggregated
  int first_state;             ///< index in x
  int num_states;
};

struct RegionSummary {
  std::string name;
  double base_gw;
  double inertia_h_s;
  double damping_pu;
  double ibr_share;     ///< λ_i
  double beta_pu;       ///< D_i + Σ κ_m G_m(0): the region's frequency response characteristic
  int frequency_state;  ///< index of Δf_i in x
  int first_state;
  int num_states;
  std::vector<MachineSummary> machines;
  std::optional<double> reference_inertia_h_s;
  double dimensioning_incident_pu = 0.0;  ///< Region::dimensioning_incident_pu
  bool dimensioning_incident_given = false;
};

struct TieSummary {
  std::string name, from, to;
  int from_region, to_region;
  int state;
  double synchronizing_gw;
  bool synchronizing_derived;  ///< true: capacity cos(angle); false: given in the grid
  double coefficient_per_s;    ///< 2π k_f T_l / S_base: d(ΔP_l [pu])/dt per pu of Δf difference
  double limit_pu;
};

struct Model {
  std::string grid_name, grid_file, grid_hash;
  double f0_hz = 60.0;
  double system_base_gw = 0.0;
  double ufls_deviation_hz = 0.0;
  GridCode grid_code;             ///< the grid's, as loaded (thresholds absolute, Hz)
  Eigen::MatrixXd A;              ///< num_states x num_states
  Eigen::MatrixXd B_disturbance;  ///< num_states x num_regions (ΔP_i, pu of S_T(i))
  Eigen::MatrixXd B_ibr;          ///< num_states x num_regions (u_i, pu of IBR rating)
  Eigen::MatrixXd C;              ///< (num_regions + num_tie_lines) x num_states
  std::vector<std::string> state_names, state_units, output_names, output_units;
  std::vector<RegionSummary> regions;
  std::vector<TieSummary> tie_lines;

  int num_states() const { return static_cast<int>(A.rows()); }
  int num_regions() const { return static_cast<int>(regions.size()); }
  int num_tie_lines() const { return static_cast<int>(tie_lines.size()); }
};

/// The largest model build_model makes by default (states): its dense A alone is 200 MB, and
/// model.json, the closed loop and the reduction hold several matrices of that size. A larger
/// grid is refused before anything is allocated (build-model and make-grid: `--max-states`).
inline constexpr long kDefaultMaxStates = 5000;

/// The number of states build_model(grid) would have, counted without building it.
long count_states(const Grid& grid);

/// The message for a model of `states` states above `max_states` (names the size, the memory,
/// the limit and the fix).
std::string too_many_states_message(const Grid& grid, long states, long max_states);

/// Builds the interconnected model of the whole grid. Throws InputError (too_many_states_message)
/// if it would have more than `max_states` states, before allocating its matrices.
Model build_model(const Grid& grid, long max_states = kDefaultMaxStates);

/// Builds region `region_index` alone, without tie-lines (the paper's single-area model G_i and
/// the isolated region of the primary design). One input column, one output (Δf_i).
Model build_isolated_region_model(const Grid& grid, std::size_t region_index);

}  // namespace ffr::model
