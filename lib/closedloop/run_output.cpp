#include "closedloop/run_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "io/atomic_write.hpp"
#include "io/output_guard.hpp"
#include "io/json_writer.hpp"
#include "io/csv.hpp"
#include "io/interrupt.hpp"

namespace ffr::closedloop {
using io::append_number;
namespace {



void worst(std::optional<Violation>& v, double excess, double t, const std::string& where) {
  if (!(excess > 0.0)) return;
  if (!v || excess > v->excess) v = Violation{excess, t, where};
}

io::Json violation_json(const std::optional<Violation>& v, const char* unit) {
  if (!v) return false;
  return io::Json{{"worst_excess", v->excess}, {"unit", unit}, {"time_s", v->time_s},
                  {"where", v->where}};
}

}  // namespace

const char* mode_name(const sim::ControlSpec& c) {
  if (!c.present) return "open_loop";
  const bool p = c.primary;
  switch (c.secondary) {
    case sim::Secondary::kNone:
      return p ? "primary_only" : "no_ibr_support";
    case sim::Secondary::kMpc:
      return p ? "primary_and_mpc" : "mpc_only";
    case sim::Secondary::kPiAgc:
      return p ? "primary_and_pi_agc" : "pi_agc_only";
  }
  return "unknown";
}

sim::Timeseries as_timeseries(const RunInputs& in, const RunResult& r) {
  sim::Timeseries ts;
  ts.t_s = r.t_s;
  ts.in_output = r.in_output;
  ts.outputs.resize(r.df.rows(), r.df.cols() + r.tie.cols());
  ts.outputs << r.df, r.tie;
  ts.frequency_rate = r.rocof;
  ts.disturbance = r.dp;
  (void)in;
  return ts;
}

RunSummary summarise(const RunInputs& in, const RunResult& r) {
  const model::Model& m = in.model;
  const sim::Scenario& s = in.scenario;
  RunSummary out;
  out.metrics = sim::compute_run_metrics(m, s, as_timeseries(in, r));
  const mpc::MpcSettings limits = in.controller ? in.controller->settings : mpc::MpcSettings{};
  const int N = m.num_regions(), L = m.num_tie_lines();
  const Eigen::Index ns = static_cast<Eigen::Index>(r.t_s.size());
  out.effort_window_s = std::min(s.control.effort_window_s, s.duration_s);
  // Effort: trapezoids with the setpoint of each interval (u is constant on [t_k, t_k+1)).
  for (Eigen::Index k = 0; k + 1 < ns; ++k) {
    const double a = r.t_s[static_cast<std::size_t>(k)], b = r.t_s[static_cast<std::size_t>(k + 1)];
    if (a >= out.effort_window_s) break;
    const double w = std::min(b, out.effort_window_s) - a;
    for (int i = 0; i < N; ++i) {
      const double lam = m.regions[static_cast<std::size_t>(i)].ibr_share;
      const double ya = lam * r.injection(k, i);
      const double yb = lam * (r.u_primary(k + 1, i) + r.u_secondary(k, i));
      out.control_effort += 0.5 * w * (std::abs(ya) + std::abs(yb));
      out.control_effort_squared += 0.5 * w * (ya * ya + yb * yb);
    }
  }
  // Violations at the samples. A hard limit the QP holds active is met to the solver's
  // feasibility tolerance (1e-9 by default), so excesses up to 10x that are not violations.
  const double qp_tol =
      10.0 * (in.controller ? in.controller->qp_settings.feasibility_tolerance : 1e-9);
  for (Eigen::Index k = 0; k < ns; ++k) {
    const double t = r.t_s[static_cast<std::size_t>(k)];
    for (int i = 0; i < N; ++i) {
      const auto& reg = m.regions[static_cast<std::size_t>(i)];
      const double mu = r.injection(k, i);
      worst(out.scheduled, reg.ibr_share * std::abs(mu) - limits.scheduled_band_pu * (1 + 1e-9),
            t, reg.name);
      worst(out.headroom,
            std::max(-limits.p_star - mu, mu - (1.0 - limits.p_star)) - qp_tol, t, reg.name);
      if (k > 0) {
        worst(out.slew,
              std::abs(r.u_secondary(k, i) - r.u_secondary(k - 1, i)) -
                  limits.slew_pu_per_step - qp_tol,
              t, reg.name);
      }
      worst(out.ufls, m.ufls_deviation_hz - m.f0_hz * r.df(k, i), t, reg.name);
    }
    for (int l = 0; l < L; ++l) {
      const auto& tl = m.tie_lines[static_cast<std::size_t>(l)];
      worst(out.tie, std::abs(r.tie(k, l)) - tl.limit_pu * (1 + 1e-9), t, tl.name);
    }
  }
  out.mpc_solves = static_cast<int>(r.solves.size());
  out.failed_qp_solves = r.failed_solves;
  std::vector<double> times;
  for (const auto& sr : r.solves) times.push_back(sr.solve_time_s);
  if (!times.empty()) {
    std::sort(times.begin(), times.end());
    out.max_solve_time_s = times.back();
    out.median_solve_time_s = times[times.size() / 2];
  }
  return out;
}

io::Table closed_loop_table(const RunInputs& in, const RunResult& r) {
  const model::Model& m = in.model;
  io::Table t;
  auto names = [&](const char* prefix, const char* suffix, bool lines) {
    if (lines)
      for (const auto& l : m.tie_lines) t.names.push_back(prefix + io::column_name_part(l.name) + suffix);
    else
      for (const auto& g : m.regions) t.names.push_back(prefix + io::column_name_part(g.name) + suffix);
  };
  t.names.push_back("t_s");
  names("df_", "_hz", false);
  names("rocof_", "_hz_per_s", false);
  names("u_prim_", "_pu", false);
  names("u_mpc_", "_pu", false);
  names("mu_", "_pu", false);
  names("ptie_", "_pu", true);
  names("dp_hat_", "_pu", false);
  names("dp_", "_pu", false);
  const Eigen::Index N = m.num_regions(), L = m.num_tie_lines();
  for (std::size_t k = 0; k < r.t_s.size(); ++k) {
    if (!r.in_output[k]) continue;
    const Eigen::Index kk = static_cast<Eigen::Index>(k);
    t.values.push_back(r.t_s[k]);
    auto cols = [&](const Eigen::MatrixXd& M, Eigen::Index n, double scale) {
      for (Eigen::Index i = 0; i < n; ++i) t.values.push_back(scale * M(kk, i));
    };
    cols(r.df, N, m.f0_hz);
    cols(r.rocof, N, m.f0_hz);
    cols(r.u_primary, N, 1.0);
    cols(r.u_secondary, N, 1.0);
    cols(r.injection, N, 1.0);
    cols(r.tie, L, 1.0);
    cols(r.dp_hat, N, 1.0);
    cols(r.dp, N, 1.0);
  }
  return t;
}

std::string closed_loop_csv(const RunInputs& in, const RunResult& r) {
  return io::table_csv(closed_loop_table(in, r));
}

std::string mpc_log_csv(const RunInputs& in, const RunResult& r) {
  const model::Model& m = in.model;
  std::string out = "t_s,status,applied,iterations,objective";
  for (const char* kind : {"frequency", "rocof"})
    for (const auto& g : m.regions) out += std::string(",eps_") + kind + "_" + io::column_name_part(g.name);
  for (const auto& t : m.tie_lines) out += ",eps_tie_" + io::column_name_part(t.name);
  for (const auto& g : m.regions) out += ",eps_scheduled_" + io::column_name_part(g.name);
  // A controller with terminal ingredients has one more slack, the terminal set's.
  if (in.controller && in.controller->qp.num_slacks > 3 * m.num_regions() + m.num_tie_lines())
    out += ",eps_terminal";
  const bool distributed = in.controller && in.controller->is_distributed();
  out += ",active,primal_residual,dual_residual,solve_time_s";
  out += distributed ? ",coordination_iterations,area_solve_time_s,polished\n" : "\n";
  // A failed solve (applied = 0) has no objective, slacks or residuals it can vouch for: the
  // fields it cannot fill are empty, never "nan".
  auto field = [&out](bool applied, double v) {
    if (applied || std::isfinite(v)) append_number(out, v);
  };
  for (const auto& s : r.solves) {
    append_number(out, s.t_s);
    out += "," + (s.non_finite_estimate ? std::string("non_finite_estimate")
                                        : qp::to_string(s.status)) +
           (s.applied ? ",1," : ",0,");
    out += std::to_string(s.iterations) + ",";
    field(s.applied, s.objective);
    for (Eigen::Index j = 0; j < s.slacks.size(); ++j) {
      out += ",";
      field(s.applied, s.slacks(j));
    }
    std::string active;
    for (const auto& [kind, count] : s.active)
      active += (active.empty() ? "" : " ") + kind + "=" + std::to_string(count);
    out += "," + (active.empty() ? std::string("none") : active) + ",";
    field(s.applied, s.primal_residual);
    out += ",";
    field(s.applied, s.dual_residual);
    out += ",";
    append_number(out, s.solve_time_s);
    if (distributed) {
      out += "," + std::to_string(s.coordination_iterations) + ",";
      append_number(out, s.area_solve_time_s);
      out += s.polished ? ",1" : ",0";
    }
    out += "\n";
  }
  return out;
}

io::Json closed_loop_metrics_json(const RunInputs& in, const RunResult& r, const RunSummary& s) {
  io::Json j = sim::metrics_to_json(in.model, in.scenario, s.metrics, r.cvode_stats);
  const sim::ControlSpec& c = in.scenario.control;
  j["mode"] = mode_name(c);
  j["artifacts"] = artifacts_json(in);
  j["propagator"] = c.propagator == sim::Propagator::kCvode || !c.present ? "cvode" : "zoh";
  j["control_effort"] = {
      {"abs", s.control_effort},
      {"squared", s.control_effort_squared},
      {"window_s", s.effort_window_s},
      {"definition", "integral over [0, window] of sum_i |lambda_i mu_i| (abs) and "
                     "(lambda_i mu_i)^2 (squared), mu = u_prim + u_mpc, pu of the region base"}};
  j["violations"] = {{"scheduled_power", violation_json(s.scheduled, "pu of the region base")},
                     {"headroom", violation_json(s.headroom, "pu of the IBR rating")},
                     {"slew", violation_json(s.slew, "pu of the IBR rating per step")},
                     {"tie_line", violation_json(s.tie, "pu of the system base")},
                     {"ufls", violation_json(s.ufls, "Hz below the UFLS threshold")}};
  if (r.agc) {
    const AgcSetup& a = *r.agc;
    j["agc"] = {{"integral_gain_per_s", a.gains},
                {"gain_source", a.from_rule ? "rule" : "scenario"},
                {"rule_factor", [&] {
                   std::vector<double> g;
                   for (const auto& f : a.factors) g.push_back(f.g);
                   return g;
                 }()},
                {"rule_peak_time_s", [&] {
                   std::vector<double> t;
                   for (const auto& f : a.factors) t.push_back(f.peak_time_s);
                   return t;
                 }()},
                {"period_s", a.period_s},
                {"spectral_radius", a.stability.spectral_radius},
                {"structural_modes", a.stability.structural_modes},
                {"stable", a.stability.stable},
                {"allow_unstable", a.allow_unstable},
                {"definition", "spectral radius of the sampled-data loop (plant, primary, ACE "
                               "integrators, zero-order hold at period_s), the tie-line cycles' "
                               "structural modes at 1 set aside; stable: <= 1 + 1e-6"}};
  }
  j["failed_qp_solves"] = s.failed_qp_solves;
  j["mpc_solves"] = s.mpc_solves;
  if (in.controller && !r.solves.empty()) {
    // Solver health: the iteration cap, how close the solves came to it, and (distributed) the
    // coordination and the largest per-area compute at one SCADA instant.
    int it_max = 0, at_cap = 0, co_max = 0, polished = 0, not_kept = 0, local = 0, primal = 0;
    double co_sum = 0.0, area_max = 0.0;
    for (const SolveRecord& sr : r.solves) {
      it_max = std::max(it_max, sr.iterations);
      if (sr.status == qp::QpStatus::kMaxIterations) ++at_cap;
      co_max = std::max(co_max, sr.coordination_iterations);
      co_sum += sr.coordination_iterations;
      area_max = std::max(area_max, sr.area_solve_time_s);
      polished += sr.polished ? 1 : 0;
      not_kept += sr.polish_tried && !sr.polished ? 1 : 0;
      local += sr.local_solves;
      primal += sr.local_primal_finishes;
    }
    j["qp_iteration_cap"] = in.controller->qp_settings.max_iterations;
    j["qp_iterations_max"] = it_max;
    j["solves_at_iteration_cap"] = at_cap;
    j["architecture"] = in.controller->is_distributed() ? "distributed" : "centralised";
    if (in.controller->is_distributed()) {
      j["coordination_iterations_max"] = co_max;
      j["coordination_iterations_mean"] = co_sum / static_cast<double>(r.solves.size());
      j["coordination_iteration_cap"] = in.controller->settings.coordination.max_iterations;
      j["area_solve_time_max_s"] = area_max;
      j["polished_solves"] = polished;
      j["polishes_not_kept"] = not_kept;
      j["local_qp_solves"] = local;
      j["local_qp_primal_finishes"] = primal;
    }
  }
  if (c.present && c.deadband.present) {  // Remark 3 hand-over
    const std::size_t N = in.model.regions.size();
    std::vector<int> off(N, 0), on(N, 0);
    io::Json switches = io::Json::array();
    for (const DeadbandSwitch& w : r.deadband_switches) {
      ++(w.engaged ? on : off)[static_cast<std::size_t>(w.region)];
      switches.push_back({{"time_s", w.t_s},
                          {"region", in.model.regions[static_cast<std::size_t>(w.region)].name},
                          {"engaged", w.engaged}});
    }
    j["deadband"] = {{"type", c.deadband.step ? "step" : "non_step"},
                     {"band_hz", c.deadband.band_hz},
                     {"hysteresis_hz", c.deadband.hysteresis_hz},
                     {"min_dwell_s", c.deadband.min_dwell_s},
                     {"disengagements", off},
                     {"engagements", on},
                     {"switches", switches}};
    if (c.handover.present) {
      io::Json h = {{"margin_hz", c.handover.margin_hz},
                    {"confirm_instants", c.handover.confirm_instants},
                    {"handed_over", r.handover_t_s >= 0.0}};
      if (r.handover_t_s >= 0.0) {
        h["time_s"] = r.handover_t_s;
        h["primary_output_transferred_pu"] = std::vector<double>(
            r.handover_transfer_pu.data(),
            r.handover_transfer_pu.data() + r.handover_transfer_pu.size());
      }
      j["handover"] = h;
    }
  }
  return j;
}

std::string format_run_table(const RunInputs& in, const RunSummary& s) {
  std::string out = sim::format_metrics_table(in.model, s.metrics);
  char line[256];
  std::snprintf(line, sizeof line,
                "control effort (0-%.0f s): %.4f pu·s (squared %.3e); MPC solves %d, failed %d\n",
                s.effort_window_s, s.control_effort, s.control_effort_squared, s.mpc_solves,
                s.failed_qp_solves);
  out += line;
  std::string viol;
  auto add = [&](const char* name, const std::optional<Violation>& v) {
    if (!v) return;
    char b[160];
    std::snprintf(b, sizeof b, "%s%s (%.3g at %.2f s, %s)", viol.empty() ? "" : ", ", name,
                  v->excess, v->time_s, v->where.c_str());
    viol += b;
  };
  add("scheduled power", s.scheduled);
  add("headroom", s.headroom);
  add("slew", s.slew);
  add("tie-line", s.tie);
  add("UFLS", s.ufls);
  out += "violations: " + (viol.empty() ? std::string("none") : viol) + "\n";
  return out;
}

std::vector<std::pair<std::string, std::string>> closed_loop_files(const std::string& dir,
                                                                   const RunInputs& in,
                                                                   const RunResult& r,
                                                                   const RunSummary& s,
                                                                   sim::TimeseriesFormat format) {
  const bool mpc = in.scenario.control.secondary == sim::Secondary::kMpc;
  std::vector<std::pair<std::string, std::string>> files;
  files.push_back(sim::timeseries_file(dir, closed_loop_table(in, r), format));
  if (mpc)
    files.emplace_back("mpc_log.csv", io::checked_table_text(dir + "/mpc_log.csv",
                                                             [&] { return mpc_log_csv(in, r); }));
  files.emplace_back("metrics.json",
                     io::checked_json_text(dir + "/metrics.json", closed_loop_metrics_json(in, r, s), 1));
  return files;
}

void write_closed_loop_outputs(const std::string& dir, const RunInputs& in, const RunResult& r,
                               const RunSummary& s) {
  // Every text is formed and checked before the folder is touched: a refused run leaves nothing.
  const auto files = closed_loop_files(dir, in, r, s);
  io::RunFolder folder("-o", dir, sim::run_file_names());
  folder.commit(files);
}

}  // namespace ffr::closedloop
