#pragma once
/// @file gas_rowen.hpp
/// Heavy-duty gas turbine after W. I. Rowen, "Simplified mathematical representations of heavy
/// duty gas turbines", ASME J. Eng. Power, 1983; linearised about the operating point with the
/// limits (min/max fuel, temperature control, acceleration) inactive, the combustor and exhaust
/// delays dropped, the speed term of the torque function dropped and no fuel-flow feedback
/// (K_F = 0). Four states (paper Appendix A): governor command, fuel valve, fuel flow (gas volume),
/// compressor discharge.
///
///   ΔP_m(s) = W (X s + 1)/(Y s + Z) · K3 · a/(b s + c) · 1/(T_F s + 1) · 1/(T_CD s + 1) · k_T ·
///   e(s)
///
/// with e = -Δf and k_T the torque gain (1.3 in f2 = 1.3 (W_f2 - 0.23) + ...).
/// Static gain W K3 a k_T / (Z c) (25 · 0.77 · 1.3 = 25.025 with the defaults: about 4 % droop).
#include "model/turbine_model.hpp"

namespace ffr::model {

class GasRowen final : public TurbineModel {
 public:
  std::string name() const override { return "gas_rowen"; }
  std::string description() const override;
  const std::vector<ParameterSpec>& parameters() const override;
  TurbineBlock block(const ParameterValues& p) const override;
  double static_gain(const ParameterValues& p) const override;
  std::complex<double> transfer_function(const ParameterValues& p,
                                         std::complex<double> s) const override;
};

}  // namespace ffr::model
