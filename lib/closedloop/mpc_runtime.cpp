#include "closedloop/mpc_runtime.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "io/errors.hpp"

namespace ffr::closedloop {

MpcRuntime::MpcRuntime(const mpc::Controller& k, const StateLayout& layout,
                       const std::string& backend)
    : k_(k),
      layout_(layout),
      solver_(qp::make_solver(backend)),
      warm_(k.qp.slack_bounds()),  // the first solve's warm start
      param_(k.prediction.Phi.rows() + 2 * k.num_regions()) {
  if (k.is_distributed())
    distributed_ = std::make_unique<mpc::DistributedSolver>(
        k.distributed, k.prediction, k.settings, k.ibr_share, k.f0_hz, k.qp_settings);
  else
    problem_ = k.qp.instantiate(Eigen::VectorXd::Zero(k.qp.num_parameters()));
}

SolveRecord MpcRuntime::solve(double now, const Eigen::VectorXd& X, const Eigen::VectorXd& u,
                              const TestHooks* hooks) {
  const Eigen::Index N = u.size(), nr = k_.prediction.num_reduced_states;
  const Eigen::Index nxi = k_.prediction.Phi.rows();
  if (k_.per_area_observers()) {
    // x̂: the areas' estimates of their regions' states, and the measured tie flows.
    if (!C_outputs_)
      throw std::logic_error("MpcRuntime: per-area observers need use_measurements()");
    const Eigen::Index ne = layout_.reduced_estimate.size;
    for (Eigen::Index e = 0; e < ne; ++e)
      param_(k_.observer_state_index[static_cast<std::size_t>(e)]) = X(layout_.reduced_estimate.first + e);
    const auto pp = layout_.plant_and_primary();
    for (std::size_t t = 0; t < k_.tie_state_index.size(); ++t)
      param_(k_.tie_state_index[t]) =
          C_outputs_->row(k_.tie_output_index[t]).dot(X.segment(pp.first, pp.size));
  } else {
    param_.head(nr) = X.segment(layout_.reduced_estimate.first, nr);
  }
  // ξ's primary part: the plant's filter states (zero without primary control).
  if (layout_.primary.size > 0)
    param_.segment(nr, nxi - nr) = X.segment(layout_.primary.first, layout_.primary.size);
  else
    param_.segment(nr, nxi - nr).setZero();
  param_.segment(nxi, N) = X.segment(layout_.disturbance_estimate.first, N);
  param_.tail(N) = u;
  if (hooks && hooks->corrupt_estimate) hooks->corrupt_estimate(now, param_);
  SolveRecord rec;
  rec.t_s = now;
  rec.parameter = param_;
  if (!param_.allFinite()) {
    // A non-finite estimate: no solve on it; the last applied plan is held.
    Eigen::Index bad = 0;
    while (std::isfinite(param_(bad))) ++bad;
    rec.status = qp::QpStatus::kNumericalError;
    rec.applied = false;
    rec.non_finite_estimate = true;
    rec.message = "parameter entry " + std::to_string(bad) + " is " + format_number(param_(bad));
    rec.objective = std::nan("");
    rec.primal_residual = rec.dual_residual = std::nan("");
    rec.slacks = Eigen::VectorXd::Constant(num_slacks(), std::nan(""));
    return rec;
  }
  if (distributed_) return solve_distributed(now, u, std::move(rec));
  k_.qp.update(param_, problem_);
  const qp::QpResult res = solver_->solve(problem_, k_.qp_settings, &warm_);
  rec.status = res.status;
  rec.iterations = res.iterations;
  rec.objective = res.objective;
  rec.primal_residual = res.primal_residual;
  rec.dual_residual = res.dual_residual;
  rec.solve_time_s = res.solve_time_s;
  rec.message = res.message;
  if (res.status != qp::QpStatus::kSolved || !res.x.allFinite()) {
    rec.applied = false;
    rec.slacks = Eigen::VectorXd::Constant(num_slacks(), std::nan(""));
    warm_ = k_.qp.slack_bounds();
    return rec;
  }
  const int Om = k_.settings.horizon_steps;
  rec.slacks = res.x.tail(k_.qp.num_slacks);
  std::map<std::string, int> counts;
  for (int row : res.active.rows) ++counts[k_.qp.row_kind[static_cast<std::size_t>(row)]];
  rec.active.assign(counts.begin(), counts.end());
  plan_.assign(static_cast<std::size_t>(Om), u);
  Eigen::VectorXd acc = u;
  for (int j = 0; j < Om; ++j) {
    acc += res.x.segment(j * N, N);
    plan_[static_cast<std::size_t>(j)] = acc;
  }
  plan_start_ = now;
  rec.plan.resize(N, Om);
  for (int j = 0; j < Om; ++j) rec.plan.col(j) = plan_[static_cast<std::size_t>(j)];
  warm_ = res.active;
  return rec;
}

int MpcRuntime::num_slacks() const {
  return distributed_ ? 3 * k_.num_regions() + static_cast<int>(k_.tie_names.size())
                      : k_.qp.num_slacks;
}

SolveRecord MpcRuntime::solve_distributed(double now, const Eigen::VectorXd& u, SolveRecord rec) {
  const int Om = k_.settings.horizon_steps;
  const int shift =
      plan_.empty() ? -1 : static_cast<int>(std::lround((now - plan_start_) / k_.settings.dt_s));
  const mpc::DistributedResult r = distributed_->solve(param_, shift);
  rec.status = r.status;
  rec.iterations = r.qp_iterations_max;
  rec.objective = r.objective;
  rec.primal_residual = r.primal_residual;
  rec.dual_residual = r.dual_residual;
  rec.solve_time_s = r.wall_time_s;
  rec.message = r.message;
  rec.coordination_iterations = r.coordination_iterations;
  rec.polish_tried = r.polish_tried;
  rec.polished = r.polished;
  rec.local_solves = r.local_solves;
  rec.local_primal_finishes = r.local_primal_finishes;
  rec.area_solve_time_s = r.area_solve_time_max_s;
  if (r.status != qp::QpStatus::kSolved) {
    rec.applied = false;
    rec.slacks = Eigen::VectorXd::Constant(num_slacks(), std::nan(""));
    return rec;
  }
  rec.slacks = r.slacks;
  const Eigen::Index N = u.size();
  plan_.assign(static_cast<std::size_t>(Om), u);
  Eigen::VectorXd acc = u;
  for (int j = 0; j < Om; ++j) {
    acc += r.moves.col(j);
    plan_[static_cast<std::size_t>(j)] = acc;
  }
  plan_start_ = now;
  rec.plan.resize(N, Om);
  for (int j = 0; j < Om; ++j) rec.plan.col(j) = plan_[static_cast<std::size_t>(j)];
  return rec;
}

void MpcRuntime::move(double now, Eigen::VectorXd& u) const {
  if (plan_.empty()) return;
  const int Om = k_.settings.horizon_steps;
  const long step_index = std::lround((now - plan_start_) / k_.settings.dt_s);
  u = plan_[static_cast<std::size_t>(std::clamp<long>(step_index, 0, Om - 1))];
}

std::vector<Eigen::VectorXd> MpcRuntime::predicted_df(const Eigen::VectorXd& p) const {
  const mpc::PredictionModel& pm = k_.prediction;
  const Eigen::Index nxi = pm.Phi.rows(), N = pm.Gamma_u.cols();
  Eigen::VectorXd xi = p.head(nxi);
  const Eigen::VectorXd dph = p.segment(nxi, N);
  std::vector<Eigen::VectorXd> out;
  for (int j = 0; j <= k_.settings.applied_steps; ++j) {
    out.push_back(pm.C_f * xi);
    xi = pm.Phi * xi + pm.Gamma_u * plan_[static_cast<std::size_t>(j)] + pm.Gamma_d * dph;
  }
  return out;
}

}  // namespace ffr::closedloop
