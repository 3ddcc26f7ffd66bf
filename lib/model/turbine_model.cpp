#include "model/turbine_model.hpp"

#include <memory>

#include "model/gas_rowen.hpp"
#include "model/hydro.hpp"
#include "model/steam_reheat.hpp"

namespace ffr::model {
namespace {

const std::vector<std::unique_ptr<TurbineModel>>& registry() {
  static const auto* models = [] {
    auto* v = new std::vector<std::unique_ptr<TurbineModel>>();
    v->push_back(std::make_unique<SteamReheat>());
    v->push_back(std::make_unique<GasRowen>());
    v->push_back(std::make_unique<Hydro>());
    return v;
  }();
  return *models;
}

}  // namespace

const TurbineModel* find_turbine_model(const std::string& name) {
  for (const auto& m : registry()) {
    if (m->name() == name) return m.get();
  }
  return nullptr;
}

std::vector<std::string> turbine_model_names() {
  std::vector<std::string> names;
  for (const auto& m : registry()) names.push_back(m->name());
  return names;
}

const std::vector<UnitType>& unit_types() {
  static const std::vector<UnitType> types = {
      {"steam", "steam_reheat", "steam turbine with reheat (Kundur / Anderson-Mirheydar)"},
      {"gas", "gas_rowen", "heavy-duty gas turbine, Rowen 1983, linearised"},
      {"ccgt", "gas_rowen",
       "combined cycle: its gas-turbine part only (the steam part in sliding pressure does not "
       "respond within the horizon)"},
      {"hydro", "hydro", "hydro with transient droop and a non-elastic water column (Kundur)"},
  };
  return types;
}

const UnitType* find_unit_type(const std::string& name) {
  for (const auto& t : unit_types()) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

ParameterValues default_parameters(const TurbineModel& model) {
  ParameterValues p;
  for (const auto& spec : model.parameters()) p[spec.key] = spec.default_value;
  return p;
}

}  // namespace ffr::model
