// ffr make-grid --regions N --topology chain|ring|mesh --seed S [--f0-hz 50|60] -o grid.json: a
// valid synthetic grid (ffr.grid/1) for scaling studies: a random but physical mix of steam, gas
// and hydro units per region (Kundur's and Rowen's typical parameters, as the KSA case uses), IBR
// shares, damping, and tie-lines on the chosen graph; a grid-code block for its f0 and per-region
// dimensioning incidents that its IBR's primary control can ride through (docs/grid.md,
// "make-grid"). The same seed gives the same file.
#include <algorithm>
#include <cmath>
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
#include "primary/primary_cost.hpp"
#include "primary/primary_design.hpp"

namespace ffr::tools {
namespace {

struct MakeGridOptions {
  int regions = 4;
  std::string topology = "ring";
  long long seed = 1;
  std::string output;
  bool quiet = false;
  long max_states = model::kDefaultMaxStates;
  double f0_hz = 60.0;
};

// The grid-code block for f0 (docs/grid.md, "make-grid").
io::Json grid_code(double f0) {
  if (f0 == 50.0)
    return {{"source", "ENTSO-E-like (continental Europe): UFLS at the first stage of low-frequency "
                       "demand disconnection, 49.0 Hz (Network Code on Emergency and Restoration, "
                       "Annex); over-frequency symmetric, 51.0 Hz; RoCoF 1 Hz/s over 0.5 s; "
                       "recovery into +-50 mHz within 15 min (System Operation Guideline, Annex III)"},
            {"ufls_threshold_hz", 49.0},
            {"over_frequency_threshold_hz", 51.0},
            {"rocof_limit_hz_per_s", 1.0},
            {"rocof_window_s", 0.5},
            {"recovery_band_hz", 0.05},
            {"recovery_time_s", 900.0}};
  return {{"source", "KSA-like (configs/ksa-2030.json, the paper's case): UFLS 59.85 Hz, "
                     "over-frequency 60.15 Hz, RoCoF 1 Hz/s over 0.5 s, recovery into +-0.05 Hz "
                     "within 60 s"},
          {"ufls_threshold_hz", 59.85},
          {"over_frequency_threshold_hz", 60.15},
          {"rocof_limit_hz_per_s", 1.0},
          {"rocof_window_s", 0.5},
          {"recovery_band_hz", 0.05},
          {"recovery_time_s", 60.0}};
}

// The largest single machine of a make-grid unit (a fleet of 1-8 GW), GW.
constexpr double kLargestMachineGw = 1.0;
// The share of the UFLS margin an incident may use at the IBR's full primary capability, so that
// the UFLS-constrained design keeps a feasible set of some size (not one corner of its bounds).
constexpr double kFeasibleShare = 0.7;
// The smallest incident make-grid writes (pu): a region that cannot ride through even this is
// refused.
constexpr double kSmallestIncidentPu = 1e-3;

// The isolated nadir (Hz) of region `i` for a 1 pu loss with the IBR's primary control at its
// full capability: the best of five corners of the design bounds (H_c, D_c and K̄_d at their upper
// bounds, γ in {0, 1/4, 1/2, 3/4, 1}), the design's converter and horizon (primary::DesignSettings
// defaults, as configs/primary/scaling.json). Linear: the nadir of a loss d is d times this.
double best_nadir_per_pu(const model::Grid& grid, std::size_t i) {
  const primary::DesignSettings d;
  primary::CostSettings cost = d.cost;
  cost.disturbance_pu = -1.0;
  const primary::RegionProblem p = primary::make_region_problem(
      model::build_isolated_region_model(grid, i), d.converter, cost);
  double best = -1e300;
  for (double gamma : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const primary::PrimaryParameters theta{d.bounds.upper[0], d.bounds.upper[1],
                                           d.bounds.upper[2], gamma};
    best = std::max(best, primary::isolated_nadir_hz(p, theta));
  }
  return best;
}

// Each region's dimensioning incident: its largest single machine, min(largest unit, 1 GW) /
// S_T(i), reduced where the isolated nadir at the IBR's full capability would use more than
// kFeasibleShare of the distance to UFLS + the design margin; the reduction is written into the
// region's note. Returns the lines to print.
std::vector<std::string> set_incidents(io::Json& g) {
  const model::Grid grid = model::parse_grid(g, "make-grid");
  const double ufls = grid.ufls_deviation_hz();  // < 0
  const double margin = primary::DesignSettings{}.nadir_margin_hz;
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < grid.regions.size(); ++i) {
    io::Json& r = g["regions"][i];
    double largest = 0.0, total = r["ibr_capacity_gw"].get<double>();
    for (const auto& u : r["units"]) {
      largest = std::max(largest, u["capacity_gw"].get<double>());
      total += u["capacity_gw"].get<double>();
    }
    const double nominal = std::min(largest, kLargestMachineGw) / total;
    const double per_pu = best_nadir_per_pu(grid, i);  // < 0
    const double feasible = kFeasibleShare * (-ufls - margin) / -per_pu;
    const std::string name = r["name"].get<std::string>();
    if (!(feasible >= kSmallestIncidentPu)) {
      char msg[512];
      std::snprintf(msg, sizeof msg,
                    "make-grid: region %s cannot ride through a loss of %g pu: its isolated nadir "
                    "with the IBR's full primary capability is %.4g Hz per pu, so even that loss "
                    "would reach UFLS (%.4g Hz) less the design margin (%.3g Hz); try another "
                    "--seed",
                    name.c_str(), kSmallestIncidentPu, per_pu, ufls, margin);
      throw InputError(msg);
    }
    double incident = nominal;
    if (feasible < nominal) {
      incident = feasible;
      char note[512];
      std::snprintf(note, sizeof note,
                    "dimensioning_incident_pu reduced by make-grid from %.4g (largest machine "
                    "%.3g GW / S_T %.3g GW) to %.4g: with the IBR's full primary capability "
                    "the isolated nadir is %.4g Hz per pu, and %.0f %% of the way to UFLS "
                    "(%.4g Hz) less the design margin (%.3g Hz) allows %.4g pu",
                    nominal, std::min(largest, kLargestMachineGw), total, incident, per_pu,
                    100.0 * kFeasibleShare, ufls, margin, feasible);
      r["note"] = note;
      char line[160];
      std::snprintf(line, sizeof line, "%s %.4g -> %.4g pu", name.c_str(), nominal, incident);
      lines.push_back(line);
    }
    r["dimensioning_incident_pu"] = incident;
  }
  return lines;
}

io::Json make_grid(const MakeGridOptions& o) {
  io::SplitMix64 rng(static_cast<std::uint64_t>(o.seed));
  io::Json g;
  g["schema"] = "ffr.grid/1";
  g["name"] = "synthetic-" + o.topology + "-" + std::to_string(o.regions) + "-seed" +
              std::to_string(o.seed);
  g["description"] = "Synthetic grid from ffr make-grid (--regions " + std::to_string(o.regions) +
                     " --topology " + o.topology + " --seed " + std::to_string(o.seed) +
                     "): not a real system.";
  g["f0_hz"] = o.f0_hz;
  g["grid_code"] = grid_code(o.f0_hz);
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
  io::Json g = make_grid(o);
  // Validated like any grid before it is written; and refused if build-model would refuse it.
  const long states = model::count_states(model::parse_grid(g, o.output));
  if (states > o.max_states) {
    const long per_region = (states + o.regions - 1) / o.regions;
    throw InputError("make-grid: --regions " + std::to_string(o.regions) + " gives a model of " +
                     std::to_string(states) + " states, above build-model's limit of " +
                     std::to_string(o.max_states) + " (about " + std::to_string(per_region) +
                     " states a region: give at most about " +
                     std::to_string(o.max_states / per_region) +
                     " regions, or raise the limit with --max-states here and in build-model)");
  }
  const std::vector<std::string> adjusted = set_incidents(g);
  model::parse_grid(g, o.output);  // the incidents in range, as any grid
  io::write_json_atomic(o.output, g);
  if (!o.quiet) {
    std::printf("wrote %s: %d regions, %zu tie-lines (%s), seed %lld, f0 %g Hz (grid code: "
                "UFLS %g Hz)\n",
                o.output.c_str(), o.regions, g["tie_lines"].size(), o.topology.c_str(), o.seed,
                o.f0_hz, g["grid_code"]["ufls_threshold_hz"].get<double>());
    if (!adjusted.empty()) {
      // One line: the regions whose largest machine is more than their IBR's primary control
      // can ride through (the first ten named; every reduction is in its region's note).
      std::string list;
      for (std::size_t k = 0; k < adjusted.size() && k < 10; ++k)
        list += (k ? ", " : "") + adjusted[k];
      if (adjusted.size() > 10) list += ", ...";
      std::printf("dimensioning incidents of %zu of %d regions reduced to what the IBR's primary "
                  "control can ride through (the regions' notes say why): %s\n",
                  adjusted.size(), o.regions, list.c_str());
    }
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
  sub->add_option("--f0-hz", opts->f0_hz,
                  "nominal frequency: 60 (default; KSA-like grid code) or 50 (ENTSO-E-like)")
      ->check(CLI::IsMember({50.0, 60.0}));
  sub->add_flag("-q,--quiet", opts->quiet, "print nothing on success");
  sub->add_option("--max-states", opts->max_states,
                  "refuse a grid whose model has more states than this (build-model's limit, "
                  "default 5000)")
      ->check(CLI::Range(1L, 1000000L));
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
