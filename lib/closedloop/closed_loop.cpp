#include "closedloop/closed_loop.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "closedloop/disturbance.hpp"
#include "closedloop/loop_system.hpp"
#include "closedloop/mpc_runtime.hpp"
#include "closedloop/pi_agc.hpp"
#include "closedloop/propagation.hpp"
#include "closedloop/time_grid.hpp"
#include "io/errors.hpp"
#include "sim/open_loop.hpp"

namespace ffr::closedloop {
namespace {

// The outputs of every sample at once from the stored states: Δf, dΔf/dt (with the forcing in
// force from the sample on), tie flows, u_prim, ΔP̂.
void form_outputs(const model::Model& m, const LoopSystem& loop, const Eigen::MatrixXd& Xs,
                  RunResult& r, const PrimaryInputs* cut = nullptr,
                  const Eigen::MatrixXd* primary_input = nullptr) {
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
    // With a deadband the primary's input is e, recorded per sample, not −Δf.
    Af.row(j) = cut ? Eigen::RowVectorXd(cut->A_open.row(fs).segment(pp.first, pp.size))
                    : Eigen::RowVectorXd(loop.plant_A.row(fs));
    Bdf.row(j) = loop.plant_B_disturbance.row(fs);
    Buf.row(j) = loop.plant_B_ibr.row(fs);
  }
  // Each output reads a few states: the products with the states by the maps' non-zeros
  // (samples x non-zeros, not samples x states x outputs: a 400-region run's 3000 states).
  auto by_nonzeros = [](const Eigen::MatrixXd& map) {
    return Eigen::SparseMatrix<double>(map.transpose().sparseView(0.0, 0.0));
  };
  r.rocof = xp * by_nonzeros(Af);
  r.rocof.noalias() += r.dp * Bdf.transpose();
  r.rocof.noalias() += r.u_secondary * Buf.transpose();
  r.tie = xp * by_nonzeros(loop.C_outputs.bottomRows(L));
  if (cut) {
    const Eigen::MatrixXd feedthrough = *primary_input * cut->D.asDiagonal();
    r.rocof.noalias() += feedthrough * Buf.transpose();
    r.u_primary = xp * by_nonzeros(cut->C_primary_open);
    r.u_primary += feedthrough;
  } else {
    r.u_primary = xp * by_nonzeros(loop.C_primary);
  }
  r.injection = r.u_primary + r.u_secondary;
  const StateLayout::Block de = loop.layout.disturbance_estimate;
  if (de.size > 0)
    r.dp_hat = Xs.middleCols(de.first, de.size);
  else
    r.dp_hat = Eigen::MatrixXd::Zero(ns, N);
}

// The message of a diverged loop (sim::find_divergence), naming the time, the state, its region
// and the bound.
[[noreturn]] void diverged(const LoopSystem& loop, const model::Model& m, const sim::Divergence& d,
                           double now, const std::string& scenario_file) {
  throw NumericalError(
      "simulate: " +
      sim::describe_divergence(d, loop.describe_state(d.state),
                               d.region >= 0 ? m.regions[static_cast<std::size_t>(d.region)].name
                                             : std::string(),
                               m.f0_hz, now) +
      " (" + scenario_file +
      "); the run is stopped and nothing is written (an unstable loop: check the grid's "
      "parameters and the controller)");
}

// Refuses a run whose samples and solves would not fit in `max_memory_gb`, before the time grid
// is formed: the samples are the metrics grid, the disturbance's changes and the moves.
void check_memory(const sim::Scenario& s, const model::Model& m, const LoopSystem& loop,
                  const Disturbance& dist, const mpc::Controller* k, double scada_period_s,
                  double move_period_s, double max_memory_gb) {
  const double N = m.num_regions(), L = m.num_tie_lines();
  const double span = std::max(0.0, s.duration_s - s.control.first_instant_s);
  const double scada = scada_period_s > 0.0 ? std::floor(span / scada_period_s + 1e-9) + 1.0 : 0.0;
  const double moves =
      move_period_s > 0.0 ? std::floor(span / move_period_s + 1e-9) + 1.0 : scada;
  const double samples =
      sim::count_samples(s) + static_cast<double>(dist.change_times.size()) + moves;
  // X, Δf, RoCoF, u_prim, u, μ, ΔP̂, ΔP, the tie flows and the time per sample; the text of
  // timeseries.csv (about 16 characters a number).
  const double cols = static_cast<double>(loop.layout.size) + 7.0 * N + L + 2.0 +
                      (s.control.deadband.present ? N : 0.0);  // + the primary input e
  const double per_sample = 8.0 * cols + 16.0 * (1.0 + 7.0 * N + L);
  // Each MPC solve keeps its parameter, plan and slacks (and a row of mpc_log.csv).
  const double per_solve =
      k ? 8.0 * (static_cast<double>(k->qp.num_parameters()) + N * k->settings.horizon_steps +
                 static_cast<double>(k->qp.num_slacks)) + 512.0
        : 0.0;
  char what[256];
  std::snprintf(what, sizeof what,
                "%s s: the %s s metrics grid, %.3g disturbance changes and %.3g %s",
                format_number(s.duration_s).c_str(),
                format_number(sim::metrics_step_s(s)).c_str(),
                static_cast<double>(dist.change_times.size()), moves,
                k ? "MPC moves" : (scada > 0.0 ? "PI-AGC dispatches" : "moves"));
  sim::check_run_memory(s, samples, per_sample, per_solve * (k ? scada : 0.0), max_memory_gb,
                        what);
}

}  // namespace

RunResult run(const RunInputs& in, const ProgressFn& progress, const TestHooks* hooks,
              double max_memory_gb) {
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
  // The AGC's gains and its sampled-data stability check (refused here if unstable).
  std::optional<AgcSetup> agc_setup;
  if (use_agc) agc_setup = set_up_agc(m, loop, c, s.source_file);
  const mpc::MpcSettings limits = k ? k->settings : mpc::MpcSettings{};  // also the metrics'

  const Disturbance dist = build_disturbance(s);
  const double scada_period_s =
      use_mpc ? limits.applied_steps * limits.dt_s : (use_agc ? c.agc_period_s : 0.0);
  const double move_period_s = use_mpc ? limits.dt_s : 0.0;
  check_memory(s, m, loop, dist, use_mpc ? k : nullptr, scada_period_s, move_period_s,
               max_memory_gb);
  const TimeGrid grid = make_time_grid(s, dist, scada_period_s, move_period_s);
  const std::vector<double>& t = grid.t;
  const double tol = grid.tolerance;
  const Eigen::Index ns = static_cast<Eigen::Index>(t.size());
  RunResult r;
  r.agc = agc_setup;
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
  if (use_mpc) {
    mpc.emplace(*k, lay, c.backend);
    mpc->use_measurements(loop.C_outputs);
  }
  // Remark 3 hand-over: the deadband's switched loop, and the supervisor's second MPC (no primary in
  // its prediction: its parameter takes no primary states).
  std::optional<PrimaryInputs> cut;
  std::optional<SwitchedLoop> switched;
  std::optional<MpcRuntime> mpc_after;
  MpcRuntime* active = mpc ? &*mpc : nullptr;
  Eigen::MatrixXd primary_input;
  const bool use_deadband = c.present && c.deadband.present;
  const bool use_handover = use_deadband && c.handover.present && use_mpc;
  const double handover_threshold = (c.deadband.band_hz + c.handover.margin_hz) / m.f0_hz;
  bool handover_armed = false, handed_over = false;
  int handover_count = 0;
  if (use_deadband) {
    cut = cut_primary_inputs(loop, m, *prim, use_mpc ? k : nullptr);
    Eigen::MatrixXd B_forcing(lay.size, 2 * N);
    B_forcing << loop.B_disturbance, loop.B_ibr;
    std::vector<int> fs;
    for (const auto& reg : m.regions) fs.push_back(reg.frequency_state);
    switched.emplace(cut->A_open, B_forcing, cut->E, fs,
                     DeadbandParameters{c.deadband.band_hz / m.f0_hz,
                                        c.deadband.hysteresis_hz / m.f0_hz,
                                        c.deadband.min_dwell_s, c.deadband.step});
    primary_input.resize(ns, N);
  }
  if (use_handover) {
    StateLayout no_primary = lay;
    no_primary.primary.size = 0;
    mpc_after.emplace(*in.handover_controller, no_primary, c.backend);
    mpc_after->use_measurements(loop.C_outputs);
  }
  Eigen::VectorXd forcing(2 * N);
  std::vector<double> lambda;
  for (const auto& reg : m.regions) lambda.push_back(reg.ibr_share);
  const PiAgc agc(agc_setup ? agc_setup->gains : std::vector<double>(lambda.size(), 0.0),
                  limits.p_star, lambda);
  EventDetector detector(c, m, loop.plant_B_disturbance, dist);
  LoopPropagator propagator(loop, c.propagator == sim::Propagator::kCvode || !c.present, s);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(N), dp = u, dp_prev = u, u_prev = u;
  std::vector<int> frequency_states;  // the plant's Δf (the plant block starts X)
  for (const auto& reg : m.regions) frequency_states.push_back(reg.frequency_state);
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
      if (use_handover && !handed_over) {
        // The supervisor: every |Δf_i| within b + margin at confirm_instants consecutive
        // instants, after the excursion left it, hands the recovery to the MPC.
        double worst = 0.0;
        for (int f : frequency_states) worst = std::max(worst, std::abs(X(f)));
        handover_count = handover_armed && worst <= handover_threshold ? handover_count + 1 : 0;
        if (handover_count >= c.handover.confirm_instants) {
          // Bumpless: the primary output in force moves into the setpoint, the filters stop
          // (their input cut, their states zero), so μ = u_prim + u is continuous.
          const StateLayout::Block pp = lay.plant_and_primary();
          const Eigen::VectorXd e = switched->primary_input(X);
          const Eigen::VectorXd u_h =
              cut->C_primary_open * X.segment(pp.first, pp.size) + cut->D.cwiseProduct(e);
          u += u_h;
          X.segment(lay.primary.first, lay.primary.size).setZero();
          switched->switch_off(now);
          active = &*mpc_after;
          handed_over = true;
          r.handover_t_s = now;
          r.handover_transfer_pu = u_h;
        }
      }
      if (use_mpc) {
        SolveRecord rec = active->solve(now, X, u, hooks);
        if (!rec.applied) ++r.failed_solves;
        if (rec.applied && r.first_prediction_t_s < 0) {
          r.first_prediction_t_s = now;
          r.first_prediction_df = active->predicted_df(rec.parameter);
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
      active->move(now, u);
    // 5. Record (the outputs are formed from the stored states after the loop).
    Xs.row(i) = X.transpose();
    r.u_secondary.row(i) = u.transpose();
    r.dp.row(i) = dp.transpose();
    if (switched) primary_input.row(i) = switched->primary_input(X).transpose();
    if (use_handover)
      for (int f : frequency_states)
        if (std::abs(X(f)) > handover_threshold) handover_armed = true;
    // The bounds apply to every state before the ACE integrators, which integrate a bounded ACE
    // and may wind up while the dispatch is clipped (they are checked for finiteness only).
    if (const sim::Divergence d = sim::find_divergence(X, frequency_states, lay.agc.first))
      diverged(loop, m, d, now, s.source_file);
    if (i + 1 == ns) break;
    // 6. Propagate to the next sample with the forcing constant.
    const double next = t[static_cast<std::size_t>(i + 1)];
    if (switched) {
      forcing << dp, u;
      switched->advance(now, next, forcing, X);
    } else {
      propagator.advance(now, next, dp, u, state_jumped || dp != dp_prev || u != u_prev, X);
    }
    dp_prev = dp;
    u_prev = u;
    ++r.propagation_steps;
    if (progress) progress(next, s.duration_s);
  }
  r.cvode_stats = propagator.stats();
  if (switched) {
    r.deadband_switches = switched->switches();
    form_outputs(m, loop, Xs, r, &*cut, &primary_input);
  } else {
    form_outputs(m, loop, Xs, r);
  }
  return r;
}

}  // namespace ffr::closedloop
