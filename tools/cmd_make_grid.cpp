// ffr make-grid --regions N --topology chain|ring|mesh --seed S -o grid.json: a valid synthetic
// grid (ffr.grid/1) for scaling studies: a random but physical mix of steam, gas and hydro
// units per region (Kundur's and Rowen's typical parameters, as the KSA case uses), IBR shares,
// damping, and tie-lines on the chosen graph. The same seed gives the same file.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "io/atomic_write.hpp"
#include "io/json_writer.hpp"
#include "io/interrupt.hpp"
#include "io/output_guard.hpp"
#include "io/json_reader.hpp"
#include "io/random.hpp"
#include "io/errors.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"

namespace ffr::tools {
namespace {

struct MakeGridOptions {
  int regions = 4;
  std::string topology = "ring";
  long long seed = 1;
  std::string output;
  bool quiet = false;
  long max_states = model::kDefaultMaxStates;
};

io::Json make_grid(const MakeGridOptions& o) {
  io::SplitMix64 rng(static_cast<std::uint64_t>(o.seed));
  io::Json g;
  g["schema"] = "ffr.grid/1";
  g["name"] = "synthetic-" + o.topology + "-" + std::to_string(o.regions) + "-seed" +
              std::to_string(o.seed);
  g["description"] = "Synthetic grid from ffr make-grid (--regions " + std::to_string(o.regions) +
                     " --topology " + o.topology + " --seed " + std::to_string(o.seed) +
                     "): not a real system.";
  g["f0_hz"] = 60.0;
  g["ufls_threshold_hz"] = 59.85;
  g["tie_line_model"] = {{"synchronizing_angle_deg", 30.0}, {"frequency_unit", "pu"},
                         {"default_limit_pu", 0.2}};
  g["turbine_parameter_sets"] = {
      {"steam_reheat_kundur",
       {{"model", "steam_reheat"}, {"source", "Kundur 1994 Sec. 9.1"}, {"r_pu", 0.05},
        {"t_g_s", 0.2}, {"t_ch_s", 0.3}, {"t_rh_s", 7.0}, {"f_hp", 0.3}}},
      {"gas_rowen_1983",
       {{"model", "gas_rowen"}, {"source", "Rowen 1983, linearised"}, {"w", 25.0}, {"y_s", 0.05},
        {"z", 1.0}, {"k3", 0.77}, {"a", 1.0}, {"b_s", 0.05}, {"c", 1.0}, {"t_f_s", 0.4},
        {"t_cd_s", 0.2}, {"torque_gain", 1.3}}},
      {"hydro_kundur",
       {{"model", "hydro"}, {"source", "Kundur 1994 Secs. 9.1-9.2"}, {"r_p_pu", 0.05},
        {"r_t_pu", 0.38}, {"t_r_s", 5.0}, {"t_g_s", 0.2}, {"t_w_s", 1.0}}}};
  const char* types[] = {"steam", "gas", "hydro"};
  const char* sets[] = {"steam_reheat_kundur", "gas_rowen_1983", "hydro_kundur"};
  const double h_lo[] = {4.0, 3.0, 2.5}, h_hi[] = {7.0, 6.0, 4.0};
  io::Json regions = io::Json::array();
  double total = 0.0;
  for (int i = 0; i < o.regions; ++i) {
    io::Json units = io::Json::array();
    const int n_units = 1 + static_cast<int>(rng.uniform() * 3.0);
    double sync = 0.0;
    for (int u = 0; u < n_units; ++u) {
      const int t = std::min(2, static_cast<int>(rng.uniform() * 3.0));
      const double cap = rng.uniform(1.0, 8.0);
      sync += cap;
      units.push_back({{"type", types[t]},
                       {"capacity_gw", cap},
                       {"inertia_h_s", rng.uniform(h_lo[t], h_hi[t])},
                       {"parameter_set", sets[t]}});
    }
    const double share = rng.uniform(0.1, 0.5);
    const double ibr = share / (1.0 - share) * sync;
    total += sync + ibr;
    regions.push_back({{"name", "R" + std::to_string(i + 1)},
                       {"damping_pu", rng.uniform(0.8, 1.2)},
                       {"ibr_capacity_gw", ibr},
                       {"units", units}});
  }
  g["regions"] = regions;
  // System base: four average regions, as KSA's 120 GW is about its four regions' total.
  g["system_base_gw"] = 4.0 * total / o.regions;
  io::Json ties = io::Json::array();
  auto tie = [&](int a, int b) {
    ties.push_back({{"from", "R" + std::to_string(a + 1)},
                    {"to", "R" + std::to_string(b + 1)},
                    {"capacity_gw", rng.uniform(1.0, 6.0)}});
  };
  const int n = o.regions;
  for (int i = 0; i + 1 < n; ++i) tie(i, i + 1);
  if ((o.topology == "ring" || o.topology == "mesh") && n > 2) tie(n - 1, 0);
  if (o.topology == "mesh" && n > 3)
    for (int i = 0; i + 2 < n; i += 2) tie(i, i + 2);
  g["tie_lines"] = ties;
  return g;
}

void run(const MakeGridOptions& o) {
  io::check_output_file("-o", o.output, {});
  io::set_interrupt_outputs(o.output.c_str());
  const io::Json g = make_grid(o);
  // Validated like any grid before it is written; and refused if build-model would refuse it.
  const model::Grid grid = model::parse_grid(g, o.output);
  const long states = model::count_states(grid);
  if (states > o.max_states) {
    const long per_region = (states + o.regions - 1) / o.regions;
    throw InputError("make-grid: --regions " + std::to_string(o.regions) + " gives a model of " +
                     std::to_string(states) + " states, above build-model's limit of " +
                     std::to_string(o.max_states) + " (about " + std::to_string(per_region) +
                     " states a region: give at most about " +
                     std::to_string(o.max_states / per_region) +
                     " regions, or raise the limit with --max-states here and in build-model)");
  }
  io::write_json_atomic(o.output, g);
  if (!o.quiet) {
    std::printf("wrote %s: %d regions, %zu tie-lines (%s), seed %lld\n", o.output.c_str(),
                o.regions, g["tie_lines"].size(), o.topology.c_str(), o.seed);
  }
}

}  // namespace

void register_make_grid(CLI::App& app) {
  auto opts = std::make_shared<MakeGridOptions>();
  CLI::App* sub = app.add_subcommand(
      "make-grid", "Write a valid synthetic grid (ffr.grid/1) for scaling studies.");
  sub->add_option("--regions", opts->regions, "number of regions")->required()->check(CLI::Range(1, 10000));
  sub->add_option("--topology", opts->topology, "tie-line graph: chain, ring or mesh (default ring)")
      ->check(CLI::IsMember({"chain", "ring", "mesh"}));
  sub->add_option("--seed", opts->seed, "random seed (default 1)")->check(CLI::Range(0LL, 9007199254740991LL));
  sub->add_option("-o,--output", opts->output, "grid file to write")->required();
  sub->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  sub->add_option("--max-states", opts->max_states,
                  "refuse a grid whose model has more states than this (build-model's limit, "
                  "default 5000)")
      ->check(CLI::Range(1L, 1000000L));
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
