#pragma once
/// @file deadband.hpp
/// The deadband on primary regulation with hysteresis, and the loop it makes piecewise affine
/// (paper Remark 3; docs/closed_loop.md §6). Remark 3 hand-over.
///
/// The primary filters of region i take e_i instead of −Δf_i:
///
///   engaged, step type:      e_i = −Δf_i
///   engaged, non-step type:  e_i = −(Δf_i − s_i b)      (s_i = sign of Δf_i at engagement)
///   disengaged:              e_i = 0
///
/// A region disengages when s_i Δf_i falls to b, and re-engages when |Δf_i| reaches b + h, no
/// sooner than `min_dwell` after it disengaged (the dwell's end is a breakpoint). The loop is
/// then X' = (A_open − Σ_engaged E_i e_{f,i}ᵀ) X + B f + Σ_engaged E_i c_i, with A_open the loop
/// with every primary input cut, E_i the loop's response to a unit e_i (the filters' input, and
/// the feed-through D_i into the plant and into the observer's μ), e_{f,i} the unit vector of
/// Δf_i's state and c_i = s_i b (non-step) or 0 (step). Between breakpoints each mode is
/// propagated exactly by a zero-order hold; a band crossing seen at the end of an interval is
/// located by regula falsi (Illinois) on the exact solution to kCrossingToleranceS.
#include <Eigen/Core>
#include <map>
#include <utility>
#include <vector>

namespace ffr::closedloop {

/// Crossings are located to this time (s): far below the 0.01 s metrics grid and the 0.2 s moves.
inline constexpr double kCrossingToleranceS = 1e-10;

/// The static deadband of half-width `band` (no hysteresis), for reference: step type 0 for
/// |x| < b and x outside; non-step 0 inside and x − sign(x) b outside.
double deadband_value(double x, double band, bool step);

struct DeadbandParameters {
  double band = 0.0, hysteresis = 0.0;  ///< b, h in the unit of the frequency states (pu)
  double min_dwell_s = 0.0;
  bool step = true;
};

/// One switch of one region (for the record and the tests).
struct DeadbandSwitch {
  double t_s;
  int region;
  bool engaged;  ///< true: re-engaged; false: disengaged (or switched off by the supervisor)
};

class SwitchedLoop {
 public:
  /// @param A_open     the loop with every primary input cut
  /// @param B_forcing  the loop's constant inputs f (e.g. [B_d, B_u])
  /// @param E          column i: the loop's response to a unit primary input e_i
  /// @param frequency_states  Δf_i's index in X per region
  /// Every region starts disengaged (X = 0 is inside the band), except with b = h = 0, where the
  /// deadband is the identity and every region is engaged for good.
  SwitchedLoop(Eigen::MatrixXd A_open, Eigen::MatrixXd B_forcing, Eigen::MatrixXd E,
               std::vector<int> frequency_states, DeadbandParameters parameters);
  /// X from `now` to `next` with the forcing f constant, switching where the band is crossed.
  void advance(double now, double next, const Eigen::VectorXd& f, Eigen::VectorXd& X);
  /// Applies the switches due at `now` with X as it is (a dwell that ended, an X that jumped).
  void settle(double now, const Eigen::VectorXd& X);
  /// e per region in the current mode.
  Eigen::VectorXd primary_input(const Eigen::VectorXd& X) const;
  /// The supervisor's command: every region disengaged for good (no more switching).
  void switch_off(double now);
  bool engaged(int region) const { return engaged_[static_cast<std::size_t>(region)]; }
  const std::vector<DeadbandSwitch>& switches() const { return switches_; }

 private:
  struct Mode {
    Eigen::MatrixXd A;                    // A_open − Σ E_i e_{f,i}ᵀ over the engaged regions
    std::vector<std::pair<double, std::pair<Eigen::MatrixXd, Eigen::MatrixXd>>> zoh;  // τ, (Φ, Γ)
  };
  Mode& mode();
  void propagate(Mode& m, double tau, const Eigen::VectorXd& in, const Eigen::VectorXd& X0,
                 Eigen::VectorXd& X1, bool cache);
  Eigen::VectorXd inputs(const Eigen::VectorXd& f) const;  // [f; engaged_i c_i]
  double guard(int i, const Eigen::VectorXd& X, double t) const;  // > 0: region i must switch
  void flip(int i, double t, const Eigen::VectorXd& X);

  Eigen::MatrixXd A_open_, B_, E_;
  std::vector<int> fs_;
  DeadbandParameters p_;
  bool frozen_ = false;
  std::vector<bool> engaged_;
  std::vector<double> sign_, off_since_;
  std::map<std::vector<bool>, Mode> modes_;
  std::vector<DeadbandSwitch> switches_;
};

}  // namespace ffr::closedloop
