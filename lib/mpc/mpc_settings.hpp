#pragma once
/// @file mpc_settings.hpp
/// The MPC and observer settings (`ffr.mpc/1`, docs/controller.md): horizon, weights, limits,
/// slack weights, the primary embedding of the prediction model, the observer's noise
/// covariances and the QP solver's limits. Per-region weights are a number (every region) or an
/// object keyed by region name, checked against the reduced model's regions.
///
/// Every rule on these settings (each key's range, and the ranges that depend on another key,
/// such as applied_steps < horizon_steps) is written once, in read_mpc_config. The ffr.mpc/1
/// loader, the controller.json reader (its resolved "settings") and Validate all go through it.
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mpc/prediction_model.hpp"
#include "observer/observer_settings.hpp"
#include "qp/qp.hpp"

namespace ffr::io {
class JsonView;
}

namespace ffr::mpc {

/// The shortest move period dt_s (s): the metrics grid step of a run (sim::kMaxMetricsStepS), so
/// that the moves never outnumber the samples; the paper's is 0.2 s (docs/controller.md).
inline constexpr double kMinDtS = 0.01;

/// The terminal ingredients of the MPC problem (docs/controller.md, "Terminal cost and set").
enum class TerminalKind {
  kNone,  ///< the paper's formulation: the stage cost up to Ω, no terminal constraint
  kLqr,   ///< the LQR cost-to-go from the DARE and an invariant terminal set
};

/// Who solves the MPC problem (docs/controller.md, "Distributed MPC").
enum class Architecture {
  kCentralised,  ///< one condensed QP for the whole grid (the reference for small grids)
  kDistributed,  ///< one QP per region, coordinated by cooperative Jacobi iterations
};

/// The most variables (moves and slacks) coordination.polish_max_variables may allow: the
/// polish holds and factorises the whole problem's Hessian dense (at 5000 about 600 MB while
/// it is formed, 3 copies of 8 nz² bytes, and about 4e10 flops for the factor).
constexpr int kMaxPolishVariables = 5000;

/// The cooperative coordination of the distributed MPC ("coordination" in ffr.mpc/1).
struct CoordinationSettings {
  int max_iterations = 10;  ///< Jacobi iterations per SCADA instant (at least 1)
  /// Stop when an iteration lowers the objective by less than tolerance × max(1, |J|).
  double tolerance = 1e-9;
  /// A region's moves are taken to reach a region, or a tie-line, whose largest response to a
  /// unit step of its setpoint over the horizon is above coupling_tolerance × the largest
  /// response of its own frequency (0: every region reaches every other).
  double coupling_tolerance = 1e-9;
  /// Region i's local QP optimises the moves of the regions within this many tie-lines of i
  /// (0: its own moves only), and applies all of them through the convex combination.
  int neighbourhood_hops = 1;
  /// When the iterations stop before max_iterations (converged, or stalled where coupled soft
  /// rows bind), the coordinator solves the whole problem's KKT system on the answer's active
  /// set and corrects that set until the KKT conditions hold: the exact optimum
  /// (distributed_polish.hpp). Kept only when it meets every row and raises J by no more than
  /// the local QPs' noise floor (η × their feasibility tolerance).
  bool polish = true;
  /// The most working-set changes one polish makes before it gives up (the iterations' answer
  /// stands).
  int polish_rounds = 200;
  /// The polish runs only when the whole problem (N Ω moves, 3N + L slacks) has at most this
  /// many variables: its Hessian is dense, and its cost grows as the cube (about 3.4 s at
  /// N = 100, Ω = 30, 3400 variables, against a 2-6 s SCADA period).
  int polish_max_variables = 1000;
};

struct MpcSettings {
  double dt_s = 0.2;
  int horizon_steps = 30;                      ///< Ω
  int applied_steps = 20;                      ///< h = T_s / Δt (T_s = 4 s)
  std::vector<double> q_diag{15, 15, 75, 15};  ///< region order C, E, S, W (KSA case)
  std::vector<double> r_diag{1, 1, 1, 1};
  double eta_frequency = 1e6, eta_rocof = 1e6, eta_tie = 1e6, eta_scheduled = 1e3;
  double slack_quadratic_weight = 1.0;  ///< ρ
  double frequency_band_hz = 0.015;
  double rocof_limit_hz_per_s = 0.6;
  int rocof_window_steps = 3;  ///< n_r
  double tie_limit_pu = 0.2;
  double slew_pu_per_step = 0.005;
  double p_star = 0.8;               ///< IBR operating point: headroom μ in [−P*, 1 − P*]
  double scheduled_band_pu = 0.015;  ///< μ_i in ±band / λ_i
  PrimaryEmbedding embedding = PrimaryEmbedding::kExact;
  /// false: the prediction model has no primary control (F_i = 0), for runs without it.
  bool primary_in_prediction = true;
  TerminalKind terminal = TerminalKind::kNone;
  Architecture architecture = Architecture::kCentralised;
  CoordinationSettings coordination;  ///< used with Architecture::kDistributed
  /// Throws InputError naming the first setting that breaks a rule of read_mpc_config (the
  /// regions are named 1..N here, as the settings carry no names).
  void Validate() const;
};

struct MpcConfig {
  MpcSettings mpc;                      ///< q_diag and r_diag in the reduced model's region order
  observer::ObserverSettings observer;  ///< Q = q_scale I, R = r_scale I
  qp::QpSettings qp;
  std::string file, hash;
  /// Throws InputError naming the file (or "MPC settings"), the setting, its value and the rule,
  /// if a setting breaks a rule of read_mpc_config or q_diag/r_diag do not have one entry per
  /// region.
  void Validate(const std::vector<std::string>& region_names) const;
};

/// Which keys a settings object must have.
enum class SettingsKeys {
  kOptional,  ///< keys absent keep config's values (an ffr.mpc/1 file)
  kRequired,  ///< every key present (the resolved settings in controller.json)
};

/// Reads the settings object `object` for a model with `region_names` into `config`, checking
/// every rule; complaints name the file, the JSON pointer, the value and what was expected.
/// Unknown keys are refused ("schema" is allowed with kOptional, "note" always).
void read_mpc_config(const io::JsonView& object, const std::vector<std::string>& region_names,
                     SettingsKeys keys, MpcConfig& config);

/// Reads and validates the ffr.mpc/1 file `path` for a model with `region_names` (in the
/// model's order).
MpcConfig load_mpc_config(const std::string& path, const std::vector<std::string>& region_names);

/// The settings as written into controller.json (the resolved values, region by region).
nlohmann::json mpc_config_to_json(const MpcConfig& config,
                                  const std::vector<std::string>& region_names);

}  // namespace ffr::mpc
