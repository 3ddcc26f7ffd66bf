#include "closedloop/closed_loop.hpp"

#include <cmath>
#include <memory>
#include <optional>

#include "closedloop/disturbance.hpp"
#include "closedloop/loop_system.hpp"
#include "closedloop/mpc_runtime.hpp"
#include "closedloop/pi_agc.hpp"
#include "closedloop/propagation.hpp"
#include "closedloop/time_grid.hpp"
#include "io/errors.hpp"

namespace ffr::closedloop {
namespace {

// The outputs of every sample at once from the stored states: Δf, dΔf/dt (with the forcing in
// force from the sample on), tie flows, u_prim, ΔP̂.
void form_outputs(const model::Model& m, const LoopSystem& loop, const Eigen::MatrixXd& Xs,
                  RunResult& r) {
  const int N = m.num_regions(), L = m.num_tie_lines();
  const StateLayout::Block pp = loop.layout.plant_and_primary();
  const auto xp = Xs.middleCols(pp.first, pp.size);
  Eigen::MatrixXd Af(N, pp.size), Bdf(N, N), Buf(N, N);
  const Eigen::Index ns = Xs.rows();
  r.df.resize(ns, N);
  r.rocof.resize(ns, N);
  r.tie.resize(ns, L);
  r.u_primary.resize(ns, N);
  for (int j = 0; j < N; ++j) {
    const int fs = m.regions[static_cast<std::size_t>(j)].frequency_state;
    r.df.col(j) = xp.col(fs);
    Af.row(j) = loop.plant_A.row(fs);
    Bdf.row(j) = loop.plant_B_disturbance.row(fs);
    Buf.row(j) = loop.plant_B_ibr.row(fs);
  }
  r.rocof.noalias() = xp * Af.transpose();
  r.rocof.noalias() += r.dp * Bdf.transpose();
  r.rocof.noalias() += r.u_secondary * Buf.transpose();
  r.tie.noalias() = xp * loop.C_outputs.bottomRows(L).transpose();
  r.u_primary.noalias() = xp * loop.C_primary.transpose();
  r.injection = r.u_primary + r.u_secondary;
  const StateLayout::Block de = loop.layout.disturbance_estimate;
  if (de.size > 0)
    r.dp_hat = Xs.middleCols(de.first, de.size);
  else
    r.dp_hat = Eigen::MatrixXd::Zero(ns, N);
}

[[noreturn]] void non_finite_state(const LoopSystem& loop, const Eigen::VectorXd& X, double now,
                                   const std::string& scenario_file) {
  Eigen::Index bad = 0;
  while (std::isfinite(X(bad))) ++bad;
  throw NumericalError("simulate: the state " + loop.describe_state(bad) + " is " +
                       format_number(X(bad)) + " at t = " + format_number(now) + " s (" +
                       scenario_file +
                       "); the run is stopped and nothing is written (an unstable loop: check "
                       "the grid's parameters and the controller)");
}

}  // namespace

RunResult run(const RunInputs& in, const ProgressFn& progress, const TestHooks* hooks) {
  const sim::Scenario& s = in.scenario;
  const sim::ControlSpec& c = s.control;
  const model::Model& m = in.model;
  const int N = m.num_regions();
  const bool use_mpc = c.present && c.secondary == sim::Secondary::kMpc;
  const bool use_agc = c.present && c.secondary == sim::Secondary::kPiAgc;
  const mpc::Controller* k = in.controller ? &*in.controller : nullptr;
  const primary::PrimaryArtifact* prim = c.present && c.primary ? &*in.primary : nullptr;
  const LoopSystem loop = assemble_loop(m, prim, use_mpc ? k : nullptr, use_agc);
  const StateLayout& lay = loop.layout;
  const mpc::MpcSettings limits = k ? k->settings : mpc::MpcSettings{};  // also the metrics'

  const Disturbance dist = build_disturbance(s);
  const TimeGrid grid = make_time_grid(s, dist,
                                       use_mpc ? limits.applied_steps * limits.dt_s
                                               : (use_agc ? c.agc_period_s : 0.0),
                                       use_mpc ? limits.dt_s : 0.0);
  const std::vector<double>& t = grid.t;
  const double tol = grid.tolerance;
  const Eigen::Index ns = static_cast<Eigen::Index>(t.size());
  RunResult r;
  r.t_s = t;
  r.in_output = grid.in_output;
  r.u_secondary.resize(ns, N);
  r.dp.resize(ns, N);
  Eigen::MatrixXd Xs(ns, lay.size);  // the state at every sample

  Eigen::VectorXd X = Eigen::VectorXd::Zero(lay.size);
  if (use_mpc) {
    for (const auto& [region, value] : c.initial_disturbance)
      for (int i = 0; i < N; ++i)
        if (m.regions[static_cast<std::size_t>(i)].name == region)
          X(lay.disturbance_estimate.first + i) = value;
  }
  std::optional<MpcRuntime> mpc;
  if (use_mpc) mpc.emplace(*k, lay, c.backend);
  std::vector<double> lambda;
  for (const auto& reg : m.regions) lambda.push_back(reg.ibr_share);
  const PiAgc agc(c.agc_integral_gain, limits.p_star, lambda);
  EventDetector detector(c, m, loop.plant_B_disturbance, dist);
  LoopPropagator propagator(loop, c.propagator == sim::Propagator::kCvode || !c.present, s);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(N), dp = u, dp_prev = u, u_prev = u;
  std::size_t next_scada = 0, next_move = 0;

  for (Eigen::Index i = 0; i < ns; ++i) {
    const double now = t[static_cast<std::size_t>(i)];
    // 1. The disturbance in force from now on; 2. the event detectors move ΔP̂. They run before
    // the SCADA instant of the same sample, so a solve at the instant of a step already sees it.
    dist.at(now + tol, dp);
    const bool state_jumped =
        use_mpc && detector.apply(now, tol, dp, dp_prev,
                                  X.segment(lay.disturbance_estimate.first, N));
    // 3. SCADA instants: an MPC solve or an AGC dispatch.
    for (; next_scada < grid.scada.size() && grid.scada[next_scada] <= now + tol; ++next_scada) {
      if (use_mpc) {
        SolveRecord rec = mpc->solve(now, X, u, hooks);
        if (!rec.applied) ++r.failed_solves;
        if (rec.applied && r.first_prediction_t_s < 0) {
          r.first_prediction_t_s = now;
          r.first_prediction_df = mpc->predicted_df(rec.parameter);
        }
        r.solves.push_back(std::move(rec));
      }
      if (use_agc) {
        const StateLayout::Block pp = lay.plant_and_primary();
        agc.dispatch(X.segment(lay.agc.first, N), loop.C_primary * X.segment(pp.first, pp.size),
                     u);
      }
    }
    // 4. Setpoint moves (ZOH at Δt) from the plan.
    for (; use_mpc && next_move < grid.moves.size() && grid.moves[next_move] <= now + tol;
         ++next_move)
      mpc->move(now, u);
    // 5. Record (the outputs are formed from the stored states after the loop).
    Xs.row(i) = X.transpose();
    r.u_secondary.row(i) = u.transpose();
    r.dp.row(i) = dp.transpose();
    if (!X.allFinite()) non_finite_state(loop, X, now, s.source_file);
    if (i + 1 == ns) break;
    // 6. Propagate to the next sample with the forcing constant.
    const double next = t[static_cast<std::size_t>(i + 1)];
    propagator.advance(now, next, dp, u, state_jumped || dp != dp_prev || u != u_prev, X);
    dp_prev = dp;
    u_prev = u;
    ++r.propagation_steps;
    if (progress) progress(next, s.duration_s);
  }
  r.cvode_stats = propagator.stats();
  form_outputs(m, loop, Xs, r);
  return r;
}

}  // namespace ffr::closedloop
