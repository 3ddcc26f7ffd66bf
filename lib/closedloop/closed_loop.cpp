#include "closedloop/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/random.hpp"
#include "model/grid.hpp"
#include "primary/primary_controller.hpp"
#include "sim/open_loop.hpp"

namespace ffr::closedloop {
namespace {

using sim::Propagator;
using sim::Secondary;

// ---------------------------------------------------------------------------------------------
// Disturbance: the sum of steps, pseudorandom levels, noise and profiles, piecewise constant.

struct Piecewise {  // value v[k] on [t[k], t[k+1]), 0 before t[0]
  int region = 0;
  std::vector<double> t, v;
  double at(double time) const {
    const auto it = std::upper_bound(t.begin(), t.end(), time);
    if (it == t.begin()) return 0.0;
    return v[static_cast<std::size_t>(it - t.begin() - 1)];
  }
};

struct Disturbance {
  std::vector<Piecewise> parts;
  std::vector<double> change_times;
  std::vector<std::pair<double, int>> detectable_events;  ///< (time, region): steps and levels
  void at(double t, Eigen::VectorXd& d) const {  // no allocation: d is sized by the caller
    d.setZero();
    for (const auto& p : parts) d(p.region) += p.at(t);
  }
};

Disturbance build_disturbance(const sim::Scenario& s) {
  Disturbance d;
  for (const auto& e : s.events) {
    Piecewise p;
    p.region = e.region_index;
    p.t = {e.time_s};
    p.v = {e.magnitude_pu};
    d.parts.push_back(p);
    d.change_times.push_back(e.time_s);
    d.detectable_events.emplace_back(e.time_s, e.region_index);
  }
  for (const auto& pr : s.pseudorandom) {
    io::SplitMix64 rng(pr.seed);
    Piecewise p;
    p.region = pr.region_index;
    double t = pr.start_s;
    while (t < pr.end_s) {
      const double m = rng.uniform(pr.magnitude_min_pu, pr.magnitude_max_pu);
      const double dur = rng.uniform(pr.duration_min_s, pr.duration_max_s);
      p.t.push_back(t);
      p.v.push_back(-m);  // a load increase of m
      d.change_times.push_back(t);
      d.detectable_events.emplace_back(t, pr.region_index);
      t += dur;
    }
    if (pr.end_s < s.duration_s) {
      p.t.push_back(pr.end_s);
      p.v.push_back(0.0);
      d.change_times.push_back(pr.end_s);
    }
    d.parts.push_back(p);
  }
  for (const auto& nz : s.noise) {
    io::SplitMix64 rng(nz.seed);
    Piecewise p;
    p.region = nz.region_index;
    const double sd = std::sqrt(nz.variance_pu2);
    const long n = static_cast<long>(std::ceil(s.duration_s / nz.step_s - 1e-9));
    for (long k = 0; k < n; ++k) {
      const double t = static_cast<double>(k) * nz.step_s;
      p.t.push_back(t);
      p.v.push_back(sd * rng.normal());
      d.change_times.push_back(t);
    }
    d.parts.push_back(p);
  }
  for (const auto& pf : s.profiles) {
    Piecewise p;
    p.region = pf.region_index;
    for (std::size_t k = 0; k < pf.t_s.size(); ++k) {
      if (pf.t_s[k] > s.duration_s) break;
      p.t.push_back(std::max(0.0, pf.t_s[k]));
      p.v.push_back(pf.dp_pu[k]);
      d.change_times.push_back(std::max(0.0, pf.t_s[k]));
    }
    d.parts.push_back(p);
  }
  std::sort(d.change_times.begin(), d.change_times.end());
  d.change_times.erase(std::unique(d.change_times.begin(), d.change_times.end()),
                       d.change_times.end());
  std::stable_sort(d.detectable_events.begin(), d.detectable_events.end());
  return d;
}

// ---------------------------------------------------------------------------------------------
// Exact zero-order-hold propagation, one (Φ, Ψ_d, Ψ_u) per distinct interval length.

class ZohPropagator {
 public:
  ZohPropagator(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Bd, const Eigen::MatrixXd& Bu)
      : A_(A), Bd_(Bd), Bu_(Bu) {}
  void step(double tau, const Eigen::VectorXd& dp, const Eigen::VectorXd& u, Eigen::VectorXd& x) {
    const Entry& e = entry(tau);
    tmp_.noalias() = e.Phi * x;
    tmp_.noalias() += e.Psi_d * dp;
    tmp_.noalias() += e.Psi_u * u;
    x.swap(tmp_);
  }

 private:
  struct Entry {
    double tau;
    Eigen::MatrixXd Phi, Psi_d, Psi_u;
  };
  const Entry& entry(double tau) {
    for (const auto& e : cache_)
      if (std::abs(e.tau - tau) <= 1e-12 * tau) return e;
    const Eigen::Index n = A_.rows(), nd = Bd_.cols(), nu = Bu_.cols();
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + nd + nu, n + nd + nu);
    M.topLeftCorner(n, n) = A_ * tau;
    M.block(0, n, n, nd) = Bd_ * tau;
    M.block(0, n + nd, n, nu) = Bu_ * tau;
    const Eigen::MatrixXd E = M.exp();
    cache_.push_back({tau, E.topLeftCorner(n, n), E.block(0, n, n, nd), E.block(0, n + nd, n, nu)});
    return cache_.back();
  }
  Eigen::MatrixXd A_, Bd_, Bu_;
  std::vector<Entry> cache_;
  Eigen::VectorXd tmp_;
};

// ---------------------------------------------------------------------------------------------

std::string list_names(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

RunInputs load_run(const std::string& scenario_path) {
  return load_run(sim::load_scenario(scenario_path), nullptr);
}

RunInputs load_run(sim::Scenario scenario, ArtifactCache* cache) {
  RunInputs in;
  in.scenario = std::move(scenario);
  sim::Scenario& s = in.scenario;
  std::string grid_hash;
  if (cache && cache->file_hash.find(s.grid_path) != cache->file_hash.end()) {
    grid_hash = cache->file_hash.find(s.grid_path)->second;
  } else {
    grid_hash = io::file_hash(s.grid_path);
    if (cache) cache->file_hash[s.grid_path] = grid_hash;
  }
  const model::Grid grid = model::parse_grid(sim::patched_grid_document(s), s.grid_path);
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
        it = cache->primary.emplace(c.primary_path, mpc::load_primary(c.primary_path)).first;
      in.primary = it->second;
    } else {
      in.primary = mpc::load_primary(c.primary_path);
    }
    if (in.primary->grid_hash != grid_hash) {
      throw InputError(c.primary_path + ": /source/grid_hash_fnv1a64: got \"" +
                       in.primary->grid_hash + "\"; expected \"" + grid_hash + "\", the hash of " +
                       s.grid_path + " (stale or made for another grid: re-run ffr design-primary " +
                       s.grid_path + " -o " + c.primary_path + ")");
    }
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
        it = cache->controller.emplace(c.controller_path, mpc::load_controller(c.controller_path))
                 .first;
      in.controller = it->second;
    } else {
      in.controller = mpc::load_controller(c.controller_path);
    }
    const mpc::Controller& k = *in.controller;
    // Stale: an input the controller was designed from has changed since (when it is present).
    const std::string rerun = "ffr design-controller --reduced " + k.reduced.file + " --primary " +
                              k.primary.file + " --mpc " + k.settings_file.file + " -o " +
                              c.controller_path;
    std::map<std::string, std::string>* hashes = cache ? &cache->file_hash : nullptr;
    mpc::check_input_not_stale(c.controller_path, "/source/reduced/hash_fnv1a64", "reduced model",
                               k.reduced.file, k.reduced.hash, rerun, hashes);
    mpc::check_input_not_stale(c.controller_path, "/source/primary/hash_fnv1a64",
                               "primary design", k.primary.file, k.primary.hash, rerun, hashes);
    mpc::check_input_not_stale(c.controller_path, "/source/mpc_settings/hash_fnv1a64",
                               "version of the MPC settings", k.settings_file.file,
                               k.settings_file.hash, rerun, hashes);
    if (k.grid_hash != grid_hash) {
      throw InputError(c.controller_path + ": /source/grid_hash_fnv1a64: got \"" + k.grid_hash +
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
        throw InputError(c.controller_path + ": /source/primary/hash_fnv1a64: got \"" +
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

RunResult run(const RunInputs& in, const ProgressFn& progress, const TestHooks* hooks) {
  const sim::Scenario& s = in.scenario;
  const sim::ControlSpec& c = s.control;
  const model::Model& m = in.model;
  const int N = m.num_regions(), L = m.num_tie_lines(), n = m.num_states();
  const bool use_primary = c.present && c.primary;
  const bool use_mpc = c.present && c.secondary == Secondary::kMpc;
  const bool use_agc = c.present && c.secondary == Secondary::kPiAgc;
  const mpc::Controller* k = in.controller ? &*in.controller : nullptr;

  // Plant: x' = A_p x + B_d ΔP + B_u u; outputs y = C_y x (Δf pu, ties); u_prim = C_nu x.
  Eigen::MatrixXd Ap, Bdp, Bup, Cy, Cnu;
  if (use_primary) {
    const primary::ClosedLoop cl =
        primary::close_primary_loop(m, in.primary->theta, in.primary->converter);
    Ap = cl.A;
    Bdp = cl.B_disturbance;
    Bup = cl.B_ibr;
    Cy = cl.C.topRows(N + L);
    Cnu = cl.C.bottomRows(N);
  } else {
    Ap = m.A;
    Bdp = m.B_disturbance;
    Bup = m.B_ibr;
    Cy = m.C;
    Cnu = Eigen::MatrixXd::Zero(N, n);
  }
  const Eigen::Index np = Ap.rows();
  const Eigen::Index nz = use_mpc ? k->observer_A.rows() : 0;
  const Eigen::Index na = use_agc ? N : 0;
  const Eigen::Index nx = np + nz + na;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nx, nx), Bd = Eigen::MatrixXd::Zero(nx, N),
                  Bu = Eigen::MatrixXd::Zero(nx, N);
  A.topLeftCorner(np, np) = Ap;
  Bd.topRows(np) = Bdp;
  Bu.topRows(np) = Bup;
  if (use_mpc) {
    // ż = (A_o − M C_o) z + M y + B_o μ,  μ = C_nu x + u.
    const Eigen::MatrixXd& M = k->observer_gain;
    A.block(np, np, nz, nz) = k->observer_A - M * k->observer_C;
    A.block(np, 0, nz, np) = M * Cy + k->observer_B_ibr * Cnu;
    Bu.middleRows(np, nz) = k->observer_B_ibr;
  }
  if (use_agc) {
    // ∫ACE_i: ACE_i = ΔP_TL,i + β_i Δf_i (region base), ΔP_TL,i = Σ ± P_l S_base / S_T(i).
    for (int i = 0; i < N; ++i) {
      A(np + nz + i, m.regions[static_cast<std::size_t>(i)].frequency_state) =
          m.regions[static_cast<std::size_t>(i)].beta_pu;
    }
    for (int l = 0; l < L; ++l) {
      const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
      const double sb = m.system_base_gw;
      A(np + nz + t.from_region, t.state) +=
          sb / m.regions[static_cast<std::size_t>(t.from_region)].base_gw;
      A(np + nz + t.to_region, t.state) -=
          sb / m.regions[static_cast<std::size_t>(t.to_region)].base_gw;
    }
  }

  // Limits used by the controllers and the metrics.
  const mpc::MpcSettings limits = k ? k->settings : mpc::MpcSettings{};
  std::vector<double> lambda(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) lambda[static_cast<std::size_t>(i)] = m.regions[static_cast<std::size_t>(i)].ibr_share;

  // Time grid: the metrics grid with every breakpoint.
  const Disturbance dist = build_disturbance(s);
  const double dt = limits.dt_s;
  const int h = limits.applied_steps, Om = limits.horizon_steps;
  std::vector<double> scada, moves;
  if (use_mpc || use_agc) {
    const double period = use_mpc ? h * dt : c.agc_period_s;
    for (long j = 0;; ++j) {
      const double t = c.first_instant_s + static_cast<double>(j) * period;
      if (t > s.duration_s + 1e-9) break;
      scada.push_back(std::min(t, s.duration_s));
    }
    if (use_mpc) {
      for (long j = 0;; ++j) {
        const double t = c.first_instant_s + static_cast<double>(j) * dt;
        if (t > s.duration_s + 1e-9) break;
        moves.push_back(std::min(t, s.duration_s));
      }
    } else {
      moves = scada;
    }
  }
  std::vector<double> t = sim::sample_times(s);
  const double step = sim::metrics_step_s(s);
  std::vector<double> extra = dist.change_times;
  extra.insert(extra.end(), moves.begin(), moves.end());
  for (double te : extra) {
    // Snap a grid point within 1e-9 step onto the breakpoint, else insert it.
    const auto it = std::lower_bound(t.begin(), t.end(), te - 1e-9 * step);
    if (it != t.end() && std::abs(*it - te) <= 1e-9 * step)
      *it = te;
    else if (te <= s.duration_s)
      t.insert(it, te);
  }
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  auto snap = [&](std::vector<double>& v) {
    for (double& x : v) {
      const auto it = std::lower_bound(t.begin(), t.end(), x - 1e-9 * step);
      if (it != t.end() && std::abs(*it - x) <= 1e-9 * step) x = *it;
    }
  };
  snap(scada);
  snap(moves);

  RunResult r;
  r.t_s = t;
  const Eigen::Index ns = static_cast<Eigen::Index>(t.size());
  r.in_output.resize(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double q = t[i] / s.output.step_s;
    bool on = std::abs(q - std::round(q)) <= 1e-9 * std::max(1.0, q) || i + 1 == t.size();
    for (const auto& e : s.events) on = on || e.time_s == t[i];
    r.in_output[i] = on;
  }
  r.df.resize(ns, N);
  r.rocof.resize(ns, N);
  r.u_primary.resize(ns, N);
  r.u_secondary.resize(ns, N);
  r.injection.resize(ns, N);
  r.tie.resize(ns, L);
  r.dp_hat = Eigen::MatrixXd::Zero(ns, N);
  r.dp.resize(ns, N);

  // State and controller memory.
  Eigen::VectorXd X = Eigen::VectorXd::Zero(nx);
  Eigen::MatrixXd Xs(ns, nx);  // the state at every sample
  if (use_mpc) {
    for (const auto& [region, value] : c.initial_disturbance) {
      for (int i = 0; i < N; ++i)
        if (m.regions[static_cast<std::size_t>(i)].name == region) X(np + nz - N + i) = value;
    }
  }
  Eigen::VectorXd u = Eigen::VectorXd::Zero(N);
  std::vector<Eigen::VectorXd> plan;  // absolute setpoints u_0..u_{Ω−1} of the last good solve
  double plan_start = 0.0;
  io::SplitMix64 reinit_rng(c.reinit_seed);
  std::size_t next_event = 0, next_scada = 0, next_move = 0;

  std::unique_ptr<qp::QpSolver> solver;
  qp::QpProblem problem;
  qp::ActiveSet warm;
  bool have_warm = false;
  if (use_mpc) {
    solver = c.backend == "ipopt" ? qp::make_ipopt_qp_solver() : qp::make_goldfarb_idnani_solver();
    problem = k->qp.instantiate(Eigen::VectorXd::Zero(k->qp.num_parameters()));
    warm = k->qp.slack_bounds();  // the first solve's warm start
    have_warm = true;
  }
  const Eigen::Index nr_red = use_mpc ? k->num_reduced_states() : 0;
  const Eigen::Index nxi = use_mpc ? k->prediction.Phi.rows() : 0;
  Eigen::VectorXd param(use_mpc ? k->qp.num_parameters() : 0);
  auto primary_states = [&](Eigen::VectorXd& out) {  // ξ's primary part from the plant
    out.setZero();
    if (use_primary) out = X.segment(n, 2 * N);
  };
  Eigen::VectorXd xi_primary(2 * N);

  auto solve_mpc = [&](double now) {
    param.head(nr_red) = X.segment(np, nr_red);
    primary_states(xi_primary);
    param.segment(nr_red, nxi - nr_red) = xi_primary;
    param.segment(nxi, N) = X.segment(np + nz - N, N);
    param.tail(N) = u;
    if (hooks && hooks->corrupt_estimate) hooks->corrupt_estimate(now, param);
    if (!param.allFinite()) {
      // A non-finite estimate: no solve on it; the last applied plan is held.
      Eigen::Index bad = 0;
      while (std::isfinite(param(bad))) ++bad;
      SolveRecord rec;
      rec.t_s = now;
      rec.status = qp::QpStatus::kNumericalError;
      rec.applied = false;
      rec.non_finite_estimate = true;
      rec.message = "parameter entry " + std::to_string(bad) + " is " + format_number(param(bad));
      rec.objective = std::nan("");
      rec.primal_residual = rec.dual_residual = std::nan("");
      rec.slacks = Eigen::VectorXd::Constant(k->qp.num_slacks, std::nan(""));
      rec.parameter = param;
      ++r.failed_solves;
      r.solves.push_back(rec);
      return;
    }
    k->qp.update(param, problem);
    qp::QpResult res = solver->solve(problem, k->qp_settings, have_warm ? &warm : nullptr);
    SolveRecord rec;
    rec.t_s = now;
    rec.status = res.status;
    rec.iterations = res.iterations;
    rec.objective = res.objective;
    rec.primal_residual = res.primal_residual;
    rec.dual_residual = res.dual_residual;
    rec.solve_time_s = res.solve_time_s;
    rec.message = res.message;
    rec.parameter = param;
    const bool ok = res.status == qp::QpStatus::kSolved && res.x.allFinite();
    if (ok) {
      rec.slacks = res.x.tail(k->qp.num_slacks);
      std::map<std::string, int> counts;
      for (int row : res.active.rows) ++counts[k->qp.row_kind[static_cast<std::size_t>(row)]];
      rec.active.assign(counts.begin(), counts.end());
      plan.assign(static_cast<std::size_t>(Om), u);
      Eigen::VectorXd acc = u;
      for (int j = 0; j < Om; ++j) {
        acc += res.x.segment(j * N, N);
        plan[static_cast<std::size_t>(j)] = acc;
      }
      plan_start = now;
      rec.plan.resize(N, Om);
      for (int j = 0; j < Om; ++j) rec.plan.col(j) = plan[static_cast<std::size_t>(j)];
      warm = res.active;
      have_warm = true;
      if (r.first_prediction_t_s < 0) {
        // The prediction model stepped with the plan (for the tests' exactness check).
        r.first_prediction_t_s = now;
        const mpc::PredictionModel& pm = k->prediction;
        Eigen::VectorXd xi = param.head(nxi);
        const Eigen::VectorXd dph = param.segment(nxi, N);
        for (int j = 0; j <= h; ++j) {
          r.first_prediction_df.push_back(pm.C_f * xi);
          xi = pm.Phi * xi + pm.Gamma_u * plan[static_cast<std::size_t>(j)] + pm.Gamma_d * dph;
        }
      }
    } else {
      rec.applied = false;
      rec.slacks = Eigen::VectorXd::Constant(k->qp.num_slacks, std::nan(""));
      ++r.failed_solves;
      warm = k->qp.slack_bounds();
    }
    r.solves.push_back(rec);
  };

  // The name of entry j of X (for messages).
  auto state_name = [&](Eigen::Index j) -> std::string {
    std::string name;
    if (j < n) {
      name = m.state_names[static_cast<std::size_t>(j)];
    } else if (j < np) {
      const Eigen::Index q = j - n;
      name = "primary." + m.regions[static_cast<std::size_t>(q / 2)].name +
             (q % 2 == 0 ? ".z_d" : ".z_c");
    } else if (j < np + nz) {
      name = "observer." + k->observer_state_names[static_cast<std::size_t>(j - np)];
    } else {
      name = "agc." + m.regions[static_cast<std::size_t>(j - np - nz)].name + ".integral_ace";
    }
    return "X[" + std::to_string(j) + "] \"" + name + "\"";
  };

  ZohPropagator zoh(A, Bd, Bu);
  std::unique_ptr<sim::LinearCvode> cvode;
  if (c.propagator == Propagator::kCvode || !c.present)
    cvode = std::make_unique<sim::LinearCvode>(A, s.integrator);
  bool cvode_fresh = true;
  Eigen::VectorXd dp = Eigen::VectorXd::Zero(N), dp_prev = dp, u_prev = u;
  const double tol = 1e-9 * step;

  for (Eigen::Index i = 0; i < ns; ++i) {
    const double now = t[static_cast<std::size_t>(i)];
    bool state_jumped = false;  // a detector moved the estimate: CVODE must restart
    // 1. The disturbance in force from now on.
    dist.at(now + tol, dp);
    // 2. Event detection. Oracle: on each event, ΔP̂ of its region := f ΔP, f seeded.
    if (use_mpc && c.reinitialize_on_event && c.detector == sim::Detector::kOracle) {
      while (next_event < dist.detectable_events.size() &&
             dist.detectable_events[next_event].first <= now + tol) {
        const int reg = dist.detectable_events[next_event].second;
        const double f = reinit_rng.uniform(c.reinit_fraction_min, c.reinit_fraction_max);
        X(np + nz - N + reg) = f * dp(reg);
        state_jumped = true;
        ++next_event;
      }
    }
    // RoCoF-jump detector: a load step makes dΔf_i/dt jump by ΔP_step / 2H_i while every
    // other term of the swing equation is continuous, except the IBR input, whose change is
    // known and cancels: ΔP_step ≈ 2 H_i [Δf_i'(t+) − Δf_i'(t−)] − λ_i Δu_i. It runs before the
    // SCADA instant of the same sample, so a solve at the instant of a step already sees it.
    if (use_mpc && c.reinitialize_on_event && c.detector == sim::Detector::kRocof) {
      for (int j = 0; j < N; ++j) {
        const auto& reg = m.regions[static_cast<std::size_t>(j)];
        const double step_est =
            2.0 * reg.inertia_h_s * Bdp.row(reg.frequency_state).dot(dp - dp_prev);
        if (std::abs(step_est) >= c.detector_threshold_pu) {
          X(np + nz - N + j) += step_est;
          state_jumped = true;
        }
      }
    }
    // 3. SCADA instants: an MPC solve or an AGC dispatch.
    while (next_scada < scada.size() && scada[next_scada] <= now + tol) {
      if (use_mpc) solve_mpc(now);
      if (use_agc) {
        // Dispatch, clipped so that the total injection μ = u_prim + u stays in the headroom.
        const Eigen::VectorXd u_prim = Cnu * X.head(np);
        for (int j = 0; j < N; ++j) {
          const double cmd = -c.agc_integral_gain * X(np + nz + j) /
                             std::max(lambda[static_cast<std::size_t>(j)], 1e-9);
          u(j) = std::clamp(cmd, -limits.p_star - u_prim(j), 1.0 - limits.p_star - u_prim(j));
        }
      }
      ++next_scada;
    }
    // 4. Setpoint moves (ZOH at Δt) from the plan.
    while (use_mpc && next_move < moves.size() && moves[next_move] <= now + tol) {
      if (!plan.empty()) {
        const long step_index = std::lround((now - plan_start) / dt);
        u = plan[static_cast<std::size_t>(std::clamp<long>(step_index, 0, Om - 1))];
      }
      ++next_move;
    }
    // 5. Record (the outputs are formed from the stored states after the loop).
    Xs.row(i) = X.transpose();
    r.u_secondary.row(i) = u.transpose();
    r.dp.row(i) = dp.transpose();
    if (!X.allFinite()) {
      Eigen::Index bad = 0;
      while (std::isfinite(X(bad))) ++bad;
      throw NumericalError("simulate: the state " + state_name(bad) + " is " +
                           format_number(X(bad)) + " at t = " + format_number(now) + " s (" +
                           s.source_file +
                           "); the run is stopped and nothing is written (an unstable loop: "
                           "check the grid's parameters and the controller)");
    }
    if (i + 1 == ns) break;
    // 6. Propagate to the next sample with the forcing constant.
    const double next = t[static_cast<std::size_t>(i + 1)];
    if (cvode) {
      try {
        if (cvode_fresh || state_jumped || dp != dp_prev || u != u_prev) {
          cvode->reset(now, X, Bd * dp + Bu * u, s.duration_s);
          cvode_fresh = false;
        }
        X = cvode->advance(next);
      } catch (const NumericalError& e) {
        const long j = cvode->failed_state();
        throw NumericalError("simulate: " + std::string(e.what()) +
                             (j >= 0 ? " = " + state_name(j) : std::string()) + " (" +
                             s.source_file +
                             "); the run is stopped and nothing is written (raise "
                             "integrator.max_num_steps or check the loop's stability)");
      }
    } else {
      zoh.step(next - now, dp, u, X);
    }
    dp_prev = dp;
    u_prev = u;
    ++r.propagation_steps;
    if (progress) progress(next, s.duration_s);
  }
  if (cvode) r.cvode_stats = cvode->stats();
  // Outputs of every sample at once: Δf, dΔf/dt (with the forcing in force from the sample on),
  // tie flows, u_prim, ΔP̂.
  const auto xp = Xs.leftCols(np);
  Eigen::MatrixXd Af(N, np), Bdf(N, N), Buf(N, N);
  for (int j = 0; j < N; ++j) {
    const int fs = m.regions[static_cast<std::size_t>(j)].frequency_state;
    r.df.col(j) = xp.col(fs);
    Af.row(j) = Ap.row(fs);
    Bdf.row(j) = Bdp.row(fs);
    Buf.row(j) = Bup.row(fs);
  }
  r.rocof.noalias() = xp * Af.transpose();
  r.rocof.noalias() += r.dp * Bdf.transpose();
  r.rocof.noalias() += r.u_secondary * Buf.transpose();
  r.tie.noalias() = xp * Cy.bottomRows(L).transpose();
  r.u_primary.noalias() = xp * Cnu.transpose();
  r.injection = r.u_primary + r.u_secondary;
  if (use_mpc) r.dp_hat = Xs.middleCols(np + nz - N, N);
  return r;
}

}  // namespace ffr::closedloop
