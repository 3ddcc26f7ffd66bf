// Loader and validator of `ffr.grid/1` (docs/grid.md). Every check names the file, the JSON
// pointer, the value and what was expected, on one line (io::JsonView).
#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>

#include "io/csv.hpp"
#include "io/hash.hpp"
#include "model/grid.hpp"

namespace ffr::model {
namespace {

using io::JsonView;
using io::Range;

constexpr const char* kSchema = "ffr.grid/1";

// Physical ranges (docs/grid.md §1, "Physical ranges"): every capacity 1 kW to 10 TW, or 0 where
// a 0 means "none"; nothing that reaches the model's matrices as a divisor can be a denormal.
constexpr double kMinCapacityGw = 1e-6;  // 1 kW
constexpr double kMaxCapacityGw = 1e4;   // 10 TW
constexpr double kMinInertiaS = 1e-2;
constexpr double kMaxInertiaS = 100.0;
constexpr double kMinLimitPu = 1e-6;
constexpr double kMaxLimitPu = 100.0;
constexpr double kMinIncidentPu = 1e-6;

// The grid code's ranges (docs/grid.md, "Grid code"): RoCoF limits from 1 mHz/s to 100 Hz/s,
// windows from 10 ms (one cycle at 100 Hz) to 10 s, recovery within a day.
constexpr double kMinRocofHzPerS = 1e-3, kMaxRocofHzPerS = 100.0;
constexpr double kMinRocofWindowS = 0.01, kMaxRocofWindowS = 10.0;
constexpr double kMinRecoveryS = 1.0, kMaxRecoveryS = 86400.0;

// The grid-code block (or its defaults) and the UFLS threshold (in the block, or at the top
// level as before the block existed; not both).
GridCode read_grid_code(const JsonView& root, double f0) {
  GridCode c;
  auto block = root.find("grid_code");
  if (block) {
    block->expect_object({"source", "ufls_threshold_hz", "over_frequency_threshold_hz",
                          "rocof_limit_hz_per_s", "rocof_window_s", "recovery_band_hz",
                          "recovery_time_s"});
    c.source = block->string_or("source", "", "a string (where the values come from)");
  }
  const std::string ufls_expected = "a number in (0, f0_hz), Hz";
  auto top = root.find("ufls_threshold_hz");
  auto inner = block ? block->find("ufls_threshold_hz") : std::nullopt;
  if (top && inner) {
    top->fail_message("the UFLS threshold is given twice (here and in /grid_code/"
                      "ufls_threshold_hz); expected it once, in the grid_code block");
  }
  if (!top && !inner) {
    (block ? *block : root).at("ufls_threshold_hz", ufls_expected);  // throws: missing
  }
  const JsonView& u = top ? *top : *inner;
  c.ufls_threshold_hz = u.as_number(Range::open(0.0, f0), "Hz, below f0_hz");
  const double under = f0 - c.ufls_threshold_hz;

  auto number = [&](const char* key, double fallback, Range range, const std::string& unit) {
    if (block && block->has(key)) return block->number(key, range, unit);
    c.defaulted.push_back(key);
    return fallback;
  };
  c.over_frequency_threshold_hz =
      number("over_frequency_threshold_hz", f0 + under, Range::open(f0, 2.0 * f0),
             "Hz, above f0_hz");
  c.rocof_limit_hz_per_s = number("rocof_limit_hz_per_s", 1.0,
                                  Range::closed(kMinRocofHzPerS, kMaxRocofHzPerS), "Hz/s");
  c.rocof_window_s =
      number("rocof_window_s", 0.5, Range::closed(kMinRocofWindowS, kMaxRocofWindowS), "s");
  const double over = c.over_frequency_threshold_hz - f0;
  // Rounded to 1 nHz, so that the message quotes 0.8 rather than 0.7999999999999972.
  const double band_max = std::round(std::min(under, over) * 1e9) / 1e9;
  c.recovery_band_hz = number("recovery_band_hz", std::min(0.05, band_max),
                              Range::open_closed(0.0, band_max),
                              "Hz, at most the smaller distance from f0_hz to the UFLS and the "
                              "over-frequency thresholds");
  c.recovery_time_s =
      number("recovery_time_s", 900.0, Range::closed(kMinRecoveryS, kMaxRecoveryS), "s");
  return c;
}

// A capacity that may be 0 ("none": a unit that is off, no IBR) or else in [1 kW, 10 TW].
double capacity_or_zero(const JsonView& v, const std::string& key, double fallback) {
  const Range range = Range::closed(kMinCapacityGw, kMaxCapacityGw);
  const std::string expected = "0 or a number " + range.describe() + " (GW)";
  auto x = v.find(key);
  if (!x) {
    if (fallback < 0) v.at(key, expected);  // required: throws "missing required key"
    return fallback;
  }
  if (x->json().is_number() && x->json().get<double>() == 0.0) return 0.0;
  if (!x->json().is_number() || !range.contains(x->json().get<double>())) x->fail(expected);
  return x->json().get<double>();
}

std::string list_of(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + ("\"" + s + "\"");
  return out;
}

// Reads the parameter keys of `model` present in `obj` into `values` (range-checked).
void read_parameters(const JsonView& obj, const TurbineModel& model, ParameterValues& values) {
  for (const auto& spec : model.parameters()) {
    if (auto v = obj.find(spec.key)) values[spec.key] = v->as_number(spec.range, spec.unit);
  }
}

std::vector<std::string> parameter_keys(const TurbineModel& model) {
  std::vector<std::string> keys;
  for (const auto& spec : model.parameters()) keys.push_back(spec.key);
  return keys;
}

struct ParameterSet {
  const TurbineModel* model;
  ParameterValues values;
};

std::map<std::string, ParameterSet> read_parameter_sets(const JsonView& root) {
  std::map<std::string, ParameterSet> sets;
  auto v = root.find("turbine_parameter_sets");
  if (!v) return sets;
  if (!v->json().is_object()) v->fail("an object of named turbine parameter sets");
  for (auto it = v->json().begin(); it != v->json().end(); ++it) {
    JsonView set = *v->find(it.key());
    if (it.key() == "note") {
      set.as_string("a string (a free-text note)");
      continue;
    }
    if (!io::is_valid_name(it.key())) {
      set.fail_message("parameter set name " + io::show_value(io::Json(it.key())) + " is not " +
                       io::kNameRule);
    }
    if (!set.json().is_object()) set.fail("an object with \"model\" and its parameters");
    const std::string what = "one of " + list_of(turbine_model_names());
    JsonView model_view = set.at("model", "the turbine model: " + what);
    const TurbineModel* model = find_turbine_model(model_view.as_string(what));
    if (!model) model_view.fail(what);
    std::vector<std::string> allowed = parameter_keys(*model);
    allowed.push_back("model");
    allowed.push_back("source");
    set.expect_object(allowed);
    if (set.has("source")) set.find("source")->as_string("a string (where the values come from)");
    ParameterSet ps{model, default_parameters(*model)};
    read_parameters(set, *model, ps.values);
    if (std::string bad = model->check(ps.values); !bad.empty()) set.fail_message(bad);
    sets.emplace(it.key(), std::move(ps));
  }
  return sets;
}

Unit read_unit(const JsonView& uv, const std::map<std::string, ParameterSet>& sets) {
  uv.expect_object(
      {"name", "type", "capacity_gw", "inertia_h_s", "parameter_set", "parameters", "governor"});
  Unit u;
  if (uv.has("name")) u.name = uv.name("name");
  std::vector<std::string> type_names;
  for (const auto& t : unit_types()) type_names.push_back(t.name);
  const std::string what = "a unit type: one of " + list_of(type_names);
  JsonView type_view = uv.at("type", what);
  u.type = type_view.as_string(what);
  const UnitType* type = find_unit_type(u.type);
  if (!type) type_view.fail(what);
  u.model = type->model;
  const TurbineModel& model = *find_turbine_model(type->model);
  u.capacity_gw = capacity_or_zero(uv, "capacity_gw", -1.0);
  u.inertia_h_s = uv.number("inertia_h_s", Range::closed(kMinInertiaS, kMaxInertiaS), "s");
  u.governor = uv.boolean_or("governor", true);
  u.parameters = default_parameters(model);
  if (auto ps = uv.find("parameter_set")) {
    std::vector<std::string> names;
    for (const auto& [n, s] : sets) {
      if (s.model == &model) names.push_back(n);
    }
    std::string expected_set =
        "the name of a turbine_parameter_sets entry with model \"" + model.name() + "\"" +
        (names.empty() ? std::string(" (none defined)") : " (" + list_of(names) + ")");
    u.parameter_set = ps->as_string(expected_set);
    auto it = sets.find(u.parameter_set);
    if (it == sets.end() || it->second.model != &model) ps->fail(expected_set);
    u.parameters = it->second.values;
  }
  if (auto ov = uv.find("parameters")) {
    ov->expect_object(parameter_keys(model));
    read_parameters(*ov, model, u.parameters);
    if (std::string bad = model.check(u.parameters); !bad.empty()) ov->fail_message(bad);
  }
  return u;
}

// A region or tie-line name appears in the output tables' column names in its column form
// (io::column_name_part: every character but letters, digits and '_' as '_'; docs/outputs.md §1):
// two names of one kind with the same column form, or a name too long for a MATLAB identifier
// once decorated, are refused. `seen` maps the column forms met so far to their names.
void check_column_name(const JsonView& where, const char* kind, const std::string& name,
                       std::map<std::string, std::string>& seen) {
  if (name.size() > io::kMaxColumnNamePart) {
    where.fail_message(std::string(kind) + " name \"" + name + "\" has " +
                       std::to_string(name.size()) + " characters; expected at most " +
                       std::to_string(io::kMaxColumnNamePart) +
                       " (its output columns, such as df_<name>_without_ibr_hz, must stay within " +
                       std::to_string(io::kMaxColumnNameLength) +
                       " characters; a tie-line named from-to by default can be given a shorter "
                       "\"name\")");
  }
  const std::string part = io::column_name_part(name);
  auto [it, inserted] = seen.emplace(part, name);
  if (!inserted) {
    where.fail_message(std::string(kind) + " name \"" + name + "\" has the column form \"" +
                       part + "\", as " + kind + " \"" + it->second +
                       "\" has; expected names that stay distinct when every character but "
                       "letters, digits and '_' becomes '_' (the output columns' form)");
  }
}

Region read_region(const JsonView& rv, const std::map<std::string, ParameterSet>& sets) {
  rv.expect_object(
      {"name", "damping_pu", "ibr_capacity_gw", "units", "dimensioning_incident_pu", "reference"});
  Region r;
  r.name = rv.name("name");
  r.damping_pu = rv.number("damping_pu", Range::closed(0.0, 1e3), "pu on the region base");
  r.ibr_capacity_gw = capacity_or_zero(rv, "ibr_capacity_gw", 0.0);
  JsonView units = rv.at("units", "an array of synchronous units");
  units.expect_array(1, "a non-empty array of synchronous units");
  std::set<std::string> unit_names;
  for (std::size_t k = 0; k < units.size(); ++k) {
    r.units.push_back(read_unit(units.element(k), sets));
    const std::string& unit_name = r.units.back().name;
    if (!unit_name.empty() && !unit_names.insert(unit_name).second) {
      units.element(k).find("name")->fail("a unit name not used before in this region (duplicate)");
    }
  }
  double sh = 0.0;
  for (const auto& u : r.units) sh += u.capacity_gw * u.inertia_h_s;
  if (!(sh > 0.0)) {
    units.fail_message("region \"" + r.name +
                       "\" has no synchronous unit with capacity_gw > 0; expected at least one "
                       "(the swing equation needs inertia H_i > 0)");
  }
  bool any_governor = false;
  for (const auto& u : r.units) any_governor = any_governor || (u.governor && u.capacity_gw > 0.0);
  if (r.damping_pu == 0.0 && !any_governor) {
    rv.fail_message("region \"" + r.name +
                    "\" has no frequency response (damping_pu = 0 and no "
                    "unit with a governor and capacity_gw > 0); expected damping_pu > 0 or a "
                    "governor (without either its frequency drifts without bound)");
  }
  if (auto inc = rv.find("dimensioning_incident_pu")) {
    r.dimensioning_incident_pu = inc->as_number(
        Range::closed(kMinIncidentPu, 1.0),
        "pu of the region base S_T, the magnitude of the largest credible loss");
    r.dimensioning_incident_given = true;
  } else {
    // N-1: the loss of the largest single unit. A unit of the grid file may be an aggregated
    // fleet (KSA's are): such a grid gives its incidents explicitly (docs/grid.md).
    double largest = 0.0;
    for (const auto& u : r.units) largest = std::max(largest, u.capacity_gw);
    r.dimensioning_incident_pu = std::min(1.0, largest / r.base_gw());
  }
  if (auto ref = rv.find("reference")) {
    ref->expect_object({"inertia_h_s", "source"});
    if (ref->has("inertia_h_s")) {
      r.reference_inertia_h_s =
          ref->number("inertia_h_s", Range::closed(kMinInertiaS, kMaxInertiaS), "s");
    }
    r.reference_source = ref->string_or("source", "", "a string (where the values come from)");
  }
  return r;
}

void check_connected(const Grid& g, const JsonView& root) {
  const std::size_t n = g.regions.size();
  std::vector<std::vector<std::size_t>> adj(n);
  for (const auto& t : g.tie_lines) {
    adj[t.from_index].push_back(t.to_index);
    adj[t.to_index].push_back(t.from_index);
  }
  std::vector<bool> seen(n, false);
  std::queue<std::size_t> q;
  q.push(0);
  seen[0] = true;
  while (!q.empty()) {
    std::size_t i = q.front();
    q.pop();
    for (std::size_t j : adj[i]) {
      if (!seen[j]) {
        seen[j] = true;
        q.push(j);
      }
    }
  }
  std::vector<std::string> unreached;
  for (std::size_t i = 0; i < n; ++i) {
    if (!seen[i]) unreached.push_back(g.regions[i].name);
  }
  if (!unreached.empty()) {
    std::string at = root.has("tie_lines") ? "/tie_lines" : "/";
    throw InputError(root.file() + ": " + at + ": the grid is not connected: " +
                     list_of(unreached) + " cannot be reached from \"" + g.regions[0].name +
                     "\"; expected tie-lines that join every region" +
                     io::origin_note(root.origins(), at == "/" ? "" : at));
  }
}

}  // namespace

Grid parse_grid(const io::Json& document, const std::string& origin,
                const io::Origins* origins) {
  JsonView root(document, origin, "", origins);
  // The schema first, so that a file of another kind is named as such.
  JsonView schema = root.at("schema", "\"" + std::string(kSchema) + "\"");
  if (schema.as_string("\"" + std::string(kSchema) + "\"") != kSchema) {
    schema.fail("\"" + std::string(kSchema) + "\"");
  }
  root.expect_object({"schema", "name", "description", "f0_hz", "system_base_gw",
                      "ufls_threshold_hz", "grid_code", "tie_line_model", "turbine_parameter_sets", "regions",
                      "tie_lines"});
  Grid g;
  g.source_file = origin;
  g.name = root.name("name");
  g.description = root.string_or("description", "", "a string");
  g.f0_hz = root.number("f0_hz", Range::closed(1.0, 1000.0), "Hz");
  g.grid_code = read_grid_code(root, g.f0_hz);
  g.ufls_threshold_hz = g.grid_code.ufls_threshold_hz;
  if (auto tm = root.find("tie_line_model")) {
    tm->expect_object({"synchronizing_angle_deg", "frequency_unit", "default_limit_pu"});
    g.synchronizing_angle_deg =
        tm->number_or("synchronizing_angle_deg", 30.0, Range::open(0.0, 90.0), "degrees");
    g.tie_frequency_unit = tm->choice_or("frequency_unit", "pu", {"pu", "hz"});
  }
  const double default_limit =
      root.find("tie_line_model")
          ? root.find("tie_line_model")
                ->number_or("default_limit_pu", 0.2, Range::closed(kMinLimitPu, kMaxLimitPu),
                            "pu of system_base_gw")
          : 0.2;

  const auto sets = read_parameter_sets(root);

  JsonView regions = root.at("regions", "a non-empty array of regions");
  regions.expect_array(1, "a non-empty array of regions");
  std::set<std::string> region_names;
  std::map<std::string, std::string> column_parts;  // column form -> the region name
  for (std::size_t i = 0; i < regions.size(); ++i) {
    JsonView rv = regions.element(i);
    Region r = read_region(rv, sets);
    if (!region_names.insert(r.name).second) {
      rv.find("name")->fail("a region name not used before (duplicate)");
    }
    check_column_name(*rv.find("name"), "region", r.name, column_parts);
    g.regions.push_back(std::move(r));
  }

  double total = 0.0;
  for (const auto& r : g.regions) total += r.base_gw();
  g.system_base_gw =
      root.number_or("system_base_gw", total, Range::closed(kMinCapacityGw, 1e6), "GW");

  if (auto tl = root.find("tie_lines")) {
    tl->expect_array(0, "an array of tie-lines");
    std::set<std::string> line_names;
    std::map<std::string, std::string> line_columns;
    for (std::size_t k = 0; k < tl->size(); ++k) {
      JsonView lv = tl->element(k);
      lv.expect_object(
          {"name", "from", "to", "capacity_gw", "synchronizing_coefficient_gw", "limit_pu"});
      TieLine t;
      const std::string what = "the name of a region (" + [&] {
        std::vector<std::string> v(region_names.begin(), region_names.end());
        return list_of(v);
      }() + ")";
      JsonView from = lv.at("from", what), to = lv.at("to", what);
      t.from = from.as_string(what);
      t.to = to.as_string(what);
      int fi = g.region_index(t.from), ti = g.region_index(t.to);
      if (fi < 0) from.fail(what);
      if (ti < 0) to.fail(what);
      if (fi == ti) to.fail("a region other than \"from\" (a tie-line joins two regions)");
      t.from_index = static_cast<std::size_t>(fi);
      t.to_index = static_cast<std::size_t>(ti);
      t.name = lv.has("name") ? lv.name("name") : t.from + "-" + t.to;
      if (!line_names.insert(t.name).second) {
        (lv.has("name") ? *lv.find("name") : lv)
            .fail_message("tie-line name \"" + t.name +
                          "\" is used twice; expected unique names (give \"name\" to parallel "
                          "lines)");
      }
      check_column_name(lv.has("name") ? *lv.find("name") : lv, "tie-line", t.name,
                        line_columns);
      t.capacity_gw =
          lv.number("capacity_gw", Range::closed(kMinCapacityGw, kMaxCapacityGw), "GW");
      if (auto sc = lv.find("synchronizing_coefficient_gw")) {
        t.synchronizing_gw = sc->as_number(Range::closed(kMinCapacityGw, 1e5), "GW per rad");
        t.synchronizing_derived = false;
      } else {
        constexpr double kPi = 3.14159265358979323846;
        t.synchronizing_gw = t.capacity_gw * std::cos(g.synchronizing_angle_deg * kPi / 180.0);
      }
      t.limit_pu = lv.number_or("limit_pu", default_limit,
                                Range::closed(kMinLimitPu, kMaxLimitPu), "pu of system_base_gw");
      g.tie_lines.push_back(std::move(t));
    }
  }
  check_connected(g, root);
  return g;
}

Grid load_grid(const std::string& path) {
  io::Json doc = io::parse_json_file(path);
  Grid g = parse_grid(doc, path);
  g.source_hash = io::file_hash(path);
  return g;
}

}  // namespace ffr::model
