#include "model/steam_reheat.hpp"

namespace ffr::model {

std::string SteamReheat::description() const {
  return "(1/R)/(1+T_G s) * 1/(1+T_CH s) * (1+F_HP T_RH s)/(1+T_RH s)";
}

const std::vector<ParameterSpec>& SteamReheat::parameters() const {
  static const std::vector<ParameterSpec> specs = {
      {"r_pu", "pu", 0.05, io::Range::closed(1e-3, 1e4), "governor droop R", true},
      {"t_g_s", "s", 0.2, io::Range::closed(1e-3, 1e4), "governor (valve) time constant T_G"},
      {"t_ch_s", "s", 0.3, io::Range::closed(1e-3, 1e4), "steam chest time constant T_CH"},
      {"t_rh_s", "s", 7.0, io::Range::closed(1e-3, 1e4), "reheater time constant T_RH"},
      {"f_hp", "", 0.3, io::Range::closed(0.0, 1.0), "high-pressure turbine fraction F_HP"},
  };
  return specs;
}

// Realisation: valve x_v, chest x_ch, reheat x_rh.
//   T_G x_v'   = e/R - x_v
//   T_CH x_ch' = x_v - x_ch
//   T_RH x_rh' = x_ch - x_rh
//   ΔP_m = F_HP x_ch + (1 - F_HP) x_rh   [= x_ch (1 + F_HP T_RH s)/(1 + T_RH s)]
TurbineBlock SteamReheat::block(const ParameterValues& p) const {
  const double r = p.at("r_pu"), tg = p.at("t_g_s"), tch = p.at("t_ch_s"), trh = p.at("t_rh_s"),
               fhp = p.at("f_hp");
  TurbineBlock b;
  b.A = Eigen::MatrixXd::Zero(3, 3);
  b.A(0, 0) = -1.0 / tg;
  b.A(1, 0) = 1.0 / tch;
  b.A(1, 1) = -1.0 / tch;
  b.A(2, 1) = 1.0 / trh;
  b.A(2, 2) = -1.0 / trh;
  b.B = Eigen::VectorXd::Zero(3);
  b.B(0) = 1.0 / (r * tg);
  b.C = Eigen::RowVectorXd::Zero(3);
  b.C(1) = fhp;
  b.C(2) = 1.0 - fhp;
  b.state_names = {"valve", "steam_chest", "reheat"};
  return b;
}

double SteamReheat::static_gain(const ParameterValues& p) const { return 1.0 / p.at("r_pu"); }

std::complex<double> SteamReheat::transfer_function(const ParameterValues& p,
                                                    std::complex<double> s) const {
  const double r = p.at("r_pu"), tg = p.at("t_g_s"), tch = p.at("t_ch_s"), trh = p.at("t_rh_s"),
               fhp = p.at("f_hp");
  return (1.0 / r) / (1.0 + tg * s) / (1.0 + tch * s) * (1.0 + fhp * trh * s) / (1.0 + trh * s);
}

}  // namespace ffr::model
