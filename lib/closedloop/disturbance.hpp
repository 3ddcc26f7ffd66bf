#pragma once
/// @file disturbance.hpp
/// The disturbance a scenario applies, and the event detectors that re-initialise the
/// observer's disturbance estimate ΔP̂ when it changes.
///
/// The disturbance ΔP(t) (pu of each region's base, generation minus load) is the sum of the
/// scenario's steps, pseudorandom levels, noise samples and profiles: piecewise constant, so
/// the loop is linear time-invariant between its change times.
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "io/random.hpp"
#include "model/model_builder.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

/// One region's piecewise-constant part: v[k] on [t[k], t[k+1]), 0 before t[0].
struct Piecewise {
  int region = 0;
  std::vector<double> t, v;
  double at(double time) const;
};

struct Disturbance {
  std::vector<Piecewise> parts;
  std::vector<double> change_times;  ///< sorted, distinct
  std::vector<std::pair<double, int>> detectable_events;  ///< (time, region): steps and levels
  /// ΔP at `t` into `d` (sized N by the caller; no allocation).
  void at(double t, Eigen::VectorXd& d) const;
};

/// The scenario's disturbance (its pseudorandom levels and noise drawn from their seeds).
Disturbance build_disturbance(const sim::Scenario& scenario);

/// Re-initialises ΔP̂ on events (scenario control.reinitialize_on_event), with one of two
/// detectors:
///  - oracle: at each detectable event, ΔP̂ of its region := f ΔP, f uniform in
///    [reinit_fraction_min, reinit_fraction_max] from reinit_seed (the paper's 80-90 %);
///  - rocof: a load step makes dΔf_i/dt jump by ΔP_step / 2H_i while every other term of the
///    swing equation is continuous, except the IBR input, whose change is known and cancels:
///    ΔP_step ≈ 2 H_i [Δf_i'(t+) − Δf_i'(t−)] − λ_i Δu_i; a jump of at least
///    detector_threshold_pu is added to ΔP̂_i.
class EventDetector {
 public:
  /// @param plant_B_disturbance  the plant's disturbance input matrix (rows: the plant states)
  EventDetector(const sim::ControlSpec& control, const model::Model& model,
                const Eigen::MatrixXd& plant_B_disturbance, const Disturbance& disturbance);
  /// Applies the events up to `now` (within `tol`) to `dp_hat` (N entries); `dp` and `dp_prev`
  /// are the disturbance in force from now on and before. Returns true if ΔP̂ changed.
  bool apply(double now, double tol, const Eigen::VectorXd& dp, const Eigen::VectorXd& dp_prev,
             Eigen::Ref<Eigen::VectorXd> dp_hat);

 private:
  const sim::ControlSpec& control_;
  const model::Model& model_;
  const Eigen::MatrixXd& plant_B_disturbance_;
  const Disturbance& disturbance_;
  io::SplitMix64 rng_;
  std::size_t next_event_ = 0;
};

}  // namespace ffr::closedloop
