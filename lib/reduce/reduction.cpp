#include "reduce/reduction.hpp"

#include <cmath>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "lti/balanced_truncation.hpp"
#include "lti/gramians.hpp"
#include "lti/hinf_norm.hpp"

namespace ffr::reduce {

void ReductionOptions::Validate() const {
  if (order < 1)
    throw InputError("reduction: order = " + std::to_string(order) + "; expected >= 1");
  if (!(energy > 0.0 && energy <= 1.0)) {
    throw InputError("reduction: energy = " + format_number(energy) +
                     "; expected a number in (0, 1]");
  }
  if (!(hinf_bound > 0.0)) {
    throw InputError("reduction: hinf_bound = " + format_number(hinf_bound) + "; expected > 0");
  }
  for (const auto& [name, r] : region_orders) {
    if (r < 1) {
      throw InputError("reduction: order of region \"" + name + "\" = " + std::to_string(r) +
                       "; expected >= 1");
    }
  }
  if (!(minimal.tolerance > 0.0 && minimal.tolerance < 1.0)) {
    throw InputError("reduction: minimal_realization_tolerance = " +
                     format_number(minimal.tolerance) + "; expected a number in (0, 1)");
  }
  if (!(std::abs(step_magnitude_pu) > 0.0 && std::abs(step_magnitude_pu) <= 1.0)) {
    throw InputError("reduction: step_magnitude_pu = " + format_number(step_magnitude_pu) +
                     "; expected a non-zero number in [-1, 1]");
  }
  if (!(step_dt_s > 0.0 && step_horizon_s >= step_dt_s && step_horizon_s / step_dt_s <= 1e6)) {
    throw InputError("reduction: step_horizon_s = " + format_number(step_horizon_s) +
                     ", step_dt_s = " + format_number(step_dt_s) +
                     "; expected 0 < dt <= horizon and at most 1e6 samples");
  }
}

std::vector<double> step_response_hz(const lti::StateSpace& g, double magnitude_pu, double f0_hz,
                                     double horizon_s, double dt_s) {
  const Eigen::Index n = g.A.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = g.A * dt_s;
  aug.topRightCorner(n, 1) = g.B.col(0) * (magnitude_pu * dt_s);
  const Eigen::MatrixXd E = lti::expm(aug);
  const Eigen::MatrixXd phi = E.topLeftCorner(n, n);
  const Eigen::VectorXd gamma = E.topRightCorner(n, 1);
  const long steps = std::lround(horizon_s / dt_s);
  std::vector<double> y(static_cast<std::size_t>(steps + 1));
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  for (long k = 0; k <= steps; ++k) {
    y[static_cast<std::size_t>(k)] = f0_hz * (g.C.row(0) * x)(0);
    x = phi * x + gamma;
  }
  return y;
}

namespace {

double rmse(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s / static_cast<double>(a.size()));
}

int choose_order(const RegionReduction& r, const ReductionOptions& o) {
  const int n = r.order_minimal;
  if (auto it = o.region_orders.find(r.name); it != o.region_orders.end()) {
    return std::min(it->second, n);
  }
  switch (o.rule) {
    case OrderRule::kFixed:
      return std::min(o.order, n);
    case OrderRule::kEnergy:
      for (int k = 1; k <= n; ++k) {
        if (r.rho_by_order[static_cast<std::size_t>(k - 1)] >= o.energy * (1.0 - 1e-15)) return k;
      }
      return n;
    case OrderRule::kHinfBound:
      for (int k = 1; k <= n; ++k) {
        if (r.error_bound_by_order[static_cast<std::size_t>(k - 1)] <= o.hinf_bound) return k;
      }
      return n;
  }
  return n;
}

double dc_gain(const lti::StateSpace& g) { return -(g.C * g.A.partialPivLu().solve(g.B))(0, 0); }

RegionReduction reduce_region(const model::Model& region_model, const ReductionOptions& o,
                              double f0_hz) {
  RegionReduction r;
  r.name = region_model.regions[0].name;
  r.full = {region_model.A, region_model.B_disturbance, region_model.C};
  r.order_full = r.full.num_states();
  const lti::MinimalRealization mr = lti::minimal_realization(r.full, o.minimal);
  if (mr.order_minimal == 0) {
    throw NumericalError("reduce-model: the minimal realisation of region \"" + r.name +
                         "\" has no states (" + std::to_string(r.order_full) +
                         " removed; tolerance " + format_number(o.minimal.tolerance) +
                         " too loose? every rank decision with a reciprocal condition number "
                         "below it drops the block; the default is 1e-8)");
  }
  r.minimal = mr.system;
  r.order_minimal = mr.order_minimal;
  r.hsv = lti::hankel_singular_values(r.minimal);
  const int n = r.order_minimal;
  const double total = r.hsv.sum(), total_sq = r.hsv.squaredNorm();
  const std::vector<double> y_full =
      step_response_hz(r.full, o.step_magnitude_pu, f0_hz, o.step_horizon_s, o.step_dt_s);
  std::vector<lti::StateSpace> truncations;
  for (int k = 1; k <= n; ++k) {
    r.rho_by_order.push_back(r.hsv.head(k).sum() / total);
    r.rho_squared_by_order.push_back(r.hsv.head(k).squaredNorm() / total_sq);
    r.error_bound_by_order.push_back(2.0 * r.hsv.tail(n - k).sum());
    const lti::BalancedTruncation bt = lti::balanced_truncation(r.minimal, k);
    truncations.push_back(bt.reduced);
    r.step_rmse_by_order_hz.push_back(rmse(
        y_full,
        step_response_hz(bt.reduced, o.step_magnitude_pu, f0_hz, o.step_horizon_s, o.step_dt_s)));
  }
  r.order_reduced = choose_order(r, o);
  const auto k = static_cast<std::size_t>(r.order_reduced - 1);
  r.reduced = truncations[k];
  r.rho = r.rho_by_order[k];
  r.rho_squared = r.rho_squared_by_order[k];
  r.error_bound = r.error_bound_by_order[k];
  r.step_rmse_hz = r.step_rmse_by_order_hz[k];
  const lti::HinfNorm e =
      lti::hinf_norm(lti::difference(r.full, r.reduced), o.hinf_relative_tolerance);
  r.error_hinf = e.norm;
  r.error_peak_rad_s = e.peak_frequency_rad_s;
  // The bound is attained with one neglected HSV (Glover 1984); the HSVs themselves are accurate
  // to about 1e-9 sigma_1 each, which is the slack of this check.
  const double slack = (2.0 * (n - r.order_reduced) + 1.0) * 1e-9 * r.hsv(0);
  if (r.error_hinf > r.error_bound + slack) {
    throw NumericalError("reduce-model: region \"" + r.name + "\": the H-infinity error " +
                         format_number(r.error_hinf) + " exceeds the balanced-truncation bound " +
                         format_number(r.error_bound) +
                         " (numerically inaccurate reduction; try another minimal-realisation "
                         "tolerance)");
  }
  r.dc_gain_full = dc_gain(r.full);
  r.dc_gain_reduced = dc_gain(r.reduced);
  return r;
}

}  // namespace

ReducedModel reduce_model(const model::Grid& grid, const ReductionOptions& o) {
  o.Validate();
  for (const auto& [name, order] : o.region_orders) {
    if (grid.region_index(name) < 0) {
      std::string names;
      for (const auto& r : grid.regions) names += (names.empty() ? "\"" : ", \"") + r.name + "\"";
      const std::string where =
          o.settings_file.empty() ? "reduction" : o.settings_file + ": /region_orders/" + name;
      throw InputError(where + ": region \"" + name + "\" is not in grid \"" + grid.name +
                       "\"; expected one of " + names);
    }
  }
  const model::Model full = model::build_model(grid);
  ReducedModel rm;
  rm.grid_name = grid.name;
  rm.grid_file = grid.source_file;
  rm.grid_hash = grid.source_hash;
  rm.f0_hz = grid.f0_hz;
  rm.system_base_gw = grid.system_base_gw;
  rm.options = o;
  rm.num_full_states = full.num_states();
  const int nr = full.num_regions(), nl = full.num_tie_lines();
  int n = 0, n_min = 0;
  for (int i = 0; i < nr; ++i) {
    rm.regions.push_back(reduce_region(
        model::build_isolated_region_model(grid, static_cast<std::size_t>(i)), o, grid.f0_hz));
    rm.regions.back().ibr_share = full.regions[static_cast<std::size_t>(i)].ibr_share;
    rm.region_first_state.push_back(n);
    n += rm.regions.back().order_reduced;
    n_min += rm.regions.back().order_minimal;
  }
  const int first_tie = n;
  n += nl;
  rm.num_minimal_states = n_min + nl;
  rm.A = Eigen::MatrixXd::Zero(n, n);
  rm.B_disturbance = Eigen::MatrixXd::Zero(n, nr);
  rm.B_ibr = Eigen::MatrixXd::Zero(n, nr);
  rm.C = Eigen::MatrixXd::Zero(nr + nl, n);
  for (int i = 0; i < nr; ++i) {
    const RegionReduction& r = rm.regions[static_cast<std::size_t>(i)];
    const int o0 = rm.region_first_state[static_cast<std::size_t>(i)], ri = r.order_reduced;
    rm.A.block(o0, o0, ri, ri) = r.reduced.A;
    rm.B_disturbance.block(o0, i, ri, 1) = r.reduced.B;
    rm.B_ibr.block(o0, i, ri, 1) =
        full.regions[static_cast<std::size_t>(i)].ibr_share * r.reduced.B;
    rm.C.block(i, o0, 1, ri) = r.reduced.C;
    for (int k = 0; k < ri; ++k) rm.state_names.push_back(r.name + ".xr" + std::to_string(k + 1));
    rm.output_names.push_back(full.output_names[static_cast<std::size_t>(i)]);
  }
  for (int l = 0; l < nl; ++l) {
    const model::TieSummary& t = full.tie_lines[static_cast<std::size_t>(l)];
    const int x = first_tie + l;
    const auto a = static_cast<std::size_t>(t.from_region),
               b = static_cast<std::size_t>(t.to_region);
    const int oa = rm.region_first_state[a], ob = rm.region_first_state[b];
    const int ra = rm.regions[a].order_reduced, rb = rm.regions[b].order_reduced;
    rm.A.block(x, oa, 1, ra) += t.coefficient_per_s * rm.regions[a].reduced.C;
    rm.A.block(x, ob, 1, rb) -= t.coefficient_per_s * rm.regions[b].reduced.C;
    rm.A.block(oa, x, ra, 1) -=
        grid.system_base_gw / full.regions[a].base_gw * rm.regions[a].reduced.B;
    rm.A.block(ob, x, rb, 1) +=
        grid.system_base_gw / full.regions[b].base_gw * rm.regions[b].reduced.B;
    rm.C(nr + l, x) = 1.0;
    rm.state_names.push_back(full.state_names[static_cast<std::size_t>(t.state)]);
    rm.output_names.push_back(full.output_names[static_cast<std::size_t>(nr + l)]);
  }
  return rm;
}

}  // namespace ffr::reduce
