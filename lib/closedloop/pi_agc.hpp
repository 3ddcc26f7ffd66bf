#pragma once
/// @file pi_agc.hpp
/// The conventional secondary control baseline: an integral AGC per region (docs/closed_loop.md),
///
///   ACE_i = ΔP_TL,i + β_i Δf_i              (pu of region i's base; Δf in pu)
///   ΔP_TL,i = Σ_l ±P_l S_base / S_T(i)      (+ for lines leaving i, − for lines entering it)
///   u_i = −K_I,i ∫ACE_i dt / λ_i            (dispatched at the SCADA instants, held between)
///
/// u_i is clipped so that the total IBR injection μ_i = u_prim,i + u_i stays in the headroom
/// [−P*, 1 − P*] (pu of the region's IBR rating).
///
/// The set-up (docs/closed_loop.md, "PI-AGC gain rule and stability check"): the gain rule
/// K_I,i = α / (g_i max(T_s, t_peak,i)), with g_i = β_i max_t |Δf_i(t)| per unit power step of the isolated
/// region with its primary control; and the spectral radius of the sampled-data loop (plant,
/// primary, integrators, zero-order hold at T_s, exact discretisation), the tie-line cycles'
/// structural modes at exactly 1 set aside.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/model_builder.hpp"

namespace ffr::sim {
struct ControlSpec;
}

namespace ffr::closedloop {

struct LoopSystem;

/// The rows d/dt ∫ACE = ACE(x) of the loop matrix: writes into A's rows first_row ..
/// first_row + N − 1, columns of the plant states (the model's state order).
/// @param A  at least first_row + N rows and model.num_states() columns
void add_ace_integrators(const model::Model& model, Eigen::Index first_row, Eigen::MatrixXd& A);

/// α of the gain rule: the worst-case loop gain per SCADA period, K_I,i T_s g_i = 1/2.
inline constexpr double kAgcRuleLoopGain = 0.5;
/// The loop is refused when its spectral radius exceeds 1 by more than this: a mode of radius
/// 1 + 1e-6 at a 4 s period grows by e only after 4e6 s (46 days), beyond any run; below it the
/// eigenvalues of the non-normal loop matrix are not resolved better than a few 1e-10.
inline constexpr double kAgcStabilityTolerance = 1e-6;

/// The gain rule's data of one region: g = β_i max_{t ≥ 0} |Δf_i(t)| / |ΔP|, the largest ACE
/// per unit of a held power step, and t_peak, when it is reached.
struct AgcRuleFactor {
  double g = 1.0;
  double peak_time_s = 0.0;
};

/// The rule's data of every region, of region i alone (no tie-lines) with its primary filters
/// (the loop's plant with primary, `loop.plant_A`), by the exact step response on a 0.01 s grid
/// over 0 .. max(120 s, 30 T_s).
std::vector<AgcRuleFactor> agc_rule_factors(const model::Model& model, const LoopSystem& loop,
                                            double period_s);

/// K_I,i = kAgcRuleLoopGain / (g_i max(T_s, t_peak,i)): the integrator sees a dispatch's full
/// effect only after t_peak, so a period shorter than that does not allow a larger gain.
std::vector<double> agc_rule_gains(const std::vector<AgcRuleFactor>& factors, double period_s);

struct AgcStability {
  double spectral_radius = 0.0;  ///< of the sampled loop, structural modes set aside
  int structural_modes = 0;      ///< tie-line cycles (L − N + components): eigenvalues exactly 1
  int idle_integrators = 0;      ///< integrators of regions without IBR (they drive nothing)
  double structural_residual = 0.0;  ///< ‖Wᵀ M − Wᵀ‖ (the structural modes are exact)
  /// The plant with its primary filters alone, e^{A_p T_s}, the same modes set aside.
  double plant_spectral_radius = 0.0;
  bool stable = false;               ///< spectral_radius <= 1 + kAgcStabilityTolerance
};

/// The sampled-data loop X_{k+1} = (Φ − Γ K C_z) X_k of the plant with its primary filters
/// and the ACE integrators (loop.A, loop.B_ibr: the loop must have the AGC block and no
/// observer), Φ = e^{A T_s}, Γ = ∫_0^{T_s} e^{As} ds B_u (exact), the dispatch u_k = −K z_k
/// (K = diag(K_I,i / λ_i), clipping ignored), and its spectral radius on the complement of the
/// tie-line cycles' structural modes (left eigenvectors at exactly 1, which no input moves).
AgcStability agc_stability(const model::Model& model, const LoopSystem& loop,
                           const std::vector<double>& gains, double period_s);

/// What the run's set-up decided: the gains, where they came from, and the loop's stability.
struct AgcSetup {
  std::vector<double> gains;    ///< K_I,i (1/s)
  std::vector<AgcRuleFactor> factors;  ///< the rule's data (whether or not the rule is used)
  bool from_rule = true;
  double period_s = 0.0;
  AgcStability stability;
  bool allow_unstable = false;
};

/// The gains (the scenario's K_I, or the rule's when it gives none or "rule") and the
/// stability check. Throws InputError naming the scenario file, ρ, the gains and the period if
/// the loop is unstable and the scenario does not set `agc.allow_unstable`; with it, warns on
/// stderr and goes on.
AgcSetup set_up_agc(const model::Model& model, const LoopSystem& loop,
                    const sim::ControlSpec& control, const std::string& scenario_file);

class PiAgc {
 public:
  /// @param gains  K_I,i per region (1/s)
  /// @param ibr_share  λ_i per region (a share below 1e-9 is taken as 1e-9)
  PiAgc(std::vector<double> gains, double p_star, std::vector<double> ibr_share);
  /// One gain for every region.
  PiAgc(double integral_gain, double p_star, std::vector<double> ibr_share);
  /// The dispatch: `u` (N) from ∫ACE (N) and the primary output u_prim (N).
  void dispatch(const Eigen::VectorXd& integral_ace, const Eigen::VectorXd& u_primary,
                Eigen::VectorXd& u) const;

 private:
  std::vector<double> gains_;
  double p_star_;
  std::vector<double> ibr_share_;
};

}  // namespace ffr::closedloop
