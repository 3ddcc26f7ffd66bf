#include "mpc/mpc_settings.hpp"

#include <cstdio>
#include <optional>

#include "io/errors.hpp"
#include "io/json_reader.hpp"

namespace ffr::mpc {
namespace {

using io::JsonView;
using io::Range;

std::string list(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

// A number for every region, or {region: number} with exactly the model's regions.
std::vector<double> per_region(const JsonView& root, const std::string& key, double fallback,
                               Range range, const std::vector<std::string>& regions) {
  std::vector<double> out(regions.size(), fallback);
  const auto v = root.find(key);
  if (!v) return out;
  const std::string expected =
      "a number " + range.describe() + " or an object with one entry per region (" +
      list(regions) + ")";
  if (v->json().is_number()) {
    const double x = v->as_number(range, "");
    for (double& o : out) o = x;
    return out;
  }
  if (!v->json().is_object()) v->fail(expected);
  v->expect_object(regions);
  for (std::size_t i = 0; i < regions.size(); ++i) {
    if (!v->has(regions[i]))
      v->fail_message("has no entry for region \"" + regions[i] + "\"; expected " + expected);
    out[i] = v->number(regions[i], range, "");
  }
  return out;
}

}  // namespace

void read_mpc_config(const JsonView& root, const std::vector<std::string>& regions,
                     SettingsKeys keys, MpcConfig& c) {
  const bool required = keys == SettingsKeys::kRequired;
  std::vector<std::string> allowed{"dt_s", "horizon_steps", "applied_steps", "q", "r",
                                   "slack_weights", "slack_quadratic_weight", "frequency_band_hz",
                                   "rocof_limit_hz_per_s", "rocof_window_steps", "tie_limit_pu",
                                   "slew_pu_per_step", "p_star", "scheduled_band_pu",
                                   "primary_embedding", "primary_in_prediction", "terminal",
                                   "architecture", "coordination", "observer", "qp"};
  if (!required) allowed.insert(allowed.begin(), "schema");
  root.expect_object(allowed);
  // Each key once: required, or absent keeping its value.
  auto number = [&](const JsonView& v, const char* key, double current, Range range,
                    const char* unit) {
    return required ? v.number(key, range, unit) : v.number_or(key, current, range, unit);
  };
  auto integer = [&](const JsonView& v, const char* key, long long current, long long lo,
                     long long hi) {
    if (required) (void)v.at(key, "an integer in [" + std::to_string(lo) + ", " +
                                      std::to_string(hi) + "]");
    return static_cast<int>(v.integer_or(key, current, lo, hi));
  };
  auto object = [&](const JsonView& v, const char* key) -> std::optional<JsonView> {
    if (required) return v.at(key, "an object");
    return v.find(key);
  };
  auto present = [&](const JsonView& v, const char* key, const char* what) {
    if (required) (void)v.at(key, what);
  };
  MpcSettings& s = c.mpc;
  s.dt_s = number(root, "dt_s", s.dt_s, Range::open_closed(0.0, 60.0), "s");
  s.horizon_steps = integer(root, "horizon_steps", s.horizon_steps, 2, 1000);
  if (s.dt_s < kMinDtS) {
    // The lower bound: each move is a breakpoint of the run (below the metrics step, a sample of
    // its own), and the horizon must span the response it predicts (seconds).
    char why[320];
    std::snprintf(why, sizeof why,
                  "at least %s s (a setpoint move every dt_s: %.3g moves a second, each a sample "
                  "of the run, where the metrics grid has %.3g; and the %d steps of the horizon "
                  "would span %.3g s of a frequency response that lasts seconds; give dt_s >= "
                  "%s, e.g. 0.2)",
                  format_number(kMinDtS).c_str(), 1.0 / s.dt_s, 1.0 / kMinDtS, s.horizon_steps,
                  s.horizon_steps * s.dt_s, format_number(kMinDtS).c_str());
    root.at("dt_s", "").fail(why);
  }
  s.applied_steps = integer(root, "applied_steps", s.applied_steps, 1, s.horizon_steps - 1);
  present(root, "q", "a number or an object with one entry per region");
  present(root, "r", "a number or an object with one entry per region");
  s.q_diag = per_region(root, "q", required ? 0.0 : 15.0, Range::closed(0.0, 1e12), regions);
  s.r_diag = per_region(root, "r", 1.0, Range::open_closed(0.0, 1e12), regions);
  if (auto w = object(root, "slack_weights")) {
    w->expect_object({"frequency", "rocof", "tie", "scheduled"});
    const Range r = Range::open_closed(0.0, 1e12);
    s.eta_frequency = number(*w, "frequency", s.eta_frequency, r, "");
    s.eta_rocof = number(*w, "rocof", s.eta_rocof, r, "");
    s.eta_tie = number(*w, "tie", s.eta_tie, r, "");
    s.eta_scheduled = number(*w, "scheduled", s.eta_scheduled, r, "");
  }
  s.slack_quadratic_weight = number(root, "slack_quadratic_weight", s.slack_quadratic_weight,
                                    Range::open_closed(0.0, 1e12), "");
  s.frequency_band_hz =
      number(root, "frequency_band_hz", s.frequency_band_hz, Range::open_closed(0.0, 10.0), "Hz");
  s.rocof_limit_hz_per_s = number(root, "rocof_limit_hz_per_s", s.rocof_limit_hz_per_s,
                                  Range::open_closed(0.0, 100.0), "Hz/s");
  s.rocof_window_steps =
      integer(root, "rocof_window_steps", s.rocof_window_steps, 1, s.horizon_steps - 1);
  s.tie_limit_pu =
      number(root, "tie_limit_pu", s.tie_limit_pu, Range::open_closed(0.0, 100.0), "pu");
  s.slew_pu_per_step = number(root, "slew_pu_per_step", s.slew_pu_per_step,
                              Range::open_closed(0.0, 10.0), "pu per step");
  s.p_star = number(root, "p_star", s.p_star, Range::closed(0.0, 1.0), "pu");
  s.scheduled_band_pu =
      number(root, "scheduled_band_pu", s.scheduled_band_pu, Range::open_closed(0.0, 10.0), "pu");
  present(root, "primary_embedding", "\"exact\" or \"tustin\"");
  s.embedding = root.choice_or("primary_embedding",
                               s.embedding == PrimaryEmbedding::kTustin ? "tustin" : "exact",
                               {"exact", "tustin"}) == "tustin"
                    ? PrimaryEmbedding::kTustin
                    : PrimaryEmbedding::kExact;
  present(root, "primary_in_prediction", "true or false");
  s.primary_in_prediction = root.boolean_or("primary_in_prediction", s.primary_in_prediction);
  // Optional in both forms: a controller.json without it (every controller designed before the
  // key existed, and every "none" one, which does not write it) has no terminal ingredients.
  s.terminal = root.choice_or("terminal", s.terminal == TerminalKind::kLqr ? "lqr" : "none",
                              {"none", "lqr"}) == "lqr"
                   ? TerminalKind::kLqr
                   : TerminalKind::kNone;
  // Optional in both forms, like "terminal": a centralised controller.json does not write them.
  s.architecture =
      root.choice_or("architecture",
                     s.architecture == Architecture::kDistributed ? "distributed" : "centralised",
                     {"centralised", "distributed"}) == "distributed"
          ? Architecture::kDistributed
          : Architecture::kCentralised;
  if (auto co = root.find("coordination")) {
    co->expect_object({"max_iterations", "tolerance", "coupling_tolerance", "neighbourhood_hops",
                       "polish", "polish_rounds", "polish_max_variables"});
    CoordinationSettings& k = s.coordination;
    k.max_iterations = static_cast<int>(co->integer_or("max_iterations", k.max_iterations, 1, 100000));
    k.tolerance = co->number_or("tolerance", k.tolerance, Range::closed(0.0, 1.0), "");
    k.coupling_tolerance =
        co->number_or("coupling_tolerance", k.coupling_tolerance, Range::closed(0.0, 0.1), "");
    k.neighbourhood_hops =
        static_cast<int>(co->integer_or("neighbourhood_hops", k.neighbourhood_hops, 0, 100));
    k.polish = co->boolean_or("polish", k.polish);
    k.polish_rounds = static_cast<int>(co->integer_or("polish_rounds", k.polish_rounds, 1, 1000));
    k.polish_max_variables =
        static_cast<int>(co->integer_or("polish_max_variables", k.polish_max_variables, 1, kMaxPolishVariables));
  }
  if (s.architecture == Architecture::kDistributed && s.terminal == TerminalKind::kLqr)
    root.at("terminal", "").fail(
        "\"none\" with \"architecture\": \"distributed\" (the LQR terminal cost couples every "
        "region's moves in one dense matrix; the distributed MPC has no terminal ingredients)");
  if (auto o = object(root, "observer")) {
    o->expect_object({"q_scale", "r_scale", "hautus_tolerance"});
    c.observer.q_scale =
        number(*o, "q_scale", c.observer.q_scale, Range::open_closed(0.0, 1e12), "");
    c.observer.r_scale =
        number(*o, "r_scale", c.observer.r_scale, Range::open_closed(0.0, 1e12), "");
    c.observer.hautus_tolerance =
        number(*o, "hautus_tolerance", c.observer.hautus_tolerance, Range::open(0.0, 1.0), "");
  }
  if (auto q = object(root, "qp")) {
    q->expect_object({"max_iterations", "feasibility_tolerance"});
    c.qp.max_iterations = integer(*q, "max_iterations", c.qp.max_iterations, 1, 1000000);
    c.qp.feasibility_tolerance = number(*q, "feasibility_tolerance", c.qp.feasibility_tolerance,
                                        Range::open(0.0, 1e-2), "");
  }
}

MpcConfig load_mpc_config(const std::string& path, const std::vector<std::string>& regions) {
  std::string hash;
  const io::Json doc = io::parse_json_file(path, hash);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.mpc/1\"";
  if (root.string("schema", schema) != "ffr.mpc/1") root.at("schema", schema).fail(schema);
  MpcConfig c;
  read_mpc_config(root, regions, SettingsKeys::kOptional, c);
  c.file = path;
  c.hash = hash;
  return c;
}

void MpcConfig::Validate(const std::vector<std::string>& regions) const {
  const std::string origin = file.empty() ? "MPC settings" : file;
  if (mpc.q_diag.size() != regions.size() || mpc.r_diag.size() != regions.size()) {
    throw InputError(origin + ": q has " + std::to_string(mpc.q_diag.size()) + " and r " +
                     std::to_string(mpc.r_diag.size()) + " entries; expected one per region (" +
                     std::to_string(regions.size()) + ")");
  }
  // The rules are read_mpc_config's: the settings, written out, must read back.
  const io::Json j = mpc_config_to_json(*this, regions);
  MpcConfig back;
  read_mpc_config(JsonView(j, origin), regions, SettingsKeys::kRequired, back);
}

void MpcSettings::Validate() const {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < q_diag.size(); ++i) names.push_back(std::to_string(i + 1));
  MpcConfig c;
  c.mpc = *this;
  c.Validate(names);
}

io::Json mpc_config_to_json(const MpcConfig& c, const std::vector<std::string>& regions) {
  const MpcSettings& s = c.mpc;
  io::Json q = io::Json::object(), r = io::Json::object();
  for (std::size_t i = 0; i < regions.size(); ++i) {
    q[regions[i]] = s.q_diag[i];
    r[regions[i]] = s.r_diag[i];
  }
  io::Json j{
      {"dt_s", s.dt_s},
      {"horizon_steps", s.horizon_steps},
      {"applied_steps", s.applied_steps},
      {"q", q},
      {"r", r},
      {"slack_weights",
       {{"frequency", s.eta_frequency},
        {"rocof", s.eta_rocof},
        {"tie", s.eta_tie},
        {"scheduled", s.eta_scheduled}}},
      {"slack_quadratic_weight", s.slack_quadratic_weight},
      {"frequency_band_hz", s.frequency_band_hz},
      {"rocof_limit_hz_per_s", s.rocof_limit_hz_per_s},
      {"rocof_window_steps", s.rocof_window_steps},
      {"tie_limit_pu", s.tie_limit_pu},
      {"slew_pu_per_step", s.slew_pu_per_step},
      {"p_star", s.p_star},
      {"scheduled_band_pu", s.scheduled_band_pu},
      {"primary_embedding", s.embedding == PrimaryEmbedding::kTustin ? "tustin" : "exact"},
      {"primary_in_prediction", s.primary_in_prediction},
      {"observer",
       {{"q_scale", c.observer.q_scale},
        {"r_scale", c.observer.r_scale},
        {"hautus_tolerance", c.observer.hautus_tolerance}}},
      {"qp",
       {{"max_iterations", c.qp.max_iterations},
        {"feasibility_tolerance", c.qp.feasibility_tolerance}}}};
  // Written only when set: a "none" controller.json stays byte for byte what it was.
  if (s.terminal == TerminalKind::kLqr) j["terminal"] = "lqr";
  if (s.architecture == Architecture::kDistributed) {
    j["architecture"] = "distributed";
    j["coordination"] = {{"max_iterations", s.coordination.max_iterations},
                         {"tolerance", s.coordination.tolerance},
                         {"coupling_tolerance", s.coordination.coupling_tolerance},
                         {"neighbourhood_hops", s.coordination.neighbourhood_hops},
                         {"polish", s.coordination.polish},
                         {"polish_rounds", s.coordination.polish_rounds},
                         {"polish_max_variables", s.coordination.polish_max_variables}};
  }
  return j;
}

}  // namespace ffr::mpc
