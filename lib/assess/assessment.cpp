#include "assess/assessment.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "closedloop/closed_loop.hpp"
#include "closedloop/run_output.hpp"
#include "io/csv.hpp"
#include "io/errors.hpp"
#include "io/hash.hpp"
#include "model/grid.hpp"

namespace ffr::assess {
namespace {

using io::Json;
using io::JsonView;
using io::Range;
namespace fs = std::filesystem;

constexpr double kMinDurationS = 60.0;  // the shortest run (the paper's closed-loop runs)

const char* mode_key(Mode m) {
  return m == Mode::kFull ? "full" : m == Mode::kPrimaryOnly ? "primary-only" : "pi-agc";
}
const char* mode_words(Mode m) {
  return m == Mode::kFull ? "primary + MPC" : m == Mode::kPrimaryOnly ? "primary only" : "primary + PI-AGC";
}

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

bool is_file(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// A path in the assessment file, resolved against its folder; it must be a file.
std::string resolve(const JsonView& v, const std::string& what) {
  fs::path p(v.as_string(what));
  if (p.is_relative()) p = fs::path(v.file()).parent_path() / p;
  const std::string out = absolute(p.string());
  if (!is_file(out)) v.fail(what + " (resolved to " + out + ", which does not exist)");
  return out;
}

// A path given on the command line, resolved against the working directory.
std::string flag_path(const std::string& option, const std::string& p, const std::string& what) {
  const std::string out = absolute(p);
  if (!is_file(out)) throw InputError(option + ": got \"" + p + "\"; expected " + what + " (" + out + " does not exist)");
  return out;
}

std::string num(double v) {
  std::string s;
  io::append_number(s, v);
  return s;
}

std::string fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

Variant parse_variant(const JsonView& v) {
  Variant out;
  std::string mode;
  if (v.json().is_string()) {
    mode = v.as_string("\"full\", \"primary-only\" or \"pi-agc\"");
    out.name = mode;
  } else {
    v.expect_object({"name", "mode", "agc", "required"});
    mode = v.string("mode", "\"full\", \"primary-only\" or \"pi-agc\"");
    out.name = v.has("name") ? v.name("name") : mode;
    if (auto g = v.find("agc")) {
      if (mode != "pi-agc") g->fail_message("\"agc\" belongs to a variant of mode \"pi-agc\"");
      g->expect_object({"integral_gain_per_s", "period_s"});
      out.agc = g->json();
    }
  }
  if (mode == "full") out.mode = Mode::kFull;
  else if (mode == "primary-only") out.mode = Mode::kPrimaryOnly;
  else if (mode == "pi-agc") out.mode = Mode::kPiAgc;
  else (v.json().is_string() ? v : v.at("mode", "")).fail("one of \"full\", \"primary-only\", \"pi-agc\"");
  out.required = out.mode == Mode::kFull;
  if (v.json().is_object()) out.required = v.boolean_or("required", out.required);
  return out;
}

double last_event_s(const Json& doc) {
  double t = 0.0;
  if (doc.contains("events") && doc["events"].is_array())
    for (const auto& e : doc["events"])
      if (e.is_object() && e.contains("time_s") && e["time_s"].is_number())
        t = std::max(t, e["time_s"].get<double>());
  return t;
}

// The run's scenario document: the contingency with the variant's control block.
Json variant_document(const Assessment& a, const Contingency& c, const Variant& v) {
  Json doc = c.scenario;
  Json control = doc.contains("control") && doc["control"].is_object() ? doc["control"] : Json::object();
  for (const char* k : {"agc", "primary", "controller", "secondary"}) control.erase(k);
  control["primary"] = a.primary_path;
  const std::string& ctl = c.controller_path.empty() ? a.controller_path : c.controller_path;
  if (!ctl.empty()) control["controller"] = ctl;
  if (!control.contains("first_instant_s")) control["first_instant_s"] = a.first_instant_s;
  if (v.mode == Mode::kFull) {
    control["secondary"] = "mpc";
  } else if (v.mode == Mode::kPrimaryOnly) {
    control["secondary"] = "none";
  } else {
    control["secondary"] = "pi_agc";
    if (!v.agc.is_null()) control["agc"] = v.agc;
  }
  doc["control"] = control;
  return doc;
}

}  // namespace

Assessment load_assessment(const std::string& path, const Overrides& flags) {
  Assessment a;
  Json doc = Json::object();
  if (!path.empty()) {
    doc = io::parse_json_file(path, a.hash);
    a.file = absolute(path);
  }
  const std::string origin = path.empty() ? "(command line)" : path;
  JsonView root(doc, origin);
  if (!path.empty()) {
    const std::string schema = "\"ffr.assessment/1\"";
    if (!doc.is_object()) root.fail("an ffr.assessment/1 object");
    if (root.string("schema", schema) != "ffr.assessment/1") root.at("schema", schema).fail(schema);
    root.expect_object({"schema", "name", "description", "grid", "primary", "controller", "variants",
                        "incidents", "scenarios", "first_instant_s", "duration_s", "grid_code",
                        "threads", "backend"});
    a.name = root.has("name") ? root.name("name") : fs::path(path).stem().string();
    root.string_or("description", "", "a string");
  } else {
    a.name = "assessment";
  }
  // The frozen artifacts: the flags override the file's.
  auto artifact = [&](const std::string& key, const std::string& flag, const std::string& option,
                      const std::string& what, bool required) {
    if (!flag.empty()) return flag_path(option, flag, what);
    if (auto v = root.find(key)) return resolve(*v, what);
    if (required) {
      if (path.empty()) throw InputError(option + ": required without an assessment file (" + what + ")");
      root.at(key, what);  // throws: missing required key
    }
    return std::string();
  };
  a.grid_path = artifact("grid", flags.grid, "--grid", "an ffr.grid/1 file", true);
  a.primary_path = artifact("primary", flags.primary, "--primary", "an ffr.primary/1 file (design-primary)", true);
  a.controller_path = artifact("controller", flags.controller, "--controller",
                               "an ffr.controller/1 file (design-controller)", false);
  const model::Grid grid = model::load_grid(a.grid_path);

  // The grid code: the grid's, with the assessment's what-if overrides.
  const model::GridCode& gc = grid.grid_code;
  double ufls_hz = gc.ufls_threshold_hz, over_hz = gc.over_frequency_threshold_hz;
  a.limits.rocof_limit_hz_per_s = gc.rocof_limit_hz_per_s;
  a.limits.rocof_window_s = gc.rocof_window_s;
  a.limits.recovery_band_hz = gc.recovery_band_hz;
  a.limits.recovery_time_s = gc.recovery_time_s;
  a.limits_source = a.grid_path + ": /grid_code" + (gc.source.empty() ? "" : " (" + gc.source + ")");
  if (auto g = root.find("grid_code")) {
    g->expect_object({"ufls_threshold_hz", "over_frequency_threshold_hz", "rocof_limit_hz_per_s",
                      "rocof_window_s", "recovery_band_hz", "recovery_time_s"});
    const double f0 = grid.f0_hz;
    ufls_hz = g->number_or("ufls_threshold_hz", ufls_hz, Range::open(0.5 * f0, f0), "Hz (absolute, below f0)");
    over_hz = g->number_or("over_frequency_threshold_hz", over_hz, Range::open(f0, 1.5 * f0), "Hz (absolute, above f0)");
    auto& l = a.limits;
    l.rocof_limit_hz_per_s = g->number_or("rocof_limit_hz_per_s", l.rocof_limit_hz_per_s, Range::open_closed(0.0, 100.0), "Hz/s");
    l.rocof_window_s = g->number_or("rocof_window_s", l.rocof_window_s, Range::open_closed(0.0, 60.0), "s");
    l.recovery_band_hz = g->number_or("recovery_band_hz", l.recovery_band_hz, Range::open_closed(0.0, 0.5 * f0), "Hz");
    l.recovery_time_s = g->number_or("recovery_time_s", l.recovery_time_s, Range::open_closed(0.0, 86400.0), "s");
    std::string keys;
    for (auto it = g->json().begin(); it != g->json().end(); ++it)
      if (it.key() != "note") keys += (keys.empty() ? "" : ", ") + it.key();
    a.limits_source += "; overridden by " + origin + ": /grid_code (" + keys + ")";
  }
  a.limits.ufls_deviation_hz = ufls_hz - grid.f0_hz;
  a.limits.over_frequency_deviation_hz = over_hz - grid.f0_hz;

  // Variants.
  if (!flags.variants.empty()) {
    for (const auto& n : flags.variants) {
      const Json s(n);
      JsonView v(s, "--variants");
      Variant var;
      try {
        var = parse_variant(v);
      } catch (const InputError&) {
        throw InputError("--variants: got \"" + n + "\"; expected full, primary-only or pi-agc");
      }
      for (const auto& o : a.variants)
        if (o.name == var.name) throw InputError("--variants: \"" + n + "\" given twice");
      a.variants.push_back(var);
    }
  } else if (auto vs = root.find("variants")) {
    vs->expect_array(1, "a non-empty array of variants");
    for (std::size_t i = 0; i < vs->size(); ++i) {
      Variant var = parse_variant(vs->element(i));
      for (const auto& o : a.variants)
        if (o.name == var.name) vs->element(i).fail("a variant name not used by another variant");
      a.variants.push_back(var);
    }
  } else {
    for (const char* n : {"full", "primary-only", "pi-agc"}) {
      const Json s(n);
      a.variants.push_back(parse_variant(JsonView(s, origin)));
    }
  }
  // The design under assessment: the full architecture unless the file says otherwise; with no
  // required variant at all (e.g. --variants pi-agc), every variant is judged.
  if (std::none_of(a.variants.begin(), a.variants.end(), [](const Variant& v) { return v.required; }))
    for (auto& v : a.variants) v.required = true;
  if (a.controller_path.empty()) {
    for (std::size_t i = 0; i < a.variants.size(); ++i) {
      if (a.variants[i].mode != Mode::kFull) continue;
      if (auto vs = root.find("variants"))
        vs->element(i).fail_message("variant \"" + a.variants[i].name +
                                    "\" (primary + MPC) needs \"controller\": an ffr.controller/1 file");
      throw InputError("variant full (primary + MPC) needs a controller: --controller or \"controller\" "
                       "(or run only --variants primary-only,pi-agc)");
    }
  }

  a.first_instant_s = root.number_or("first_instant_s", 1.0, Range::closed(0.0, 600.0), "s");
  a.threads = static_cast<int>(root.integer_or("threads", 0, 0, 1024));
  if (flags.threads > 0) a.threads = flags.threads;
  a.backend = root.choice_or("backend", "local", {"local", "slurm"});

  // Contingencies: each region's dimensioning incident alone, then the listed scenarios.
  std::vector<std::string> incident_regions;
  bool incidents = !flags.no_incidents;
  std::optional<JsonView> inc_view = root.find("incidents");
  if (inc_view) {
    if (inc_view->json().is_boolean()) {
      incidents = incidents && inc_view->json().get<bool>();
    } else {
      inc_view->expect_array(1, "true, false or a non-empty array of region names");
      for (std::size_t k = 0; k < inc_view->size(); ++k) {
        const std::string r = inc_view->element(k).as_name();
        bool known = false;
        for (const auto& g : grid.regions) known = known || g.name == r;
        if (!known) inc_view->element(k).fail("a region of " + a.grid_path);
        incident_regions.push_back(r);
      }
    }
  }
  if (incidents && incident_regions.empty())
    for (const auto& g : grid.regions) incident_regions.push_back(g.name);
  if (!incidents) incident_regions.clear();
  const double step_s = 0.01;
  for (const auto& rname : incident_regions) {
    const auto& reg = *std::find_if(grid.regions.begin(), grid.regions.end(),
                                    [&](const model::Region& g) { return g.name == rname; });
    Contingency c;
    c.name = "incident-" + rname;
    const double incident_pu = reg.dimensioning_incident_pu;
    const bool incident_given = reg.dimensioning_incident_given;
    c.source = "dimensioning incident of " + rname + " (" + num(incident_pu) + " pu" +
               (incident_given ? "" : ", defaulted to the largest unit") + ")";
    c.scenario = Json{{"schema", "ffr.scenario/1"},
                      {"name", c.name.substr(0, 64)},
                      {"description", "ffr assess: " + c.source + " alone at t = 0"},
                      {"grid", a.grid_path},
                      {"events", Json::array({Json{{"region", rname}, {"time_s", 0.0},
                                                   {"magnitude_pu", -incident_pu}}})},
                      {"output", Json{{"step_s", step_s}, {"rocof_window_s", a.limits.rocof_window_s}}}};
    // Messages about the generated scenario name the contingency (it has no file of its own).
    c.scenario_path = (path.empty() ? a.grid_path : a.file) + " (contingency " + c.name + ")";
    c.last_incident_s = 0.0;
    c.duration_s = kMinDurationS;
    a.contingencies.push_back(std::move(c));
  }
  struct Extra {
    std::string path, origin, controller;
  };
  std::vector<Extra> extra;
  if (auto sv = root.find("scenarios")) {
    sv->expect_array(0, "an array of ffr.scenario/1 files or {scenario, controller} objects");
    for (std::size_t k = 0; k < sv->size(); ++k) {
      const JsonView e = sv->element(k);
      if (e.json().is_object()) {
        e.expect_object({"scenario", "controller"});
        extra.push_back({resolve(e.at("scenario", "an ffr.scenario/1 file"), "an ffr.scenario/1 file"),
                         origin + ": " + e.pointer(),
                         e.has("controller") ? resolve(e.at("controller", ""), "an ffr.controller/1 file") : ""});
      } else {
        extra.push_back({resolve(e, "an ffr.scenario/1 file"), origin + ": " + e.pointer(), ""});
      }
    }
  }
  for (const auto& s : flags.scenarios)
    extra.push_back({flag_path("--scenario", s, "an ffr.scenario/1 file"), "--scenario", ""});
  for (const auto& [spath, from, ctl] : extra) {
    Contingency c;
    c.controller_path = ctl;
    c.from_file = true;
    c.scenario = io::parse_json_file(spath);
    if (!c.scenario.is_object()) JsonView(c.scenario, spath).fail("an ffr.scenario/1 object");
    c.scenario_path = spath;
    c.name = c.scenario.contains("name") && c.scenario["name"].is_string()
                 ? c.scenario["name"].get<std::string>() : fs::path(spath).stem().string();
    c.source = spath + (ctl.empty() ? "" : " with controller " + ctl);
    c.scenario["grid"] = a.grid_path;
    if (!c.scenario.contains("output") || !c.scenario["output"].is_object()) c.scenario["output"] = Json::object();
    c.scenario["output"]["rocof_window_s"] = a.limits.rocof_window_s;
    c.last_incident_s = last_event_s(c.scenario);
    c.duration_s = std::max(kMinDurationS, c.scenario.contains("duration_s") && c.scenario["duration_s"].is_number()
                                               ? c.scenario["duration_s"].get<double>() : 0.0);
    for (const auto& o : a.contingencies)
      if (o.name == c.name) throw InputError(from + ": scenario \"" + c.name + "\" is already a contingency of the assessment");
    a.contingencies.push_back(std::move(c));
  }
  if (a.contingencies.empty())
    throw InputError(origin + ": no contingency: the incidents are off and no scenario is listed");

  // Durations: long enough to judge the recovery, i.e. the requirement's time after the last
  // incident and as long again to see that Δf stays in the band; or the file's/flag's duration,
  // which must cover the requirement.
  std::optional<JsonView> dur_view = root.find("duration_s");
  double fixed_duration = flags.duration_s;
  if (fixed_duration <= 0 && dur_view) fixed_duration = dur_view->as_number(Range::open_closed(0.0, 86400.0), "s");
  for (auto& c : a.contingencies) {
    const double need = c.last_incident_s + a.limits.recovery_time_s;
    if (fixed_duration > 0) {
      if (fixed_duration < need) {
        const std::string what = "at least " + num(need) + " s for contingency " + c.name + " (its last incident at " +
                                 num(c.last_incident_s) + " s + the recovery time " + num(a.limits.recovery_time_s) + " s)";
        if (flags.duration_s > 0) throw InputError("--duration: got " + num(fixed_duration) + "; expected " + what);
        dur_view->fail(what);
      }
      c.duration_s = fixed_duration;
    } else {
      c.duration_s = std::max(c.duration_s, c.last_incident_s + 2.0 * a.limits.recovery_time_s);
    }
    c.scenario["duration_s"] = c.duration_s;
  }

  // Every run's scenario must load (regions, keys) and the artifacts must belong together:
  // bad input is exit 2 here, before anything runs. (A variant refused at set-up by the loop's
  // own checks, e.g. an unstable PI-AGC, is a FAILED run, reported, not an input error.)
  closedloop::ArtifactCache cache;
  for (const auto& c : a.contingencies) {
    Variant probe;
    probe.mode = Mode::kPrimaryOnly;
    (void)closedloop::load_run(sim::load_scenario_document(variant_document(a, c, probe), c.scenario_path), &cache);
    for (const auto& v : a.variants)
      (void)sim::load_scenario_document(variant_document(a, c, v), c.scenario_path);
  }
  return a;
}

namespace {

// The operating-limit checks of one run (the quantities of closedloop::summarise, which flags a
// violation when the margin below is negative: the same tolerances).
struct Worst {
  double margin = std::numeric_limits<double>::infinity(), value = 0, limit = 0, t = 0;
  void see(double m, double v, double l, double time) {
    if (m < margin) { margin = m; value = v; limit = l; t = time; }
  }
};

Check make_check(const std::string& name, const Worst& w, const std::string& unit, const std::string& detail) {
  Check c;
  c.name = name;
  c.margin = std::isfinite(w.margin) ? w.margin : 0.0;
  c.value = w.value;
  c.limit = w.limit;
  c.passed = !(c.margin < 0.0);
  c.unit = unit;
  if (std::isfinite(w.margin)) c.time_s = w.t;
  c.detail = detail;
  return c;
}

std::vector<Check> constraint_checks(const closedloop::RunInputs& in, const closedloop::RunResult& r,
                                     const closedloop::RunSummary& s, std::vector<std::vector<Check>>& per_region) {
  const model::Model& m = in.model;
  const mpc::MpcSettings lim = in.controller ? in.controller->settings : mpc::MpcSettings{};
  const double qp_tol = 10.0 * (in.controller ? in.controller->qp_settings.feasibility_tolerance : 1e-9);
  const int N = m.num_regions(), L = m.num_tie_lines();
  const std::size_t ns = r.t_s.size();
  per_region.assign(static_cast<std::size_t>(N), {});
  for (int i = 0; i < N; ++i) {
    const auto& reg = m.regions[static_cast<std::size_t>(i)];
    Worst head, sched, slew;
    for (std::size_t k = 0; k < ns; ++k) {
      const Eigen::Index kk = static_cast<Eigen::Index>(k);
      const double t = r.t_s[k], mu = r.injection(kk, i);
      const double lo = -lim.p_star, hi = 1.0 - lim.p_star;
      if (mu - lo < hi - mu) head.see(mu - lo + qp_tol, mu, lo, t);
      else head.see(hi - mu + qp_tol, mu, hi, t);
      const double band = lim.scheduled_band_pu * (1 + 1e-9);
      sched.see(band - reg.ibr_share * std::abs(mu), reg.ibr_share * std::abs(mu), lim.scheduled_band_pu, t);
      if (k > 0) {
        const double d = std::abs(r.u_secondary(kk, i) - r.u_secondary(kk - 1, i));
        slew.see(lim.slew_pu_per_step + qp_tol - d, d, lim.slew_pu_per_step, t);
      }
    }
    auto& out = per_region[static_cast<std::size_t>(i)];
    // A worst sample before the first SCADA instant is the primary control's own response: the
    // secondary layer has not acted yet and cannot limit it (the reason, in words).
    const double first = in.scenario.control.first_instant_s;
    auto before_first = [&](const Worst& w) {
      return w.margin < 0.0 && w.t < first
                 ? "; the worst sample is before the first SCADA instant (" + num(first) +
                       " s): the primary control's own response to the event, which the "
                       "secondary layer cannot limit"
                 : std::string();
    };
    out.push_back(make_check("headroom", head, "pu of the IBR rating",
                             "IBR injection mu within its headroom [-P*, 1 - P*] (P* = " +
                                 num(lim.p_star) + ")" + before_first(head)));
    out.push_back(make_check("slew", slew, "pu of the IBR rating per step",
                             "secondary setpoint move per step within the slew limit"));
    out.push_back(make_check("scheduled_power", sched, "pu of the region base",
                             "lambda |mu| within the scheduled band" + before_first(sched)));
  }
  std::vector<Check> net;
  for (int l = 0; l < L; ++l) {
    const auto& tl = m.tie_lines[static_cast<std::size_t>(l)];
    Worst w;
    for (std::size_t k = 0; k < ns; ++k) {
      const double p = std::abs(r.tie(static_cast<Eigen::Index>(k), l));
      w.see(tl.limit_pu * (1 + 1e-9) - p, p, tl.limit_pu, r.t_s[k]);
    }
    net.push_back(make_check("tie_line", w, "pu of the system base", "tie-line " + tl.name + " flow within its limit"));
  }
  if (in.scenario.control.secondary == sim::Secondary::kMpc) {
    Check q;
    q.name = "qp_solves";
    q.value = s.failed_qp_solves;
    q.limit = 0;
    q.margin = -static_cast<double>(s.failed_qp_solves);
    q.passed = s.failed_qp_solves == 0;
    q.unit = "failed solves";
    q.detail = std::to_string(s.failed_qp_solves) + " of " + std::to_string(s.mpc_solves) +
               " MPC solves failed (the last plan was held)";
    net.push_back(q);
  }
  // The run summary is the reference verdict: a limit it flags is failed here too.
  auto flag = [&](const std::optional<closedloop::Violation>& v, const char* name) {
    if (!v) return;
    for (int i = 0; i < N; ++i)
      if (m.regions[static_cast<std::size_t>(i)].name == v->where)
        for (auto& c : per_region[static_cast<std::size_t>(i)])
          if (c.name == name) c.passed = false;
  };
  flag(s.headroom, "headroom");
  flag(s.slew, "slew");
  flag(s.scheduled, "scheduled_power");
  if (s.tie)
    for (auto& c : net)
      if (c.name == "tie_line" && c.detail.find(" " + s.tie->where + " ") != std::string::npos) c.passed = false;
  return net;
}

RunVerdict run_one(const Assessment& a, const Contingency& c, const Variant& v,
                   closedloop::ArtifactCache* cache) {
  RunVerdict out;
  out.contingency = c.name;
  out.variant = v.name;
  out.scenario = variant_document(a, c, v);
  try {
    const closedloop::RunInputs in =
        closedloop::load_run(sim::load_scenario_document(out.scenario, c.scenario_path), cache);
    const closedloop::RunResult r = closedloop::run(in);
    const closedloop::RunSummary s = closedloop::summarise(in, r);
    out.mpc_solves = s.mpc_solves;
    out.failed_qp_solves = s.failed_qp_solves;
    std::vector<std::vector<Check>> per_region;
    out.constraints = constraint_checks(in, r, s, per_region);
    const double f0 = in.model.f0_hz;
    double deepest = 0.0;
    std::size_t worst = 0;
    for (int i = 0; i < in.model.num_regions(); ++i) {
      std::vector<double> df(r.t_s.size());
      for (std::size_t k = 0; k < df.size(); ++k) df[k] = f0 * r.df(static_cast<Eigen::Index>(k), i);
      RegionAssessment ra = assess_region(in.model.regions[static_cast<std::size_t>(i)].name, r.t_s, df,
                                          c.last_incident_s, a.limits);
      for (auto& k : per_region[static_cast<std::size_t>(i)]) {
        ra.passed = ra.passed && k.passed;
        ra.checks.push_back(std::move(k));
      }
      const double dev = std::max(-ra.min_deviation_hz, ra.max_deviation_hz);
      if (i == 0 || dev > deepest) {
        deepest = dev;
        worst = static_cast<std::size_t>(i);
      }
      out.regions.push_back(std::move(ra));
    }
    out.trace_region = out.regions[worst].region;
    const std::size_t stride = std::max<std::size_t>(1, r.t_s.size() / 800);
    for (std::size_t k = 0; k < r.t_s.size(); k += stride) {
      out.trace_t_s.push_back(r.t_s[k]);
      out.trace_df_hz.push_back(f0 * r.df(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(worst)));
    }
    out.ran = true;
    out.passed = true;
    for (const auto& ra : out.regions) out.passed = out.passed && ra.passed;
    for (const auto& k : out.constraints) out.passed = out.passed && k.passed;
  } catch (const InputError& e) {
    out.failure = std::string("refused at set-up: ") + e.what();
  } catch (const std::exception& e) {
    out.failure = e.what();
  }
  return out;
}

}  // namespace

std::vector<RunVerdict> run_assessment(const Assessment& a, int threads, bool progress) {
  return run_assessment(a, threads, progress, 0, a.contingencies.size());
}

std::vector<RunVerdict> run_assessment(const Assessment& a, int threads, bool progress, std::size_t first,
                                       std::size_t last) {
  last = std::min(last, a.contingencies.size());
  first = std::min(first, last);
  const std::size_t nv = a.variants.size(), n = (last - first) * nv;
  // The artifacts loaded once, before the workers share the cache (as ffr study does).
  closedloop::ArtifactCache cache;
  {
    Variant probe;
    probe.mode = Mode::kPrimaryOnly;
    for (std::size_t c = first; c < last; ++c)
      (void)closedloop::load_run(sim::load_scenario_document(variant_document(a, a.contingencies[c], probe),
                                                             a.contingencies[c].scenario_path),
                                 &cache);
  }
  std::vector<RunVerdict> runs(n);
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print;
  auto worker = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < n;) {
      const Contingency& c = a.contingencies[first + k / nv];
      const Variant& v = a.variants[k % nv];
      const auto t0 = std::chrono::steady_clock::now();
      runs[k] = run_one(a, c, v, &cache);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const std::size_t d = ++done;
      if (progress) {
        const std::lock_guard<std::mutex> lock(print);
        std::fprintf(stderr, "assess: %s x %s: %s (%.1f s), %zu of %zu\n", c.name.c_str(), v.name.c_str(),
                     !runs[k].ran ? "RUN FAILED" : runs[k].passed ? "pass" : "FAIL", s, d, n);
      }
    }
  };
  std::vector<std::thread> pool;
  const int nt = std::max(1, std::min(threads, static_cast<int>(n)));
  for (int t = 0; t < nt; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  return runs;
}

namespace {

Json check_json(const Check& c) {
  Json j{{"name", c.name}, {"passed", c.passed}, {"value", c.value}, {"limit", c.limit},
         {"margin", c.margin}, {"unit", c.unit}};
  j["time_s"] = c.time_s ? Json(*c.time_s) : Json(nullptr);
  j["detail"] = c.detail;
  return j;
}

const char* verdict_word(const RunVerdict& r) { return !r.ran ? "FAILED (run)" : r.passed ? "pass" : "FAIL"; }

const Variant* variant_of(const Assessment& a, const std::string& name) {
  for (const auto& v : a.variants)
    if (v.name == name) return &v;
  return nullptr;
}

// The reason of a failed check, in words.
std::string reason(const Check& c, const Limits& l) {
  const std::string at = c.time_s ? " at t = " + fixed(*c.time_s, 2) + " s" : "";
  const std::string by = " (margin " + num(c.margin) + " " + c.unit + ")";
  if (c.name == "ufls")
    return "frequency fell to " + fixed(c.value, 4) + " Hz, crossing the UFLS deviation " +
           fixed(c.limit, 4) + " Hz" + at + ": load shedding would trip" + by;
  if (c.name == "over_frequency")
    return "frequency rose to +" + fixed(c.value, 4) + " Hz, crossing the over-frequency deviation +" +
           fixed(c.limit, 4) + " Hz" + at + by;
  if (c.name == "rocof")
    return "RoCoF over the " + num(l.rocof_window_s) + " s window reached " + fixed(c.value, 4) +
           " Hz/s" + at + ", above the limit " + fixed(c.limit, 4) + " Hz/s" + by;
  if (c.name == "recovery")
    return "frequency not back inside +-" + num(l.recovery_band_hz) + " Hz for good within " +
           num(l.recovery_time_s) + " s of the last incident" + by +
           (c.detail.empty() ? "" : ": " + c.detail);
  if (c.name == "qp_solves") return c.detail;
  return c.detail + ": value " + num(c.value) + ", limit " + num(c.limit) + " " + c.unit + at + by;
}

}  // namespace

Json run_json(const RunVerdict& r, bool with_trace) {
  Json regions = Json::array();
  for (const auto& ra : r.regions) {
    Json checks = Json::array();
    for (const auto& ch : ra.checks) checks.push_back(check_json(ch));
    regions.push_back({{"region", ra.region}, {"min_deviation_hz", ra.min_deviation_hz},
                       {"min_deviation_time_s", ra.min_deviation_time_s},
                       {"max_deviation_hz", ra.max_deviation_hz},
                       {"max_deviation_time_s", ra.max_deviation_time_s},
                       {"passed", ra.passed}, {"checks", checks}});
  }
  Json net = Json::array();
  for (const auto& ch : r.constraints) net.push_back(check_json(ch));
  Json j{{"variant", r.variant},
         {"status", !r.ran ? "failed_run" : r.passed ? "passed" : "failed"},
         {"passed", r.passed}, {"ran", r.ran},
         {"failure", r.ran ? Json(nullptr) : Json(r.failure)},
         {"mpc_solves", r.mpc_solves}, {"failed_qp_solves", r.failed_qp_solves},
         {"regions", regions}, {"network_checks", net}, {"scenario", r.scenario}};
  if (with_trace) {
    j["contingency"] = r.contingency;
    j["trace"] = {{"region", r.trace_region}, {"t_s", r.trace_t_s}, {"df_hz", r.trace_df_hz}};
  }
  return j;
}

namespace {

Check check_from_json(const Json& j) {
  Check c;
  c.name = j.at("name").get<std::string>();
  c.passed = j.at("passed").get<bool>();
  c.value = j.at("value").get<double>();
  c.limit = j.at("limit").get<double>();
  c.margin = j.at("margin").get<double>();
  c.unit = j.at("unit").get<std::string>();
  if (!j.at("time_s").is_null()) c.time_s = j.at("time_s").get<double>();
  c.detail = j.at("detail").get<std::string>();
  return c;
}

}  // namespace

RunVerdict run_from_json(const Json& j, const std::string& origin) {
  try {
    RunVerdict r;
    r.contingency = j.at("contingency").get<std::string>();
    r.variant = j.at("variant").get<std::string>();
    r.ran = j.at("ran").get<bool>();
    r.passed = j.at("passed").get<bool>();
    if (!r.ran) r.failure = j.at("failure").get<std::string>();
    r.mpc_solves = j.at("mpc_solves").get<int>();
    r.failed_qp_solves = j.at("failed_qp_solves").get<int>();
    for (const auto& g : j.at("regions")) {
      RegionAssessment ra;
      ra.region = g.at("region").get<std::string>();
      ra.min_deviation_hz = g.at("min_deviation_hz").get<double>();
      ra.min_deviation_time_s = g.at("min_deviation_time_s").get<double>();
      ra.max_deviation_hz = g.at("max_deviation_hz").get<double>();
      ra.max_deviation_time_s = g.at("max_deviation_time_s").get<double>();
      ra.passed = g.at("passed").get<bool>();
      for (const auto& c : g.at("checks")) ra.checks.push_back(check_from_json(c));
      r.regions.push_back(std::move(ra));
    }
    for (const auto& c : j.at("network_checks")) r.constraints.push_back(check_from_json(c));
    r.scenario = j.at("scenario");
    const Json& tr = j.at("trace");
    r.trace_region = tr.at("region").get<std::string>();
    r.trace_t_s = tr.at("t_s").get<std::vector<double>>();
    r.trace_df_hz = tr.at("df_hz").get<std::vector<double>>();
    if (r.trace_t_s.size() != r.trace_df_hz.size()) throw InputError("the trace's t_s and df_hz differ in length");
    return r;
  } catch (const Json::exception& e) {
    throw InputError(origin + ": not a run verdict written by ffr assess (" + e.what() + ")");
  } catch (const InputError& e) {
    throw InputError(origin + ": not a run verdict written by ffr assess (" + e.what() + ")");
  }
}

std::vector<std::string> assessment_inputs(const Assessment& a) {
  std::vector<std::string> out;
  auto add = [&](const std::string& p) {
    if (!p.empty() && std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  };
  add(a.file);
  add(a.grid_path);
  add(a.primary_path);
  add(a.controller_path);
  for (const auto& c : a.contingencies) {
    if (c.from_file) add(c.scenario_path);
    add(c.controller_path);
  }
  return out;
}

bool required_passed(const Assessment& a, const std::vector<RunVerdict>& runs) {
  for (const auto& r : runs) {
    const Variant* v = variant_of(a, r.variant);
    if (v && v->required && !r.passed) return false;
  }
  return true;
}

Json report_json(const Assessment& a, const std::vector<RunVerdict>& runs) {
  const std::size_t nv = a.variants.size();
  Json variants = Json::array();
  for (std::size_t v = 0; v < nv; ++v) {
    int passed = 0;
    Json failed = Json::array();
    for (std::size_t c = 0; c < a.contingencies.size(); ++c) {
      const RunVerdict& r = runs[c * nv + v];
      if (r.passed) ++passed;
      else failed.push_back(r.contingency);
    }
    variants.push_back({{"name", a.variants[v].name}, {"mode", mode_key(a.variants[v].mode)},
                        {"description", mode_words(a.variants[v].mode)},
                        {"agc", a.variants[v].agc}, {"required", a.variants[v].required},
                        {"passed", failed.empty()}, {"contingencies_passed", passed},
                        {"contingencies", a.contingencies.size()}, {"failed_contingencies", failed}});
  }
  Json conts = Json::array();
  for (std::size_t c = 0; c < a.contingencies.size(); ++c) {
    const Contingency& k = a.contingencies[c];
    Json passed_by = Json::array(), rs = Json::array();
    bool req = true;
    for (std::size_t v = 0; v < nv; ++v) {
      const RunVerdict& r = runs[c * nv + v];
      if (r.passed) passed_by.push_back(r.variant);
      if (a.variants[v].required && !r.passed) req = false;
      rs.push_back(run_json(r, false));
    }
    conts.push_back({{"name", k.name}, {"source", k.source}, {"events", k.scenario.value("events", Json::array())},
                     {"last_incident_s", k.last_incident_s}, {"duration_s", k.duration_s},
                     {"passed_by", passed_by}, {"required_variants_passed", req}, {"runs", rs}});
  }
  const auto& l = a.limits;
  return Json{{"schema", "ffr.assessment-report/1"},
              {"assessment", {{"name", a.name}, {"file", a.file}, {"hash_sha256", a.hash}}},
              {"artifacts", {{"grid", {{"file", a.grid_path}, {"hash_sha256", io::file_hash(a.grid_path)}}},
                             {"primary", {{"file", a.primary_path}, {"hash_sha256", io::file_hash(a.primary_path)}}},
                             {"controller", a.controller_path.empty() ? Json(nullptr)
                                 : Json{{"file", a.controller_path}, {"hash_sha256", io::file_hash(a.controller_path)}}}}},
              {"limits", {{"ufls_deviation_hz", l.ufls_deviation_hz},
                          {"over_frequency_deviation_hz", l.over_frequency_deviation_hz},
                          {"rocof_limit_hz_per_s", l.rocof_limit_hz_per_s}, {"rocof_window_s", l.rocof_window_s},
                          {"recovery_band_hz", l.recovery_band_hz}, {"recovery_time_s", l.recovery_time_s},
                          {"source", a.limits_source}}},
              {"rules", {{"first_instant_s", a.first_instant_s},
                         {"duration", "max(60 s, last incident + 2 x recovery_time_s), or the duration_s given"}}},
              {"passed", required_passed(a, runs)},
              {"variants", variants},
              {"contingencies", conts}};
}

std::string verdict_table(const Assessment& a, const std::vector<RunVerdict>& runs) {
  const std::size_t nv = a.variants.size();
  std::size_t w = 11;
  for (const auto& c : a.contingencies) w = std::max(w, c.name.size());
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-*s", static_cast<int>(w), "contingency");
  out += buf;
  for (const auto& v : a.variants) {
    std::snprintf(buf, sizeof buf, "  %-14s", v.name.c_str());
    out += buf;
  }
  out += "\n";
  for (std::size_t c = 0; c < a.contingencies.size(); ++c) {
    std::snprintf(buf, sizeof buf, "%-*s", static_cast<int>(w), a.contingencies[c].name.c_str());
    out += buf;
    for (std::size_t v = 0; v < nv; ++v) {
      std::snprintf(buf, sizeof buf, "  %-14s", verdict_word(runs[c * nv + v]));
      out += buf;
    }
    out += "\n";
  }
  for (std::size_t v = 0; v < nv; ++v) {
    int p = 0;
    for (std::size_t c = 0; c < a.contingencies.size(); ++c) p += runs[c * nv + v].passed;
    std::snprintf(buf, sizeof buf, "%s (%s)%s: %d of %zu contingencies pass\n", a.variants[v].name.c_str(),
                  mode_words(a.variants[v].mode), a.variants[v].required ? ", required" : "", p,
                  a.contingencies.size());
    out += buf;
  }
  out += std::string("verdict: ") + (required_passed(a, runs) ? "PASS" : "FAIL") +
         " (every contingency, the required variants)\n";
  return out;
}

std::string report_markdown(const Assessment& a, const std::vector<RunVerdict>& runs) {
  const std::size_t nv = a.variants.size();
  const auto& l = a.limits;
  std::string out = "# Grid-code assessment " + a.name + "\n\n";
  out += "Grid " + a.grid_path + ", primary " + a.primary_path +
         (a.controller_path.empty() ? "" : ", controller " + a.controller_path) + ".\n\n";
  out += "Limits (" + a.limits_source + "): UFLS " + fixed(l.ufls_deviation_hz, 4) + " Hz, over-frequency +" +
         fixed(l.over_frequency_deviation_hz, 4) + " Hz, RoCoF " + num(l.rocof_limit_hz_per_s) + " Hz/s over " +
         num(l.rocof_window_s) + " s, back inside +-" + num(l.recovery_band_hz) + " Hz within " +
         num(l.recovery_time_s) + " s of the last incident and staying there.\n\n";
  out += std::string("**Verdict: ") + (required_passed(a, runs) ? "PASS" : "FAIL") +
         "** (the verdict asks that every contingency pass for the required variants:";
  for (const auto& v : a.variants) if (v.required) out += " " + v.name;
  out += ").\n\n| contingency | source | worst region Δf min / max [Hz] |";
  for (const auto& v : a.variants) out += " " + v.name + " |";
  out += "\n|---|---|---|";
  for (std::size_t v = 0; v < nv; ++v) out += "---|";
  out += "\n";
  for (std::size_t c = 0; c < a.contingencies.size(); ++c) {
    const RunVerdict& r0 = runs[c * nv];
    std::string dev = "NA";
    if (r0.ran) {
      double lo = 0, hi = 0;
      for (const auto& ra : r0.regions) { lo = std::min(lo, ra.min_deviation_hz); hi = std::max(hi, ra.max_deviation_hz); }
      dev = fixed(lo, 4) + " / +" + fixed(hi, 4) + " (" + a.variants[0].name + ")";
    }
    out += "| " + a.contingencies[c].name + " | " + a.contingencies[c].source + " | " + dev + " |";
    for (std::size_t v = 0; v < nv; ++v) out += std::string(" ") + verdict_word(runs[c * nv + v]) + " |";
    out += "\n";
  }
  out += "\n";
  for (std::size_t v = 0; v < nv; ++v) {
    int p = 0;
    for (std::size_t c = 0; c < a.contingencies.size(); ++c) p += runs[c * nv + v].passed;
    out += "- " + a.variants[v].name + " (" + mode_words(a.variants[v].mode) + (a.variants[v].required ? ", required" : "") +
           "): " + std::to_string(p) + " of " + std::to_string(a.contingencies.size()) + " contingencies pass\n";
  }
  out += "\n## Failing checks\n\n";
  bool any = false;
  for (const auto& r : runs) {
    if (r.passed) continue;
    any = true;
    out += "### " + r.contingency + " x " + r.variant + "\n\n";
    if (!r.ran) {
      out += "- the run did not complete: " + r.failure + "\n\n";
      continue;
    }
    out += "| where | check | value | limit | margin | unit | reason |\n|---|---|---|---|---|---|---|\n";
    auto row = [&](const std::string& where, const Check& ch) {
      out += "| " + where + " | " + ch.name + " | " + num(ch.value) + " | " + num(ch.limit) + " | " +
             num(ch.margin) + " | " + ch.unit + " | " + reason(ch, l) + " |\n";
    };
    for (const auto& ra : r.regions)
      for (const auto& ch : ra.checks)
        if (!ch.passed) row(ra.region, ch);
    for (const auto& ch : r.constraints)
      if (!ch.passed) row("network", ch);
    out += "\n";
  }
  if (!any) out += "None: every check of every run passed.\n";
  out += "\nassessment.json holds every check of every run (value, limit, signed margin: > 0 passes), "
         "and each run's scenario (the same run by ffr simulate). assessment.svg: the worst region's "
         "frequency deviation per contingency and variant.\n";
  return out;
}

std::string report_svg(const Assessment& a, const std::vector<RunVerdict>& runs) {
  const std::size_t nv = a.variants.size(), nc = a.contingencies.size();
  const int cols = nc > 1 ? 2 : 1, rows = static_cast<int>((nc + 1) / static_cast<std::size_t>(cols));
  const double pw = 460, ph = 240, ml = 60, mt = 30, mb = 36, mr = 16;
  const double W = cols * pw, H = rows * ph + 30;
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string s;
  char b[512];
  std::snprintf(b, sizeof b,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" viewBox=\"0 0 %.0f %.0f\" "
                "font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
                W, H, W, H);
  s += b;
  const auto& l = a.limits;
  for (std::size_t c = 0; c < nc; ++c) {
    const double ox = static_cast<double>(c % static_cast<std::size_t>(cols)) * pw;
    const double oy = static_cast<double>(c / static_cast<std::size_t>(cols)) * ph;
    const double x0 = ox + ml, x1 = ox + pw - mr, y0 = oy + mt, y1 = oy + ph - mb;
    double tmax = a.contingencies[c].duration_s, lo = l.ufls_deviation_hz * 1.15, hi = l.recovery_band_hz * 2;
    for (std::size_t v = 0; v < nv; ++v)
      for (double d : runs[c * nv + v].trace_df_hz) { lo = std::min(lo, d * 1.05); hi = std::max(hi, d * 1.05); }
    hi = std::min(hi, std::max(l.over_frequency_deviation_hz * 1.15, l.recovery_band_hz * 2));
    for (std::size_t v = 0; v < nv; ++v)
      for (double d : runs[c * nv + v].trace_df_hz) hi = std::max(hi, d * 1.05);
    auto X = [&](double t) { return x0 + (x1 - x0) * t / tmax; };
    auto Y = [&](double d) { return y1 - (y1 - y0) * (d - lo) / (hi - lo); };
    std::snprintf(b, sizeof b, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#444\"/>\n",
                  x0, y0, x1 - x0, y1 - y0);
    s += b;
    std::snprintf(b, sizeof b, "<text x=\"%.1f\" y=\"%.1f\" font-weight=\"bold\">%s</text>\n", x0, oy + 18,
                  a.contingencies[c].name.c_str());
    s += b;
    auto hline = [&](double d, const char* color, const char* dash, const std::string& label) {
      if (d < lo || d > hi) return;
      std::snprintf(b, sizeof b, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-dasharray=\"%s\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\" fill=\"%s\" text-anchor=\"end\">%s</text>\n",
                    x0, Y(d), x1, Y(d), color, dash, x1 - 2, Y(d) - 2, color, label.c_str());
      s += b;
    };
    hline(0.0, "#999", "1,0", "");
    hline(l.ufls_deviation_hz, "#d62728", "6,3", "UFLS " + fixed(l.ufls_deviation_hz, 3));
    hline(l.over_frequency_deviation_hz, "#d62728", "6,3", "over-f +" + fixed(l.over_frequency_deviation_hz, 3));
    hline(l.recovery_band_hz, "#777", "2,2", "");
    hline(-l.recovery_band_hz, "#777", "2,2", "band");
    const double tr = a.contingencies[c].last_incident_s + l.recovery_time_s;
    if (tr <= tmax) {
      std::snprintf(b, sizeof b, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#777\" stroke-dasharray=\"2,2\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\" fill=\"#777\">recovery</text>\n", X(tr), y0, X(tr), y1, X(tr) + 2, y0 + 10);
      s += b;
    }
    for (int k = 0; k <= 4; ++k) {
      const double t = tmax * k / 4, d = lo + (hi - lo) * k / 4;
      std::snprintf(b, sizeof b, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>"
                    "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n",
                    X(t), y1 + 13, fixed(t, 0).c_str(), x0 - 3, Y(d) + 4, fixed(d, 3).c_str());
      s += b;
    }
    std::snprintf(b, sizeof b, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">t [s]</text>"
                  "<text x=\"%.1f\" y=\"%.1f\" transform=\"rotate(-90 %.1f %.1f)\" text-anchor=\"middle\">worst region &#916;f [Hz]</text>\n",
                  (x0 + x1) / 2, y1 + 28, ox + 14, (y0 + y1) / 2, ox + 14, (y0 + y1) / 2);
    s += b;
    for (std::size_t v = 0; v < nv; ++v) {
      const RunVerdict& r = runs[c * nv + v];
      const char* col = colors[v % 6];
      if (!r.trace_t_s.empty()) {
        s += std::string("<polyline fill=\"none\" stroke=\"") + col + "\" stroke-width=\"1.3\" points=\"";
        for (std::size_t k = 0; k < r.trace_t_s.size(); ++k) {
          std::snprintf(b, sizeof b, "%.1f,%.1f ", X(r.trace_t_s[k]), Y(r.trace_df_hz[k]));
          s += b;
        }
        s += "\"/>\n";
      }
      std::snprintf(b, sizeof b, "<text x=\"%.1f\" y=\"%.1f\" fill=\"%s\">%s%s%s: %s</text>\n", x0 + 4,
                    y1 - 6 - 12.0 * static_cast<double>(nv - 1 - v), col, r.variant.c_str(),
                    r.trace_region.empty() ? "" : " ", r.trace_region.c_str(), verdict_word(r));
      s += b;
    }
  }
  std::snprintf(b, sizeof b, "<text x=\"8\" y=\"%.0f\">ffr assess %s: %s</text>\n</svg>\n", H - 8, a.name.c_str(),
                required_passed(a, runs) ? "PASS" : "FAIL");
  s += b;
  return s;
}

}  // namespace ffr::assess
