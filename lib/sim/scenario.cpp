#include "sim/scenario.hpp"

#include <algorithm>
#include <filesystem>

#include "io/hash.hpp"
#include "io/json_reader.hpp"

namespace ffr::sim {

Scenario load_scenario(const std::string& path) {
  using io::JsonView;
  using io::Range;
  io::Json doc = io::parse_json_file(path);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.scenario/1\"";
  if (root.string("schema", schema) != "ffr.scenario/1") root.at("schema", schema).fail(schema);
  root.expect_object(
      {"schema", "name", "description", "grid", "duration_s", "events", "integrator", "output"});
  Scenario s;
  s.source_file = path;
  s.source_hash = io::file_hash(path);
  s.name = root.string("name", "a string");
  root.string_or("description", "", "a string");
  {
    const std::string what = "the path of an ffr.grid/1 file, relative to this file";
    JsonView gv = root.at("grid", what);
    std::filesystem::path p(gv.as_string(what));
    if (p.is_relative()) p = std::filesystem::path(path).parent_path() / p;
    s.grid_path = p.lexically_normal().string();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(s.grid_path, ec)) {
      gv.fail("an existing grid file (resolved to " + s.grid_path +
              (std::filesystem::exists(s.grid_path, ec) ? ", which is not a regular file)"
                                                        : ", which does not exist)"));
    }
  }
  s.duration_s = root.number("duration_s", Range::open_closed(0.0, 1e6), "s");
  if (auto ev = root.find("events")) {
    ev->expect_array(0, "an array of events");
    for (std::size_t k = 0; k < ev->size(); ++k) {
      JsonView e = ev->element(k);
      e.expect_object({"region", "time_s", "magnitude_pu"});
      StepEvent step;
      step.pointer = e.pointer();
      step.region = e.string("region", "the name of a region of the grid");
      step.time_s = e.number("time_s", Range::closed(0.0, s.duration_s), "s, within the run");
      step.magnitude_pu = e.number("magnitude_pu", Range::closed(-1.0, 1.0),
                                   "pu of the region base, generation minus load");
      s.events.push_back(step);
    }
  }
  std::stable_sort(s.events.begin(), s.events.end(),
                   [](const StepEvent& a, const StepEvent& b) { return a.time_s < b.time_s; });
  if (auto in = root.find("integrator")) {
    in->expect_object({"relative_tolerance", "absolute_tolerance", "max_num_steps", "max_step_s"});
    s.integrator.relative_tolerance = in->number_or(
        "relative_tolerance", s.integrator.relative_tolerance, Range::open(0.0, 1.0), "");
    s.integrator.absolute_tolerance = in->number_or(
        "absolute_tolerance", s.integrator.absolute_tolerance, Range::positive(), "pu");
    s.integrator.max_num_steps =
        in->integer_or("max_num_steps", s.integrator.max_num_steps, 1, 1000000000);
    s.integrator.max_step_s =
        in->number_or("max_step_s", s.integrator.max_step_s, Range::nonnegative(), "s, 0: none");
  }
  if (auto out = root.find("output")) {
    out->expect_object({"step_s", "rocof_window_s", "settling_band_fraction"});
    s.output.step_s =
        out->number_or("step_s", s.output.step_s, Range::open_closed(0.0, s.duration_s), "s");
    s.output.rocof_window_s = out->number_or("rocof_window_s", s.output.rocof_window_s,
                                             Range::open_closed(0.0, s.duration_s), "s");
    s.output.settling_band_fraction =
        out->number_or("settling_band_fraction", s.output.settling_band_fraction,
                       Range::open(0.0, 1.0), "fraction of |nadir|");
  }
  const double samples = s.duration_s / s.output.step_s;
  if (samples > 1e7) {
    const std::string expected =
        "at most 1e7 output samples (duration_s / output.step_s = " + format_number(samples) + ")";
    auto out = root.find("output");
    if (out && out->has("step_s")) out->find("step_s")->fail(expected);
    root.find("duration_s")->fail(expected + "; give a larger output.step_s");
  }
  return s;
}

void resolve_events(Scenario& scenario, const std::vector<std::string>& region_names) {
  for (auto& e : scenario.events) {
    e.region_index = -1;
    for (std::size_t i = 0; i < region_names.size(); ++i) {
      if (region_names[i] == e.region) e.region_index = static_cast<int>(i);
    }
    if (e.region_index < 0) {
      std::string list;
      for (const auto& n : region_names) list += (list.empty() ? "" : ", ") + ("\"" + n + "\"");
      throw InputError(scenario.source_file + ": " + e.pointer + "/region: got \"" + e.region +
                       "\"; expected the name of a region of the grid (" + list + ")");
    }
  }
}

}  // namespace ffr::sim
