#include "model/model_builder.hpp"

#include <cmath>
#include <cstdio>

#include "io/errors.hpp"

namespace ffr::model {
namespace {

constexpr double kTwoPi = 6.28318530717958647692;

// One aggregated machine per unit type (eq. (23)).
std::vector<MachineSummary> aggregate_machines(const Region& region) {
  std::vector<MachineSummary> out;
  const double base = region.base_gw();
  for (const auto& type : unit_types()) {
    double capacity = 0.0;
    ParameterValues weighted;
    const TurbineModel& m = *find_turbine_model(type.model);
    auto inverse = [&m](const std::string& key) {
      for (const auto& spec : m.parameters()) {
        if (spec.key == key) return spec.average_inverse;
      }
      return false;
    };
    for (const auto& u : region.units) {
      if (u.type != type.name || !u.governor || u.capacity_gw <= 0.0) continue;
      capacity += u.capacity_gw;
      for (const auto& [k, v] : u.parameters)
        weighted[k] += u.capacity_gw * (inverse(k) ? 1.0 / v : v);
    }
    if (capacity <= 0.0) continue;
    for (auto& [k, v] : weighted) v = inverse(k) ? capacity / v : v / capacity;
    MachineSummary s;
    s.type = type.name;
    s.model = type.model;
    s.capacity_gw = capacity;
    s.kappa = capacity / base;
    s.static_gain = m.static_gain(weighted);
    s.parameters = std::move(weighted);
    s.first_state = 0;
    s.num_states = 0;
    out.push_back(std::move(s));
  }
  return out;
}

Model assemble(const Grid& grid, const std::vector<std::size_t>& region_ids, bool with_ties,
               long max_states) {
  Model m;
  m.grid_name = grid.name;
  m.grid_file = grid.source_file;
  m.grid_hash = grid.source_hash;
  m.f0_hz = grid.f0_hz;
  m.system_base_gw = grid.system_base_gw;
  m.ufls_deviation_hz = grid.ufls_deviation_hz();
  m.grid_code = grid.grid_code;

  // First pass: sizes and the per-region blocks.
  struct Pending {
    RegionSummary summary;
    std::vector<TurbineBlock> blocks;
  };
  std::vector<Pending> pending;
  int n = 0;
  for (std::size_t id : region_ids) {
    const Region& r = grid.regions[id];
    Pending p;
    RegionSummary& s = p.summary;
    s.name = r.name;
    s.base_gw = r.base_gw();
    s.inertia_h_s = r.inertia_h_s();
    s.damping_pu = r.damping_pu;
    s.ibr_share = r.ibr_share();
    s.reference_inertia_h_s = r.reference_inertia_h_s;
    s.dimensioning_incident_pu = r.dimensioning_incident_pu;
    s.dimensioning_incident_given = r.dimensioning_incident_given;
    s.first_state = n;
    s.frequency_state = n++;
    s.machines = aggregate_machines(r);
    s.beta_pu = r.damping_pu;
    for (auto& mach : s.machines) {
      TurbineBlock b = find_turbine_model(mach.model)->block(mach.parameters);
      mach.first_state = n;
      mach.num_states = static_cast<int>(b.A.rows());
      n += mach.num_states;
      s.beta_pu += mach.kappa * mach.static_gain;
      p.blocks.push_back(std::move(b));
    }
    s.num_states = n - s.first_state;
    pending.push_back(std::move(p));
  }
  std::vector<const TieLine*> ties;
  if (with_ties) {
    for (const auto& t : grid.tie_lines) ties.push_back(&t);
  }
  const int num_regions = static_cast<int>(pending.size());
  const int num_ties = static_cast<int>(ties.size());
  const int first_tie = n;
  n += num_ties;
  if (n > max_states) throw InputError(too_many_states_message(grid, n, max_states));

  m.A = Eigen::MatrixXd::Zero(n, n);
  m.B_disturbance = Eigen::MatrixXd::Zero(n, num_regions);
  m.B_ibr = Eigen::MatrixXd::Zero(n, num_regions);
  m.C = Eigen::MatrixXd::Zero(num_regions + num_ties, n);
  m.state_names.resize(static_cast<std::size_t>(n));
  m.state_units.resize(static_cast<std::size_t>(n));

  for (int i = 0; i < num_regions; ++i) {
    RegionSummary& s = pending[static_cast<std::size_t>(i)].summary;
    const int f = s.frequency_state;
    const double two_h = 2.0 * s.inertia_h_s;
    m.A(f, f) = -s.damping_pu / two_h;
    m.B_disturbance(f, i) = 1.0 / two_h;
    m.B_ibr(f, i) = s.ibr_share / two_h;
    m.C(i, f) = 1.0;
    m.state_names[static_cast<std::size_t>(f)] = s.name + ".df";
    m.state_units[static_cast<std::size_t>(f)] = "pu of f0";
    m.output_names.push_back("df_" + s.name);
    m.output_units.push_back("pu of f0");
    for (std::size_t k = 0; k < s.machines.size(); ++k) {
      const MachineSummary& mach = s.machines[k];
      const TurbineBlock& b = pending[static_cast<std::size_t>(i)].blocks[k];
      const int o = mach.first_state, ns = mach.num_states;
      m.A.block(o, o, ns, ns) = b.A;
      m.A.block(o, f, ns, 1) = -b.B;  // the block's input is -Δf
      m.A.block(f, o, 1, ns) = mach.kappa * b.C / two_h;
      for (int j = 0; j < ns; ++j) {
        m.state_names[static_cast<std::size_t>(o + j)] =
            s.name + "." + mach.type + "." + b.state_names[static_cast<std::size_t>(j)];
        m.state_units[static_cast<std::size_t>(o + j)] = "pu of " + mach.type + " rating";
      }
    }
  }

  const double kf = grid.tie_frequency_unit == "hz" ? grid.f0_hz : 1.0;
  // Map grid region index -> position in this model.
  std::vector<int> position(grid.regions.size(), -1);
  for (int i = 0; i < num_regions; ++i) position[region_ids[static_cast<std::size_t>(i)]] = i;
  for (int l = 0; l < num_ties; ++l) {
    const TieLine& t = *ties[static_cast<std::size_t>(l)];
    const int a = position[t.from_index], b = position[t.to_index];
    const RegionSummary& ra = pending[static_cast<std::size_t>(a)].summary;
    const RegionSummary& rb = pending[static_cast<std::size_t>(b)].summary;
    const int x = first_tie + l;
    TieSummary ts;
    ts.name = t.name;
    ts.from = t.from;
    ts.to = t.to;
    ts.from_region = a;
    ts.to_region = b;
    ts.state = x;
    ts.synchronizing_gw = t.synchronizing_gw;
    ts.synchronizing_derived = t.synchronizing_derived;
    ts.coefficient_per_s = kTwoPi * kf * t.synchronizing_gw / grid.system_base_gw;
    ts.limit_pu = t.limit_pu;
    m.A(x, ra.frequency_state) += ts.coefficient_per_s;
    m.A(x, rb.frequency_state) -= ts.coefficient_per_s;
    m.A(ra.frequency_state, x) -= grid.system_base_gw / ra.base_gw / (2.0 * ra.inertia_h_s);
    m.A(rb.frequency_state, x) += grid.system_base_gw / rb.base_gw / (2.0 * rb.inertia_h_s);
    m.C(num_regions + l, x) = 1.0;
    m.state_names[static_cast<std::size_t>(x)] = "tie." + t.name;
    m.state_units[static_cast<std::size_t>(x)] =
        "pu of " + format_number(grid.system_base_gw) + " GW";
    m.output_names.push_back("ptie_" + t.name);
    m.output_units.push_back(m.state_units[static_cast<std::size_t>(x)]);
    m.tie_lines.push_back(std::move(ts));
  }
  for (auto& p : pending) m.regions.push_back(std::move(p.summary));
  return m;
}

}  // namespace

long count_states(const Grid& grid) {
  long n = static_cast<long>(grid.tie_lines.size());
  for (const Region& r : grid.regions) {
    n += 1;
    for (const MachineSummary& mach : aggregate_machines(r))
      n += static_cast<long>(find_turbine_model(mach.model)->block(mach.parameters).A.rows());
  }
  return n;
}

std::string too_many_states_message(const Grid& grid, long states, long max_states) {
  const double gb = 8.0 * static_cast<double>(states) * static_cast<double>(states) / 1e9;
  const double limit_gb = 8.0 * static_cast<double>(max_states) * static_cast<double>(max_states) / 1e9;
  char line[640];
  std::snprintf(line, sizeof line,
                ": the model would have %ld states (%zu regions, %zu tie-lines): its dense A "
                "matrix alone takes %.3g GB, and model.json writes all %.3g of its entries; the "
                "limit is %ld states (%.3g GB) (use a grid with fewer regions, or raise the "
                "limit with build-model --max-states)",
                states, grid.regions.size(), grid.tie_lines.size(), gb,
                static_cast<double>(states) * static_cast<double>(states), max_states, limit_gb);
  return grid.source_file + line;
}

Model build_model(const Grid& grid, long max_states) {
  std::vector<std::size_t> ids(grid.regions.size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  return assemble(grid, ids, true, max_states);
}

Model build_isolated_region_model(const Grid& grid, std::size_t region_index) {
  if (region_index >= grid.regions.size()) {
    throw InputError("build_isolated_region_model: region index " + std::to_string(region_index) +
                     " out of range; the grid has " + std::to_string(grid.regions.size()) +
                     " regions");
  }
  return assemble(grid, {region_index}, false, kDefaultMaxStates);
}

}  // namespace ffr::model
