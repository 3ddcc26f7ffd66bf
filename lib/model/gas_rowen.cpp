#include "model/gas_rowen.hpp"

namespace ffr::model {

std::string GasRowen::description() const {
  return "W(Xs+1)/(Ys+Z) * K3 * a/(bs+c) * 1/(T_F s+1) * 1/(T_CD s+1) * k_T";
}

const std::vector<ParameterSpec>& GasRowen::parameters() const {
  static const std::vector<ParameterSpec> specs = {
      {"w", "", 25.0, io::Range::closed(1e-3, 1e4), "governor gain W (1/droop)"},
      {"x_s", "s", 0.0, io::Range::closed(0.0, 1e4), "governor lead time constant X"},
      {"y_s", "s", 0.05, io::Range::closed(1e-3, 1e4), "governor lag time constant Y"},
      {"z", "", 1.0, io::Range::closed(1e-3, 1e4), "governor mode Z (1: droop)"},
      {"k3", "", 0.77, io::Range::closed(1e-3, 1e4), "fuel-demand scale K3"},
      {"a", "", 1.0, io::Range::closed(1e-3, 1e4), "valve positioner a"},
      {"b_s", "s", 0.05, io::Range::closed(1e-3, 1e4), "valve positioner b"},
      {"c", "", 1.0, io::Range::closed(1e-3, 1e4), "valve positioner c"},
      {"t_f_s", "s", 0.4, io::Range::closed(1e-3, 1e4), "fuel system time constant T_F"},
      {"t_cd_s", "s", 0.2, io::Range::closed(1e-3, 1e4),
       "compressor discharge time constant T_CD"},
      {"torque_gain", "", 1.3, io::Range::closed(1e-3, 1e4), "torque/power gain k_T of f2"},
  };
  return specs;
}

// Realisation. The governor W(Xs+1)/(Ys+Z) is split into a direct part and a lag:
//   Y x_1' = -Z x_1 + W e,   g = (W X / Y) e + (1 - X Z / Y) x_1
// (check: g/e = W X/Y + (1 - XZ/Y) W/(Ys+Z) = W (Xs + 1)/(Ys + Z)); with X = 0, g = x_1 is the
// governor command of Appendix A. Then
//   b x_2'    = a K3 g - c x_2        (fuel valve)
//   T_F x_3'  = x_2 - x_3             (fuel / gas volume)
//   T_CD x_4' = x_3 - x_4             (compressor discharge)
//   ΔP_m = k_T x_4
TurbineBlock GasRowen::block(const ParameterValues& p) const {
  const double w = p.at("w"), x = p.at("x_s"), y = p.at("y_s"), z = p.at("z"), k3 = p.at("k3"),
               a = p.at("a"), b = p.at("b_s"), c = p.at("c"), tf = p.at("t_f_s"),
               tcd = p.at("t_cd_s"), kt = p.at("torque_gain");
  TurbineBlock blk;
  blk.A = Eigen::MatrixXd::Zero(4, 4);
  blk.B = Eigen::VectorXd::Zero(4);
  blk.A(0, 0) = -z / y;
  blk.B(0) = w / y;
  const double valve_in = a * k3 / b;
  blk.A(1, 0) = valve_in * (1.0 - x * z / y);
  blk.B(1) = valve_in * w * x / y;
  blk.A(1, 1) = -c / b;
  blk.A(2, 1) = 1.0 / tf;
  blk.A(2, 2) = -1.0 / tf;
  blk.A(3, 2) = 1.0 / tcd;
  blk.A(3, 3) = -1.0 / tcd;
  blk.C = Eigen::RowVectorXd::Zero(4);
  blk.C(3) = kt;
  blk.state_names = {"governor_command", "fuel_valve", "fuel_flow", "compressor_discharge"};
  return blk;
}

double GasRowen::static_gain(const ParameterValues& p) const {
  return p.at("w") * p.at("k3") * p.at("a") * p.at("torque_gain") / (p.at("z") * p.at("c"));
}

std::complex<double> GasRowen::transfer_function(const ParameterValues& p,
                                                 std::complex<double> s) const {
  const double w = p.at("w"), x = p.at("x_s"), y = p.at("y_s"), z = p.at("z"), k3 = p.at("k3"),
               a = p.at("a"), b = p.at("b_s"), c = p.at("c"), tf = p.at("t_f_s"),
               tcd = p.at("t_cd_s"), kt = p.at("torque_gain");
  return w * (x * s + 1.0) / (y * s + z) * k3 * a / (b * s + c) / (tf * s + 1.0) / (tcd * s + 1.0) *
         kt;
}

}  // namespace ffr::model
