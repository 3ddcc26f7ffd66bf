#pragma once
/// @file hydro.hpp
/// Hydro unit: governor with transient droop compensation, gate servo, and the linearised
/// non-elastic water column (Kundur, Power System Stability and Control, 1994, Secs. 9.1-9.2):
///
///   ΔP_m(s) = (1/R_p) · (1 + T_R s)/(1 + (R_t/R_p) T_R s) · 1/(1 + T_G s) · (1 - T_W s)/(1 + T_W
///   s/2) · e(s)
///
/// with e = -Δf. Static gain 1/R_p; a non-minimum-phase zero at 1/T_W, so a step in e first
/// moves ΔP_m the wrong way: initial slope lim s→∞ s G(s) = -2 / (R_t T_G) < 0.
/// Three states: transient droop, gate, water column.
#include "model/turbine_model.hpp"

namespace ffr::model {

class Hydro final : public TurbineModel {
 public:
  std::string name() const override { return "hydro"; }
  std::string description() const override;
  const std::vector<ParameterSpec>& parameters() const override;
  TurbineBlock block(const ParameterValues& p) const override;
  double static_gain(const ParameterValues& p) const override;
  std::complex<double> transfer_function(const ParameterValues& p,
                                         std::complex<double> s) const override;
};

}  // namespace ffr::model
