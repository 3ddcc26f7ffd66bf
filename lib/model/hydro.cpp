#include "model/hydro.hpp"

namespace ffr::model {

std::string Hydro::description() const {
  return "(1/R_p)(1+T_R s)/(1+T_R R_t/R_p s) * 1/(1+T_G s) * (1-T_W s)/(1+0.5 T_W s)";
}

const std::vector<ParameterSpec>& Hydro::parameters() const {
  static const std::vector<ParameterSpec> specs = {
      {"r_p_pu", "pu", 0.05, io::Range::closed(1e-3, 1e4), "permanent droop R_p", true},
      {"r_t_pu", "pu", 0.38, io::Range::closed(1e-3, 1e4), "transient droop R_t", true},
      {"t_r_s", "s", 5.0, io::Range::closed(1e-3, 1e4), "reset time T_R"},
      {"t_g_s", "s", 0.2, io::Range::closed(1e-3, 1e4), "gate servo time constant T_G"},
      {"t_w_s", "s", 1.0, io::Range::closed(1e-3, 1e4), "water starting time T_W"},
  };
  return specs;
}

// Realisation, with tau = T_R R_t / R_p and q = e / R_p:
//   (1 + T_R s)/(1 + tau s) = T_R/tau + (1 - T_R/tau)/(1 + tau s)
//   tau x_d' = -x_d + q,           c = (T_R/tau) q + (1 - T_R/tau) x_d   (gate command)
//   T_G x_g' = -x_g + c                                                    (gate)
//   (1 - T_W s)/(1 + T_W s/2) = -2 + 3/(1 + T_W s/2)
//   (T_W/2) x_w' = -x_w + x_g,     ΔP_m = -2 x_g + 3 x_w                  (water column)
TurbineBlock Hydro::block(const ParameterValues& p) const {
  const double rp = p.at("r_p_pu"), rt = p.at("r_t_pu"), tr = p.at("t_r_s"), tg = p.at("t_g_s"),
               tw = p.at("t_w_s");
  const double tau = tr * rt / rp;
  const double direct = tr / tau;
  TurbineBlock b;
  b.A = Eigen::MatrixXd::Zero(3, 3);
  b.B = Eigen::VectorXd::Zero(3);
  b.A(0, 0) = -1.0 / tau;
  b.B(0) = 1.0 / (tau * rp);
  b.A(1, 0) = (1.0 - direct) / tg;
  b.A(1, 1) = -1.0 / tg;
  b.B(1) = direct / (rp * tg);
  b.A(2, 1) = 2.0 / tw;
  b.A(2, 2) = -2.0 / tw;
  b.C = Eigen::RowVectorXd::Zero(3);
  b.C(1) = -2.0;
  b.C(2) = 3.0;
  b.state_names = {"transient_droop", "gate", "water_column"};
  return b;
}

double Hydro::static_gain(const ParameterValues& p) const { return 1.0 / p.at("r_p_pu"); }

std::complex<double> Hydro::transfer_function(const ParameterValues& p,
                                              std::complex<double> s) const {
  const double rp = p.at("r_p_pu"), rt = p.at("r_t_pu"), tr = p.at("t_r_s"), tg = p.at("t_g_s"),
               tw = p.at("t_w_s");
  return (1.0 / rp) * (1.0 + tr * s) / (1.0 + tr * rt / rp * s) / (1.0 + tg * s) * (1.0 - tw * s) /
         (1.0 + 0.5 * tw * s);
}

}  // namespace ffr::model
