#include "closedloop/run_inputs.hpp"

#include <algorithm>
#include <cstdio>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/provenance.hpp"
#include "model/grid.hpp"

namespace ffr::closedloop {
namespace {

using sim::Secondary;

std::string list_names(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
  return out;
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
