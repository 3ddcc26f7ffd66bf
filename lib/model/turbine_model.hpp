#pragma once
/// @file turbine_model.hpp
/// Turbine-governor models. Each is one small, self-contained class (its states, parameters,
/// static gain, closed-form transfer function, validation) in its own file, and one line in the
/// registry of turbine_model.cpp. A unit *type* of the grid description (steam, gas, ccgt,
/// hydro) names the model it uses: CCGT uses the gas (Rowen) model for its gas part only.
///
/// Convention for every block: input e = -Δf (speed error, pu of f0), output ΔP_m in pu of the
/// unit's own rating, so that the region sees κ_m · ΔP_m (paper eq. (12)).
#include <Eigen/Dense>
#include <complex>
#include <map>
#include <string>
#include <vector>

#include "io/json_reader.hpp"

namespace ffr::model {

using ParameterValues = std::map<std::string, double>;

struct ParameterSpec {
  std::string key;       ///< JSON key, with unit suffix (e.g. "t_g_s")
  std::string unit;      ///< "s", "pu", "" (dimensionless)
  double default_value;  ///< typical literature value (see each model's source)
  io::Range range;       ///< admissible values
  std::string meaning;
  /// Aggregation (eq. (23)) averages this parameter's inverse: true for droops, so that the
  /// aggregated machine keeps the units' total static gain Σ κ_m / R_m.
  bool average_inverse = false;
};

/// State-space realisation of a block: x' = A x + B e, ΔP_m = C x.
struct TurbineBlock {
  Eigen::MatrixXd A;                     ///< num_states x num_states
  Eigen::VectorXd B;                     ///< num_states
  Eigen::RowVectorXd C;                  ///< num_states
  std::vector<std::string> state_names;  ///< short names, e.g. "valve"
};

class TurbineModel {
 public:
  virtual ~TurbineModel() = default;
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  virtual const std::vector<ParameterSpec>& parameters() const = 0;
  /// The realisation used in the model. Preconditions: p complete and valid (see check()).
  virtual TurbineBlock block(const ParameterValues& p) const = 0;
  /// G(0) from the parameters in closed form (not from the realisation).
  virtual double static_gain(const ParameterValues& p) const = 0;
  /// G(s) in closed form, the formula the model documents; used to test the realisation.
  virtual std::complex<double> transfer_function(const ParameterValues& p,
                                                 std::complex<double> s) const = 0;
  /// Conditions that involve several parameters; "" when they hold, else the violated one.
  virtual std::string check(const ParameterValues& /*p*/) const { return ""; }
};

/// The model registered under `name` ("steam_reheat", "gas_rowen", "hydro"), or nullptr.
const TurbineModel* find_turbine_model(const std::string& name);
/// Names of all registered models, in registry order.
std::vector<std::string> turbine_model_names();

/// A unit type of the grid description and the model it uses. The registry order is also the
/// order of the aggregated machines' states inside a region (Appendix A: steam, gas, CCGT).
struct UnitType {
  std::string name;
  std::string model;
  std::string description;
};
const std::vector<UnitType>& unit_types();
const UnitType* find_unit_type(const std::string& name);

/// The model's default parameters (its typical values).
ParameterValues default_parameters(const TurbineModel& model);

}  // namespace ffr::model
