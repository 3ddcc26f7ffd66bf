#include "sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "io/hash.hpp"
#include "io/json_reader.hpp"

namespace ffr::sim {

namespace {

using io::JsonView;
using io::Range;

std::string resolve_path(const JsonView& v, const std::string& scenario_path,
                         const std::string& what) {
  std::filesystem::path p(v.as_string(what));
  if (p.is_relative()) p = std::filesystem::path(scenario_path).parent_path() / p;
  const std::string out = p.lexically_normal().string();
  if (const std::string why = io::input_file_problem(out); !why.empty())
    v.fail(what + " (resolved to " + out + ", which " + why + ")");
  return out;
}

std::uint64_t seed_of(const JsonView& v) {
  return static_cast<std::uint64_t>(v.integer_or("seed", 1, 0, 9007199254740991LL));
}

void load_disturbances(const JsonView& root, const std::string& path, Scenario& s) {
  if (auto pr = root.find("pseudorandom")) {
    pr->expect_array(0, "an array of pseudorandom step sequences");
    for (std::size_t k = 0; k < pr->size(); ++k) {
      JsonView e = pr->element(k);
      e.expect_object({"region", "start_s", "end_s", "magnitude_pu", "duration_s", "seed"});
      PseudorandomSpec p;
      p.pointer = e.pointer();
      p.region = e.name("region");
      p.start_s = e.number_or("start_s", 0.0, Range::closed(0.0, s.duration_s), "s");
      p.end_s = e.number_or("end_s", s.duration_s, Range::closed(p.start_s, s.duration_s), "s");
      const JsonView m = e.at("magnitude_pu", "[min, max]");
      const JsonView d = e.at("duration_s", "[min, max]");
      auto pair = [](const JsonView& v, Range r, const std::string& unit, double& lo, double& hi) {
        if (!v.json().is_array() || v.size() != 2) v.fail("[min, max] (" + unit + ")");
        lo = v.element(0).as_number(r, unit);
        hi = v.element(1).as_number(r, unit);
        if (lo > hi) v.fail("[min, max] with min <= max");
      };
      pair(m, Range::closed(0.0, 1.0), "pu", p.magnitude_min_pu, p.magnitude_max_pu);
      pair(d, Range::open_closed(0.0, 1e6), "s", p.duration_min_s, p.duration_max_s);
      if ((p.end_s - p.start_s) / p.duration_min_s > 1e6)
        d.fail("durations giving at most 1e6 levels over the run");
      p.seed = seed_of(e);
      s.pseudorandom.push_back(p);
    }
  }
  if (auto nz = root.find("noise")) {
    nz->expect_array(0, "an array of load-noise sources");
    for (std::size_t k = 0; k < nz->size(); ++k) {
      JsonView e = nz->element(k);
      e.expect_object({"region", "variance_pu2", "step_s", "seed"});
      NoiseSpec n;
      n.pointer = e.pointer();
      n.region = e.name("region");
      n.variance_pu2 = e.number("variance_pu2", Range::closed(0.0, 1.0), "pu^2");
      n.step_s = e.number_or("step_s", n.step_s, Range::open_closed(0.0, s.duration_s), "s");
      if (s.duration_s / n.step_s > 1e7) e.at("step_s", "").fail("at most 1e7 noise samples");
      n.seed = seed_of(e);
      s.noise.push_back(n);
    }
  }
  if (auto pf = root.find("profiles")) {
    pf->expect_array(0, "an array of CSV load profiles");
    for (std::size_t k = 0; k < pf->size(); ++k) {
      JsonView e = pf->element(k);
      e.expect_object({"region", "file"});
      ProfileSpec p;
      p.pointer = e.pointer();
      p.region = e.name("region");
      p.file = resolve_path(e.at("file", "a CSV file"), path, "a CSV file with columns t_s,dp_pu");
      read_profile_csv(p);
      s.profiles.push_back(p);
    }
  }
  if (auto gs = root.find("grid_set")) {
    gs->expect_array(0, "an array of {pointer, value}");
    for (std::size_t k = 0; k < gs->size(); ++k) {
      JsonView e = gs->element(k);
      e.expect_object({"pointer", "value"});
      GridSet g;
      g.pointer = e.string("pointer", "a JSON pointer into the grid file, e.g. /regions/0/damping_pu");
      if (g.pointer.empty() || g.pointer[0] != '/')
        e.at("pointer", "").fail("a JSON pointer starting with /");
      const JsonView value = e.at("value", "a JSON value");
      g.value = value.json();
      // Where the value came from: this file, or (a study's edit) what the note names.
      const io::Origin* from = io::find_origin(value.origins(), value.pointer());
      g.source = from ? from->source : path + ": " + value.pointer();
      g.entry_note = e.origin_note();
      s.grid_set.push_back(g);
    }
  }
}

// ---- Remark 3 hand-over (Remark 3): control.deadband and control.handover ----------------------
constexpr double kMaxDeadbandHz = 0.5;  // far beyond any AGC deadband (mHz to tens of mHz)

void load_handover(const JsonView& c, const std::string& path, Scenario& s) {
  ControlSpec& k = s.control;
  if (auto d = c.find("deadband")) {
    d->expect_object({"band_hz", "hysteresis_hz", "min_dwell_s", "type"});
    DeadbandSpec& db = k.deadband;
    db.present = true;
    db.step = d->choice_or("type", "step", {"step", "non_step"}) == "step";
    db.band_hz = d->number("band_hz", Range::closed(0.0, kMaxDeadbandHz), "Hz");
    db.hysteresis_hz = d->number("hysteresis_hz", Range::closed(0.0, kMaxDeadbandHz), "Hz");
    if (db.band_hz > 0.0 && db.hysteresis_hz <= 0.0)
      d->at("hysteresis_hz", "").fail(
          "a number in (0, " + format_number(kMaxDeadbandHz) +
          "] (Hz) with band_hz > 0 (a deadband without hysteresis switches endlessly at its edge)");
    db.min_dwell_s = d->number_or("min_dwell_s", 0.0, Range::closed(0.0, s.duration_s), "s");
    if (!k.primary)
      d->fail_message("a deadband acts on primary regulation; expected control.primary to be the "
                      "path of an ffr.primary/1 file");
    if (k.secondary == Secondary::kPiAgc)
      d->fail_message("a deadband with the PI-AGC is not supported; expected control.secondary "
                      "\"mpc\" or \"none\"");
    if (k.propagator == Propagator::kCvode)
      c.at("propagator", "").fail(
          "\"zoh\" with control.deadband (the switched loop is propagated by the exact "
          "zero-order hold with located band crossings)");
  }
  if (auto h = c.find("handover")) {
    h->expect_object({"controller", "margin_hz", "confirm_instants"});
    HandoverSpec& ho = k.handover;
    ho.present = true;
    ho.controller_path = resolve_path(h->at("controller", "the path of an ffr.controller/1 file"),
                                      path, "the path of an ffr.controller/1 file");
    ho.margin_hz = h->number("margin_hz", Range::closed(0.0, kMaxDeadbandHz), "Hz");
    ho.confirm_instants = static_cast<int>(h->integer_or("confirm_instants", 1, 1, 100));
    if (!k.deadband.present)
      h->fail_message("the hand-over acts at the deadband; expected control.deadband too");
    if (k.secondary != Secondary::kMpc)
      h->fail_message("the hand-over gives the recovery to the MPC; expected control.secondary "
                      "\"mpc\"");
  }
}

void load_control(const JsonView& root, const std::string& path, Scenario& s) {
  auto c = root.find("control");
  if (!c) return;
  c->expect_object({"primary", "secondary", "controller", "first_instant_s", "agc", "qp_backend",
                    "initial_disturbance_pu", "reinitialize_on_event", "propagator",
                    "effort_window_s", "deadband", "handover"});
  ControlSpec& k = s.control;
  k.present = true;
  if (auto p = c->find("primary")) {
    if (p->json().is_boolean() && !p->json().get<bool>()) {
      k.primary = false;
    } else {
      k.primary = true;
      k.primary_path = resolve_path(*p, path, "false, or the path of an ffr.primary/1 file");
    }
  }
  const std::string sec = c->choice_or("secondary", "none", {"none", "mpc", "pi_agc"});
  k.secondary = sec == "mpc" ? Secondary::kMpc : (sec == "pi_agc" ? Secondary::kPiAgc : Secondary::kNone);
  if (auto ctl = c->find("controller"))
    k.controller_path = resolve_path(*ctl, path, "the path of an ffr.controller/1 file");
  if (k.secondary == Secondary::kMpc && k.controller_path.empty())
    c->fail_message("secondary \"mpc\" needs \"controller\": the path of an ffr.controller/1 file");
  k.first_instant_s =
      c->number_or("first_instant_s", k.first_instant_s, Range::closed(0.0, s.duration_s), "s");
  if (auto a = c->find("agc")) {
    a->expect_object({"integral_gain_per_s", "period_s", "allow_unstable"});
    const auto gain = a->find("integral_gain_per_s");
    k.agc_gain_rule = !gain || (gain->json().is_string() && gain->json().get<std::string>() == "rule");
    if (!k.agc_gain_rule) {
      if (!gain->json().is_number())
        gain->fail("a number in (0, 100] (1/s), or \"rule\" (the gain rule of docs/closed_loop.md)");
      k.agc_integral_gain =
          a->number("integral_gain_per_s", Range::open_closed(0.0, 100.0), "1/s");
    }
    k.agc_allow_unstable = a->boolean_or("allow_unstable", false);
    k.agc_period_s = a->number_or("period_s", k.agc_period_s, Range::open_closed(0.0, 1e4), "s");
    if (k.agc_period_s < kMinAgcPeriodS) {
      a->at("period_s", "").fail(
          "at least " + format_number(kMinAgcPeriodS) + " s (the metrics grid step; a dispatch every " +
          format_number(k.agc_period_s) + " s would make " +
          format_number(std::floor(s.duration_s / k.agc_period_s)) + " of them over the " +
          format_number(s.duration_s) + " s run; AGC dispatches every 2-6 s)");
    }
  }
  k.backend = c->choice_or("qp_backend", k.backend, {"goldfarb-idnani", "ipopt"});
  if (auto d = c->find("initial_disturbance_pu")) {
    if (!d->json().is_object()) d->fail("an object: region name -> pu");
    k.initial_disturbance_pointer = d->pointer();
    for (auto it = d->json().begin(); it != d->json().end(); ++it) {
      if (it.key() == "note") continue;
      if (!io::is_valid_name(it.key())) {
        d->fail_message("region " + io::show_value(io::Json(it.key())) + " is not " + io::kNameRule);
      }
      k.initial_disturbance.emplace_back(
          it.key(), d->number(it.key(), Range::closed(-1.0, 1.0), "pu of the region base"));
    }
  }
  if (auto r = c->find("reinitialize_on_event")) {
    if (r->json().is_boolean()) {
      k.reinitialize_on_event = r->json().get<bool>();
    } else {
      r->expect_object({"detector", "fraction", "seed", "threshold_pu"});
      k.reinitialize_on_event = true;
      k.detector = r->choice_or("detector", "oracle", {"oracle", "rocof"}) == "rocof"
                       ? Detector::kRocof
                       : Detector::kOracle;
      k.detector_threshold_pu = r->number_or("threshold_pu", k.detector_threshold_pu,
                                             Range::open_closed(0.0, 1.0), "pu");
      if (auto f = r->find("fraction")) {
        if (!f->json().is_array() || f->size() != 2) f->fail("[min, max] fractions in (0, 2]");
        k.reinit_fraction_min = f->element(0).as_number(Range::open_closed(0.0, 2.0), "");
        k.reinit_fraction_max = f->element(1).as_number(Range::open_closed(0.0, 2.0), "");
        if (k.reinit_fraction_min > k.reinit_fraction_max) f->fail("[min, max] with min <= max");
      }
      k.reinit_seed = seed_of(*r);
    }
  }
  k.propagator = c->choice_or("propagator", "zoh", {"zoh", "cvode"}) == "cvode"
                     ? Propagator::kCvode
                     : Propagator::kZeroOrderHold;
  k.effort_window_s =
      c->number_or("effort_window_s", k.effort_window_s, Range::open_closed(0.0, 1e6), "s");
  load_handover(*c, path, s);
}

// The total disturbance acting on one region at any time is bounded: |Σ steps so far| plus the
// largest pseudorandom level and profile value that may coincide with them, at most
// kMaxTotalDisturbancePu of the region's base S_T (docs/scenario.md). Each event is within
// [-1, 1] on its own; a hundred of them at one instant are not a load step of any grid.
constexpr double kMaxTotalDisturbancePu = 1.0;

void check_total_disturbance(const Scenario& s, const io::Origins* origins) {
  std::vector<std::string> regions;
  for (const auto& e : s.events) regions.push_back(e.region);
  for (const auto& p : s.pseudorandom) regions.push_back(p.region);
  for (const auto& p : s.profiles) regions.push_back(p.region);
  std::sort(regions.begin(), regions.end());
  regions.erase(std::unique(regions.begin(), regions.end()), regions.end());
  const std::string limit = format_number(kMaxTotalDisturbancePu);
  for (const std::string& region : regions) {
    // What may coincide with the steps: the largest pseudorandom level and profile value.
    double other = 0.0;
    std::string other_pointer, other_what;
    for (const auto& p : s.pseudorandom) {
      if (p.region != region) continue;
      other += p.magnitude_max_pu;
      other_pointer = p.pointer;
    }
    for (const auto& p : s.profiles) {
      if (p.region != region) continue;
      double m = 0.0;
      for (double v : p.dp_pu) m = std::max(m, std::abs(v));
      other += m;
      other_pointer = p.pointer;
    }
    if (other > 0.0) other_what = ", and its pseudorandom levels and profile values reach " + format_number(other) + " pu";
    double sum = 0.0;
    bool any_event = false;
    for (std::size_t k = 0; k < s.events.size(); ++k) {
      const StepEvent& e = s.events[k];
      if (e.region != region) continue;
      any_event = true;
      sum += e.magnitude_pu;
      // The sum after every event of this instant (events sorted by time, file order kept).
      bool last_of_instant = true;
      for (std::size_t j = k + 1; j < s.events.size() && s.events[j].time_s == e.time_s; ++j)
        last_of_instant = last_of_instant && s.events[j].region != region;
      if (!last_of_instant || std::abs(sum) + other <= kMaxTotalDisturbancePu) continue;
      throw InputError(s.source_file + ": " + e.pointer + ": the events of region \"" + region +
                       "\" add up to " + format_number(sum) + " pu at t = " +
                       format_number(e.time_s) + " s" + other_what +
                       (other > 0.0 ? ": " + format_number(std::abs(sum) + other) + " pu together" : "") +
                       "; expected a total disturbance of at most " + limit +
                       " pu of the region's base S_T in magnitude at any time" +
                       io::origin_note(origins, e.pointer));
    }
    if (!any_event && other > kMaxTotalDisturbancePu) {
      throw InputError(s.source_file + ": " + other_pointer + ": the pseudorandom levels and profile values of region \"" +
                       region + "\" add up to " + format_number(other) +
                       " pu; expected a total disturbance of at most " + limit +
                       " pu of the region's base S_T in magnitude at any time" +
                       io::origin_note(origins, other_pointer));
    }
  }
}

}  // namespace

void read_profile_csv(ProfileSpec& p) {
  std::istringstream in(io::read_input_file(p.file, "a CSV file with columns t_s,dp_pu"));
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  auto fail = [&](const std::string& what) {
    throw InputError(p.file + ": line " + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      if (line != "t_s,dp_pu") fail("got header \"" + line + "\"; expected \"t_s,dp_pu\"");
      header_seen = true;
      continue;
    }
    const auto comma = line.find(',');
    if (comma == std::string::npos) fail("got \"" + line + "\"; expected t_s,dp_pu");
    char* end = nullptr;
    const std::string a = line.substr(0, comma), b = line.substr(comma + 1);
    const double t = std::strtod(a.c_str(), &end);
    if (end == a.c_str() || *end != '\0' || !std::isfinite(t)) fail("got t_s \"" + a + "\"; expected a finite number");
    const double v = std::strtod(b.c_str(), &end);
    if (end == b.c_str() || *end != '\0' || !std::isfinite(v) || std::abs(v) > 1.0)
      fail("got dp_pu \"" + b + "\"; expected a number in [-1, 1] (pu)");
    if (!p.t_s.empty() && !(t > p.t_s.back())) fail("times must increase");
    p.t_s.push_back(t);
    p.dp_pu.push_back(v);
  }
  if (p.t_s.empty()) throw InputError(p.file + ": no data rows; expected t_s,dp_pu rows");
}

io::Json patched_grid_document(const Scenario& s, io::Origins* origins) {
  io::Json doc = io::parse_json_file(s.grid_path);
  for (std::size_t k = 0; k < s.grid_set.size(); ++k) {
    const GridSet& g = s.grid_set[k];
    const std::string where = s.source_file + ": /grid_set/" + std::to_string(k) + "/pointer";
    // Resolved without nlohmann's json_pointer, which throws its own exceptions on an index
    // beyond size_t ("/regions/99999999999999999999").
    bool invalid = false;
    io::Json* target = io::find_pointer(doc, g.pointer, &invalid);
    if (invalid) {
      throw InputError(where + ": got " + io::show_value(io::Json(g.pointer)) +
                       "; expected a valid JSON pointer (RFC 6901: '~' only as ~0 or ~1)" +
                       g.entry_note);
    }
    if (!target) {
      throw InputError(where + ": got " + io::show_value(io::Json(g.pointer)) +
                       "; expected a field that exists in " + s.grid_path + g.entry_note);
    }
    *target = g.value;
    if (origins) origins->push_back({g.pointer, g.source});
  }
  return doc;
}

Scenario load_scenario(const std::string& path) {
  std::string hash;
  const io::Json doc = io::parse_json_file(path, hash);
  Scenario s = load_scenario_document(doc, path);
  s.source_hash = hash;
  return s;
}

Scenario load_scenario_document(const io::Json& doc, const std::string& path,
                                const io::Origins* origins) {
  JsonView root(doc, path, "", origins);
  const std::string schema = "\"ffr.scenario/1\"";
  if (root.string("schema", schema) != "ffr.scenario/1") root.at("schema", schema).fail(schema);
  root.expect_object({"schema", "name", "description", "grid", "duration_s", "events",
                      "pseudorandom", "noise", "profiles", "grid_set", "control", "integrator",
                      "output"});
  Scenario s;
  s.source_file = path;
  s.source_hash = io::sha256_hex(doc.dump());
  s.name = root.name("name");
  root.string_or("description", "", "a string");
  {
    const std::string what = "the path of an ffr.grid/1 file, relative to this file";
    JsonView gv = root.at("grid", what);
    std::filesystem::path p(gv.as_string(what));
    if (p.is_relative()) p = std::filesystem::path(path).parent_path() / p;
    s.grid_path = p.lexically_normal().string();
    if (const std::string why = io::input_file_problem(s.grid_path); !why.empty())
      gv.fail("an existing grid file (resolved to " + s.grid_path + ", which " + why + ")");
  }
  s.duration_s = root.number("duration_s", Range::open_closed(0.0, 1e6), "s");
  if (auto ev = root.find("events")) {
    ev->expect_array(0, "an array of events");
    for (std::size_t k = 0; k < ev->size(); ++k) {
      JsonView e = ev->element(k);
      e.expect_object({"region", "time_s", "magnitude_pu"});
      StepEvent step;
      step.pointer = e.pointer();
      step.region = e.name("region");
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
                       Range::open(0.0, 1.0), "fraction of the largest excursion max(|min|, |max|) of df");
  }
  load_disturbances(root, path, s);
  check_total_disturbance(s, origins);
  load_control(root, path, s);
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

namespace {
int region_index_or_throw(const Scenario& scenario, const std::string& region,
                          const std::string& pointer, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == region) return static_cast<int>(i);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + ("\"" + n + "\"");
  throw InputError(scenario.source_file + ": " + pointer + "/region: got \"" + region +
                   "\"; expected the name of a region of the grid (" + list + ")");
}
}  // namespace

void resolve_events(Scenario& scenario, const std::vector<std::string>& region_names) {
  for (auto& p : scenario.pseudorandom)
    p.region_index = region_index_or_throw(scenario, p.region, p.pointer, region_names);
  for (auto& n : scenario.noise)
    n.region_index = region_index_or_throw(scenario, n.region, n.pointer, region_names);
  for (auto& p : scenario.profiles)
    p.region_index = region_index_or_throw(scenario, p.region, p.pointer, region_names);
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
