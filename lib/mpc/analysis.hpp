#pragma once
/// @file analysis.hpp
/// The analysis of a design (`ffr analyze`, docs/analyze.md): per region the primary loop's gain
/// and phase margins, the closed-loop eigenvalues of the full plant with primary control, the
/// sampled-data certificate of the whole loop (mpc/certificate.hpp), its worst case over plant
/// variations, and the frequency responses of the full and the reduced model.
///
/// The primary loop of region i is broken at the output of its primary controller F_i, the other
/// regions' primary loops closed: L_i(s) = F_i(s) G_i(s), G_i the response of Δf_i (pu) to the
/// region's IBR injection u_i (pu of its rating) on the interconnected full plant with the other
/// regions' F_j in place and F_i removed (negative feedback: u_i = −F_i Δf_i, so 1 + L_i = 0 is
/// the characteristic equation). The isolated region's L_i (the primary design's model) is
/// reported beside it.
#include <Eigen/Core>
#include <complex>
#include <functional>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "model/grid.hpp"
#include "mpc/certificate.hpp"
#include "reduce/reduced_artifact.hpp"

namespace ffr::mpc {

/// g(jω) = c (jωI − A)⁻¹ b + d of a single-input single-output system: A is reduced once to
/// Hessenberg form Q H Qᵀ, then each ω is an O(n²) Hessenberg solve with partial pivoting.
/// at() throws NumericalError if jωI − A is singular (jω an eigenvalue of A).
class SisoResponse {
 public:
  SisoResponse(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::RowVectorXd& c,
               double d);
  std::complex<double> at(double w_rad_s) const;
  Eigen::VectorXcd on(const Eigen::VectorXd& w_rad_s) const;

 private:
  Eigen::MatrixXd H_;
  Eigen::VectorXcd qb_;
  Eigen::RowVectorXcd cq_;
  double d_ = 0.0, scale_ = 1.0;
};

/// g(jω) = c (jωI − A)⁻¹ b + d at every ω of w (rad/s): A is reduced once to Hessenberg form
/// Q H Qᵀ, then each ω is an O(n²) Hessenberg solve with partial pivoting. Throws NumericalError
/// if jωI − A is singular at some ω (jω an eigenvalue of A).
Eigen::VectorXcd frequency_response(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                    const Eigen::RowVectorXd& c, double d,
                                    const Eigen::VectorXd& w);

/// ω_min .. ω_max, `per_decade` points a decade, log-spaced (both ends included).
Eigen::VectorXd log_frequency_grid(double w_min, double w_max, int per_decade);

/// The margins of a loop L(jω) (negative feedback: the closed loop's characteristic equation
/// is 1 + L = 0). Crossings are found on the grid and refined by bisection on the exact L to
/// 1e-12 relative in ω. They are distances to instability of a closed loop that is stable
/// (which the eigenvalues tell, not the margins).
struct LoopMargins {
  std::vector<double> gain_crossovers_rad_s, phase_margins_deg;   ///< each |L| = 1, its PM
  std::vector<double> phase_crossovers_rad_s, gain_margins;       ///< each L < 0 real, 1/|L|
  /// The smallest phase margin and where: at a gain crossover, PM = 180° − |∠L(jω_c)| (∠L in
  /// (−180°, 180°]), the smallest rotation, lag or lead, that puts L(jω_c) on −1. +inf and NaN
  /// when |L| never crosses 1 on the grid.
  double phase_margin_deg = std::numeric_limits<double>::infinity();
  double gain_crossover_rad_s = std::numeric_limits<double>::quiet_NaN();
  /// The gain margin nearest 0 dB (a factor: 1/|L| where L crosses the negative real axis) and
  /// where; +inf and NaN when it never does.
  double gain_margin = std::numeric_limits<double>::infinity();
  double phase_crossover_rad_s = std::numeric_limits<double>::quiet_NaN();
  /// The smallest loop delay τ that puts L(jω_c) e^{−jω_c τ} on −1 at some gain crossover:
  /// min over ω_c of ((∠L + 180°) mod 360°) / ω_c (s).
  double delay_margin_s = std::numeric_limits<double>::infinity();
  Eigen::VectorXd magnitude, phase_deg;  ///< |L| and ∠L unwrapped from the first ω, on the grid
};
LoopMargins loop_margins(const std::function<std::complex<double>(double)>& L,
                         const Eigen::VectorXd& w);

/// A continuous-time eigenvalue with its damping −Re s/|s|, time constant −1/Re s and frequency
/// |Im s|/2π.
struct Mode {
  std::complex<double> s;
  double damping = 1.0, time_constant_s = 0.0, frequency_hz = 0.0;
};
Mode continuous_mode(std::complex<double> s);

struct RegionAnalysis {
  std::string name;
  primary::PrimaryParameters theta;
  LoopMargins interconnected, isolated;
  int open_loop_unstable_poles = 0;  ///< Re λ > 0 of the loop broken at F_i (interconnected)
  Eigen::VectorXcd full, reduced;    ///< ΔP_i → Δf_i of model.A and reduced.A (no IBR control)
};

/// The plant variations of the certificate's sweep: every region's damping D_i set to each of
/// `damping_pu` (empty: the grid's), every unit's inertia H scaled by each of `inertia_scale`.
struct VariationSettings {
  std::vector<double> damping_pu, inertia_scale;
};
struct VariationCase {
  double damping_pu = 0.0;     ///< NaN: the grid's own
  double inertia_scale = 1.0;
  bool nominal = false;        ///< the grid as it is (every D_i the grid's, scale 1)
  ClosedLoopCertificate certificate;
};
/// The grid with the variation applied (each region's damping_pu, each unit's inertia_h_s).
model::Grid vary_grid(const model::Grid& grid, double damping_pu, double inertia_scale);
/// The certificate at every (damping, scale) pair, damping outer; `worst` is the index of the
/// largest spectral radius.
std::vector<VariationCase> certify_variations(const model::Grid& grid,
                                              const primary::PrimaryArtifact* primary,
                                              const Controller& controller,
                                              const VariationSettings& settings, int& worst);

struct AnalysisSettings {
  double w_min_rad_s = 1e-3, w_max_rad_s = 1e2;
  int points_per_decade = 100;
  bool variations = false;
  VariationSettings variation;
};

struct Analysis {
  Eigen::VectorXd w;
  std::vector<RegionAnalysis> regions;
  std::vector<Mode> primary_modes;  ///< the full plant with every F_i, by decreasing Re s
  int primary_zero_modes = 0;       ///< eigenvalues at 0 (tie-line loops), left out of the modes
  bool has_certificate = false;
  ClosedLoopCertificate certificate;
  std::vector<VariationCase> variations;
  int worst_variation = -1;
};

/// Everything above; `controller` null: no certificate and no variations. Throws InputError
/// if the artifacts' regions differ from the grid's.
Analysis analyze(const model::Grid& grid, const primary::PrimaryArtifact& primary,
                 const reduce::ReducedArtifact& reduced, const Controller* controller,
                 const AnalysisSettings& settings);

/// The ffr.analysis/1 document (docs/analyze.md) without its source block.
nlohmann::json analysis_to_json(const Analysis& analysis, const AnalysisSettings& settings);
/// The one-screen summary.
std::string format_analysis(const Analysis& analysis);

}  // namespace ffr::mpc
