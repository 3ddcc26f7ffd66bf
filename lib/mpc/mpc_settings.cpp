#include "mpc/mpc_settings.hpp"

#include "io/hash.hpp"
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

MpcConfig load_mpc_config(const std::string& path, const std::vector<std::string>& regions) {
  const io::Json doc = io::parse_json_file(path);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.mpc/1\"";
  if (root.string("schema", schema) != "ffr.mpc/1") root.at("schema", schema).fail(schema);
  root.expect_object({"schema", "dt_s", "horizon_steps", "applied_steps", "q", "r",
                      "slack_weights", "slack_quadratic_weight", "frequency_band_hz",
                      "rocof_limit_hz_per_s", "rocof_window_steps", "tie_limit_pu",
                      "slew_pu_per_step", "p_star", "scheduled_band_pu", "primary_embedding",
                      "primary_in_prediction", "observer", "qp"});
  MpcConfig c;
  MpcSettings& s = c.mpc;
  s.dt_s = root.number_or("dt_s", s.dt_s, Range::open_closed(0.0, 60.0), "s");
  s.horizon_steps = static_cast<int>(root.integer_or("horizon_steps", s.horizon_steps, 2, 1000));
  s.applied_steps =
      static_cast<int>(root.integer_or("applied_steps", s.applied_steps, 1, s.horizon_steps - 1));
  s.q_diag = per_region(root, "q", 15.0, Range::closed(0.0, 1e12), regions);
  s.r_diag = per_region(root, "r", 1.0, Range::open_closed(0.0, 1e12), regions);
  if (auto w = root.find("slack_weights")) {
    w->expect_object({"frequency", "rocof", "tie", "scheduled"});
    const Range r = Range::open_closed(0.0, 1e12);
    s.eta_frequency = w->number_or("frequency", s.eta_frequency, r, "");
    s.eta_rocof = w->number_or("rocof", s.eta_rocof, r, "");
    s.eta_tie = w->number_or("tie", s.eta_tie, r, "");
    s.eta_scheduled = w->number_or("scheduled", s.eta_scheduled, r, "");
  }
  s.slack_quadratic_weight = root.number_or("slack_quadratic_weight", s.slack_quadratic_weight,
                                            Range::open_closed(0.0, 1e12), "");
  s.frequency_band_hz =
      root.number_or("frequency_band_hz", s.frequency_band_hz, Range::open_closed(0.0, 10.0), "Hz");
  s.rocof_limit_hz_per_s = root.number_or("rocof_limit_hz_per_s", s.rocof_limit_hz_per_s,
                                          Range::open_closed(0.0, 100.0), "Hz/s");
  s.rocof_window_steps = static_cast<int>(
      root.integer_or("rocof_window_steps", s.rocof_window_steps, 1, s.horizon_steps - 1));
  s.tie_limit_pu = root.number_or("tie_limit_pu", s.tie_limit_pu, Range::open_closed(0.0, 100.0),
                                  "pu");
  s.slew_pu_per_step = root.number_or("slew_pu_per_step", s.slew_pu_per_step,
                                      Range::open_closed(0.0, 10.0), "pu per step");
  s.p_star = root.number_or("p_star", s.p_star, Range::closed(0.0, 1.0), "pu");
  s.scheduled_band_pu = root.number_or("scheduled_band_pu", s.scheduled_band_pu,
                                       Range::open_closed(0.0, 10.0), "pu");
  s.embedding = root.choice_or("primary_embedding", "exact", {"exact", "tustin"}) == "tustin"
                    ? PrimaryEmbedding::kTustin
                    : PrimaryEmbedding::kExact;
  s.primary_in_prediction = root.boolean_or("primary_in_prediction", true);
  if (auto o = root.find("observer")) {
    o->expect_object({"q_scale", "r_scale", "hautus_tolerance"});
    c.observer.q_scale =
        o->number_or("q_scale", c.observer.q_scale, Range::open_closed(0.0, 1e12), "");
    c.observer.r_scale =
        o->number_or("r_scale", c.observer.r_scale, Range::open_closed(0.0, 1e12), "");
    c.observer.hautus_tolerance = o->number_or("hautus_tolerance", c.observer.hautus_tolerance,
                                               Range::open(0.0, 1.0), "");
  }
  if (auto q = root.find("qp")) {
    q->expect_object({"max_iterations", "feasibility_tolerance"});
    c.qp.max_iterations =
        static_cast<int>(q->integer_or("max_iterations", c.qp.max_iterations, 1, 1000000));
    c.qp.feasibility_tolerance = q->number_or("feasibility_tolerance", c.qp.feasibility_tolerance,
                                              Range::open(0.0, 1e-2), "");
  }
  c.file = path;
  c.hash = io::file_hash(path);
  return c;
}

io::Json mpc_config_to_json(const MpcConfig& c, const std::vector<std::string>& regions) {
  const MpcSettings& s = c.mpc;
  io::Json q = io::Json::object(), r = io::Json::object();
  for (std::size_t i = 0; i < regions.size(); ++i) {
    q[regions[i]] = s.q_diag[i];
    r[regions[i]] = s.r_diag[i];
  }
  return io::Json{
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
}

}  // namespace ffr::mpc
