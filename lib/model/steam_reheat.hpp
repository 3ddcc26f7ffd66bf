#pragma once
/// @file steam_reheat.hpp
/// Steam turbine with reheat and its speed governor (Kundur, Power System Stability and Control,
/// 1994, Sec. 9.1; Anderson & Mirheydar 1990), three states: valve, steam chest, reheat.
///
///   ΔP_m(s) = (1/R) · 1/(1 + T_G s) · 1/(1 + T_CH s) · (1 + F_HP T_RH s)/(1 + T_RH s) · e(s)
///
/// with e = -Δf. Static gain 1/R.
#include "model/turbine_model.hpp"

namespace ffr::model {

class SteamReheat final : public TurbineModel {
 public:
  std::string name() const override { return "steam_reheat"; }
  std::string description() const override;
  const std::vector<ParameterSpec>& parameters() const override;
  TurbineBlock block(const ParameterValues& p) const override;
  double static_gain(const ParameterValues& p) const override;
  std::complex<double> transfer_function(const ParameterValues& p,
                                         std::complex<double> s) const override;
};

}  // namespace ffr::model
