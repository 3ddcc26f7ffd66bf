#include "closedloop/run_inputs.hpp"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/provenance.hpp"
#include "model/grid.hpp"

namespace ffr::closedloop {
namespace {

using sim::Secondary;
// Relative agreement of the two controllers' observers: both come from the same reduced
// model and observer settings, so they differ by rounding at most.
constexpr double kHandoverObserverTolerance = 1e-9;

std::string list_names(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// ---- Remark 3 hand-over: the second controller must continue the first one's loop ----------------
// The observer keeps running through the hand-over (it is driven by the measured total
// injection μ, so it needs no switch), so the second controller must have the same observer;
// and the same grid, regions, reduced model and timing.
void check_handover_controller(const mpc::Controller& first, const mpc::Controller& second,
                               const std::string& first_path, const std::string& path) {
  const std::string why = " (the controller the MPC continues with after the hand-over; design it "
                          "from the same reduced.json with the ffr.mpc/1 settings of " +
                          first.settings_file.file + " and \"primary_in_prediction\": false)";
  if (second.settings.primary_in_prediction)
    throw InputError(path + ": /settings/primary_in_prediction: got true; expected false" + why);
  if (second.settings.embedding != mpc::PrimaryEmbedding::kExact)
    throw InputError(path + ": /settings/primary_embedding: got \"tustin\"; expected \"exact\"" +
                     why);
  if (second.grid_hash != first.grid_hash)
    throw InputError(path + ": /source/grid_hash_sha256: got \"" + second.grid_hash +
                     "\"; expected \"" + first.grid_hash + "\", the grid of " + first_path + why);
  if (second.region_names != first.region_names)
    throw InputError(path + ": /regions: got " + list_names(second.region_names) + "; expected " +
                     list_names(first.region_names) + why);
  if (second.reduced.hash != first.reduced.hash)
    throw InputError(path + ": /source/reduced/hash_sha256: got \"" + second.reduced.hash +
                     "\"; expected \"" + first.reduced.hash + "\", the reduced model of " +
                     first_path + why);
  const auto same_int = [&](const char* key, int a, int b) {
    if (a != b)
      throw InputError(path + ": /settings/" + key + ": got " + std::to_string(b) + "; expected " +
                       std::to_string(a) + ", as " + first_path + why);
  };
  same_int("horizon_steps", first.settings.horizon_steps, second.settings.horizon_steps);
  same_int("applied_steps", first.settings.applied_steps, second.settings.applied_steps);
  if (second.settings.dt_s != first.settings.dt_s)
    throw InputError(path + ": /settings/dt_s: got " + format_number(second.settings.dt_s) +
                     "; expected " + format_number(first.settings.dt_s) + ", as " + first_path +
                     why);
  // The same observer, to rounding (both are designed from the same matrices).
  const std::pair<const char*, std::pair<const Eigen::MatrixXd*, const Eigen::MatrixXd*>> obs[] = {
      {"A", {&first.observer_A, &second.observer_A}},
      {"B_ibr", {&first.observer_B_ibr, &second.observer_B_ibr}},
      {"C", {&first.observer_C, &second.observer_C}},
      {"gain", {&first.observer_gain, &second.observer_gain}}};
  for (const auto& [key, mats] : obs) {
    const Eigen::MatrixXd& a = *mats.first;
    const Eigen::MatrixXd& b = *mats.second;
    const double scale = std::max(1.0, a.cwiseAbs().maxCoeff());
    if (a.rows() != b.rows() || a.cols() != b.cols() ||
        (a - b).cwiseAbs().maxCoeff() > kHandoverObserverTolerance * scale)
      throw InputError(path + ": /observer/" + key + ": differs from the observer of " +
                       first_path + "; expected the same observer" + why);
  }
}

}  // namespace

RunInputs load_run(const std::string& scenario_path, const io::ReadOptions& options) {
  return load_run(sim::load_scenario(scenario_path), nullptr, options);
}

io::Json artifacts_json(const RunInputs& in) {
  io::Json artifacts = io::Json::object();
  if (in.primary)
    artifacts["primary"] = {{"file", in.primary->file},
                            {"hash_sha256", in.primary->hash},
                            {"payload_hash_sha256", in.primary->payload_hash},
                            {"edited", in.primary->edited}};
  if (in.controller) {
    const mpc::Controller& k = *in.controller;
    io::Json inputs = io::Json::array();
    for (const mpc::InputRecord* r : {&k.reduced, &k.primary})
      if (r->edited) inputs.push_back(r->file);
    artifacts["controller"] = {{"file", k.file},
                               {"hash_sha256", k.hash},
                               {"payload_hash_sha256", k.payload_hash},
                               {"edited", k.edited},
                               {"designed_from_edited", inputs}};
  }
  if (in.handover_controller) {  // Remark 3 hand-over
    const mpc::Controller& k = *in.handover_controller;
    artifacts["handover_controller"] = {{"file", k.file},
                                        {"hash_sha256", k.hash},
                                        {"payload_hash_sha256", k.payload_hash},
                                        {"edited", k.edited}};
  }
  artifacts["accept_edited"] = in.accept_edited;
  return artifacts;
}

RunInputs load_run(sim::Scenario scenario, ArtifactCache* cache, const io::ReadOptions& options) {
  RunInputs in;
  in.accept_edited = options.accept_edited;
  in.scenario = std::move(scenario);
  sim::Scenario& s = in.scenario;
  std::string grid_hash;
  if (cache && cache->file_hash.find(s.grid_path) != cache->file_hash.end()) {
    grid_hash = cache->file_hash.find(s.grid_path)->second;
  } else {
    grid_hash = io::file_hash(s.grid_path);
    if (cache) cache->file_hash[s.grid_path] = grid_hash;
  }
  io::Origins set_by;  // where the grid_set values came from, for parse_grid's messages
  const io::Json grid_doc = sim::patched_grid_document(s, &set_by);
  const model::Grid grid = model::parse_grid(grid_doc, s.grid_path, &set_by);
  in.model = model::build_model(grid);
  in.model.grid_hash = grid_hash;  // the file's: artifacts are checked against the unpatched grid
  std::vector<std::string> names;
  for (const auto& r : grid.regions) names.push_back(r.name);
  sim::resolve_events(s, names);
  const sim::ControlSpec& c = s.control;
  if (!c.present) return in;
  if (c.primary) {
    if (cache) {
      auto it = cache->primary.find(c.primary_path);
      if (it == cache->primary.end())
        it = cache->primary.emplace(c.primary_path, primary::read_primary(c.primary_path, options)).first;
      in.primary = it->second;
    } else {
      in.primary = primary::read_primary(c.primary_path, options);
    }
    if (in.primary->grid_hash != grid_hash) {
      throw InputError(c.primary_path + ": /source/grid_hash_sha256: got \"" +
                       in.primary->grid_hash + "\"; expected \"" + grid_hash + "\", the hash of " +
                       s.grid_path + " (stale or made for another grid: re-run ffr design-primary " +
                       s.grid_path + " -o " + c.primary_path + ")");
    }
    if (in.primary->edited)
      std::fprintf(stderr, "warning: %s was edited after ffr wrote it; used as it is "
                           "(--accept-edited; recorded in metrics.json)\n",
                   in.primary->file.c_str());
    if (in.primary->region_names != names) {
      throw InputError(c.primary_path + ": /regions: got " + list_names(in.primary->region_names) +
                       "; expected the regions of " + s.grid_path + " (" + list_names(names) +
                       ") in that order (the file was edited or truncated: re-run ffr "
                       "design-primary " + s.grid_path + " -o " + c.primary_path + ")");
    }
  }
  if (!c.controller_path.empty()) {
    if (cache) {
      auto it = cache->controller.find(c.controller_path);
      if (it == cache->controller.end())
        it = cache->controller.emplace(c.controller_path, mpc::read_controller(c.controller_path, options))
                 .first;
      in.controller = it->second;
    } else {
      in.controller = mpc::read_controller(c.controller_path, options);
    }
    const mpc::Controller& k = *in.controller;
    if (k.edited)
      std::fprintf(stderr, "warning: %s was edited after ffr wrote it; used as it is "
                           "(--accept-edited; recorded in metrics.json)\n", k.file.c_str());
    // Stale: an input the controller was designed from has changed since (when it is present).
    const std::string rerun = "ffr design-controller --reduced " + k.reduced.file + " --primary " +
                              k.primary.file + " --mpc " + k.settings_file.file + " -o " +
                              c.controller_path;
    std::map<std::string, std::string>* hashes = cache ? &cache->file_hash : nullptr;
    io::check_input_not_stale(c.controller_path, "/source/reduced/hash_sha256", "reduced model",
                               k.reduced.file, k.reduced.hash, rerun, hashes);
    io::check_input_not_stale(c.controller_path, "/source/primary/hash_sha256",
                               "primary design", k.primary.file, k.primary.hash, rerun, hashes);
    io::check_input_not_stale(c.controller_path, "/source/mpc_settings/hash_sha256",
                               "version of the MPC settings", k.settings_file.file,
                               k.settings_file.hash, rerun, hashes);
    if (k.grid_hash != grid_hash) {
      throw InputError(c.controller_path + ": /source/grid_hash_sha256: got \"" + k.grid_hash +
                       "\"; expected \"" + grid_hash + "\", the hash of " + s.grid_path +
                       " (stale or made for another grid: re-run reduce-model, design-primary "
                       "and design-controller)");
    }
    if (k.region_names != names) {
      throw InputError(c.controller_path + ": /regions: got " + list_names(k.region_names) +
                       "; expected the regions of " + s.grid_path + " (" + list_names(names) +
                       ") in that order (the file was edited or truncated: re-run " + rerun + ")");
    }
    const std::vector<std::string> ties(in.model.output_names.begin() + in.model.num_regions(),
                                        in.model.output_names.end());
    if (k.tie_names != ties) {
      throw InputError(c.controller_path + ": /tie_names: got " + list_names(k.tie_names) +
                       "; expected the tie-lines of " + s.grid_path + " (" + list_names(ties) + ")");
    }
    if (c.secondary == Secondary::kMpc) {
      if (k.settings.embedding != mpc::PrimaryEmbedding::kExact) {
        throw InputError(c.controller_path +
                         ": /settings/primary_embedding: got \"tustin\"; expected \"exact\" (the "
                         "runner feeds the plant's continuous primary states to the prediction; "
                         "the Tustin embedding is measured by design-controller, not run)");
      }
      if (k.settings.primary_in_prediction != c.primary) {
        throw InputError(
            c.controller_path + ": /settings/primary_in_prediction: got " +
            (k.settings.primary_in_prediction ? "true" : "false") + "; expected " +
            (c.primary ? "true" : "false") + " to match the scenario's control.primary (" +
            s.source_file + "; design the controller with the matching ffr.mpc/1 setting)");
      }
      if (c.primary && k.primary.hash != in.primary->hash) {
        throw InputError(c.controller_path + ": /source/primary/hash_sha256: got \"" +
                         k.primary.hash + "\"; expected \"" + in.primary->hash + "\", the hash of " +
                         c.primary_path + " (the scenario's primary design; re-run "
                         "design-controller with it)");
      }
    }
  }
  if (c.handover.present && in.controller) {
    const std::string& hp = c.handover.controller_path;
    if (cache) {
      auto it = cache->controller.find(hp);
      if (it == cache->controller.end())
        it = cache->controller.emplace(hp, mpc::read_controller(hp, options)).first;
      in.handover_controller = it->second;
    } else {
      in.handover_controller = mpc::read_controller(hp, options);
    }
    check_handover_controller(*in.controller, *in.handover_controller, c.controller_path, hp);
  }
  for (const auto& [region, value] : c.initial_disturbance) {
    if (std::find(names.begin(), names.end(), region) == names.end()) {
      throw InputError(s.source_file + ": " + c.initial_disturbance_pointer + "/" + region +
                       ": unknown region; expected one of " + list_names(names));
    }
    (void)value;
  }
  return in;
}

}  // namespace ffr::closedloop
