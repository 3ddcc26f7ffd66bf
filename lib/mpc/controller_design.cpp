#include "mpc/controller_design.hpp"

#include <algorithm>
#include <stdexcept>
#include <cmath>
#include <cstdio>
#include <memory>

#include "io/errors.hpp"
#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"
#include "lti/dense.hpp"
#include "mpc/condense.hpp"
#include "mpc/lifted_qp.hpp"
#include "mpc/prediction.hpp"
#include "observer/area_observers.hpp"
#include "qp/ipopt_qp.hpp"

namespace ffr::mpc {
namespace {

using io::Json;

const char* embedding_name(PrimaryEmbedding e) {
  return e == PrimaryEmbedding::kTustin ? "tustin" : "exact";
}

Json qp_result_json(const TestSolve& t) {
  const qp::QpResult& r = t.result;
  return Json{{"backend", t.backend},
              {"status", qp::to_string(r.status)},
              {"iterations", r.iterations},
              {"objective", r.objective},
              {"primal_residual", r.primal_residual},
              {"dual_residual", r.dual_residual},
              {"dual_residual_relative", r.dual_residual_relative},
              {"active_constraints", r.active.rows.size()}};  // no time: the file is reproducible
}

}  // namespace

void check_same_grid(const reduce::ReducedArtifact& r, const primary::PrimaryArtifact& p) {
  if (r.grid_hash != p.grid_hash) {
    throw InputError(p.file + ": /source/grid_hash_sha256: got \"" + p.grid_hash +
                     "\" (grid \"" + p.grid_name + "\"); expected \"" + r.grid_hash +
                     "\", the grid " + r.file +
                     " was reduced from (re-run design-primary or reduce-model on the same grid)");
  }
}

namespace {

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

void check_artifacts_agree(const reduce::ReducedArtifact& r, const primary::PrimaryArtifact& p) {
  io::check_grid_not_stale(r, "ffr reduce-model " + r.grid_file + " -o " + r.file +
                              " with the settings it was made with");
  io::check_grid_not_stale(p, "ffr design-primary " + p.grid_file + " -o " + p.file +
                              " with the settings it was made with");
  check_same_grid(r, p);
  if (r.region_names != p.region_names) {
    throw InputError(p.file + ": /regions: got " + join_names(p.region_names) +
                     "; expected the regions of " + r.file + " (" + join_names(r.region_names) +
                     ") in that order (the file was edited or truncated: re-run ffr "
                     "design-primary " + (p.grid_file.empty() ? "GRID" : p.grid_file) + " -o " +
                     p.file + ")");
  }
}

namespace {

Json design_record(const ControllerDesign& d) {
  Json tests = Json::array();
  for (const auto& t : d.test_solves) tests.push_back(qp_result_json(t));
  const Json test_solves{{"parameter", d.test_parameter_description}, {"results", tests}};
  if (d.controller.per_area_observers())
    return Json{{"observer",
                 {{"areas", d.area_record ? *d.area_record : Json::array()},
                  {"certificate", {{"message", d.area_observers}}}}},
                {"test_solves", test_solves}};
  const observer::KalmanBucyObserver& o = d.observer;
  Json modes = Json::array();
  for (const auto& m : o.certificate.modes) {
    modes.push_back({{"eigenvalue", {m.eigenvalue.real(), m.eigenvalue.imag()}},
                     {"sigma_min_relative", m.sigma_min_relative},
                     {"detectable", m.detectable}});
  }
  Json record{
      {"observer",
       {{"Q", io::matrix_to_json(o.Q)},
        {"R", io::matrix_to_json(o.R)},
        {"Sigma", io::matrix_to_json(o.Sigma)},
        {"riccati_relative_residual", o.riccati_relative_residual},
        {"certificate",
         {{"message", o.certificate.message},
          {"hautus_modes", modes},
          {"rosenbrock_rank_at_zero", o.certificate.rosenbrock_rank_at_zero},
          {"rosenbrock_full_rank", o.certificate.rosenbrock_full_rank}}}}},
      {"test_solves", test_solves}};
  if (d.has_terminal) record["terminal"] = terminal_to_json(d.terminal);
  return record;
}


// The distributed architecture: the region blocks from the prediction model, and a test solve
// of the cooperative scheme iterated to convergence, beside the centralised QP's when it is
// small enough to build (the design-time check that the two agree).
void design_distributed(const reduce::ReducedArtifact& red, const MpcConfig& cfg,
                        bool reference_solve, const std::vector<std::pair<int, int>>& ties,
                        ControllerDesign& d) {
  Controller& c = d.controller;
  const MpcSettings& s = cfg.mpc;
  c.distributed = make_distributed_qp(c.prediction, s, ties);
  // Test parameter: the centralised design's (1 s after a -0.02 pu step in the first region),
  // from the prediction model alone (ξ stepped from rest, 5 moves of dt_s at most 1 s).
  const Eigen::Index N = red.num_regions(), nxi = c.prediction.Phi.rows();
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(nxi);
  const int steps = std::max(1, static_cast<int>(std::lround(1.0 / s.dt_s)));
  for (int k = 0; k < steps; ++k) xi = c.prediction.Phi * xi + c.prediction.Gamma_d.col(0) * -0.02;
  d.test_parameter = Eigen::VectorXd::Zero(nxi + 2 * N);
  d.test_parameter.head(nxi) = xi;
  d.test_parameter(nxi) = -0.018;
  d.test_parameter_description = "1 s after a -0.02 pu step in " + red.region_names[0] +
                                 " (prediction model), estimate -0.018 pu, no setpoint yet";
  DistributedSolver solver(c.distributed, c.prediction, s, red.ibr_share, red.f0_hz, cfg.qp);
  const DistributedResult r = solver.solve(d.test_parameter, 0);  // the runtime's budget
  TestSolve t;
  t.backend = "distributed (" + std::to_string(r.coordination_iterations) + " coordination iterations" +
              (r.polished ? "; polished in " + std::to_string(r.polish_rounds) +
                                  (r.polish_rounds == 1 ? " round" : " rounds")
               : r.polish_tried ? "; polish not kept: " + r.polish_note
               : !r.polish_note.empty() ? "; polish " + r.polish_note : std::string()) + ")";
  t.result.status = r.status;
  t.result.iterations = r.qp_iterations_max;
  t.result.objective = r.objective;
  t.result.solve_time_s = r.wall_time_s;
  t.result.message = r.message;
  d.test_solves.push_back(t);
  d.distributed_iterations = r.coordination_iterations;
  const QpSize size = condensed_size(s, static_cast<int>(N), red.num_tie_lines());
  if (reference_solve &&
      static_cast<double>(size.variables) * static_cast<double>(size.constraints) <= kMaxDenseQpEntries) {
    MpcSettings centralised = s;
    centralised.architecture = Architecture::kCentralised;
    const CondensedQp q = condense(c.prediction, centralised, red.ibr_share, red.f0_hz);
    auto gi = qp::make_goldfarb_idnani_solver();
    d.test_solves.push_back({gi->name() + " (centralised QP)", gi->solve(q.instantiate(d.test_parameter), cfg.qp)});
  } else {
    d.skipped_reference = reference_solve ? "centralised reference skipped: its dense QP would exceed " +
                                                format_number(kMaxDenseQpEntries) + " entries"
                                          : "centralised reference skipped (--no-reference-solve)";
  }
  if (r.status != qp::QpStatus::kSolved)
    throw NumericalError("design-controller: the distributed test solve ended " +
                         qp::to_string(r.status) + ": " + r.message + "; check " + cfg.file);
  for (const TestSolve& ts : d.test_solves)
    if (ts.result.status != qp::QpStatus::kSolved)
      throw NumericalError("design-controller: the test solve with " + ts.backend + " ended " +
                           qp::to_string(ts.result.status) + " after " +
                           std::to_string(ts.result.iterations) + " iterations (" +
                           ts.result.message + "); check " + cfg.file);
  c.record = std::make_shared<const Json>(design_record(d));
}

}  // namespace

ControllerDesign design_controller(const reduce::ReducedArtifact& red,
                                   const primary::PrimaryArtifact& prim_in, const MpcConfig& cfg,
                                   bool reference_solve) {
  check_artifacts_agree(red, prim_in);
  cfg.Validate(red.region_names);
  const MpcSettings& s = cfg.mpc;
  const Eigen::Index N = red.num_regions();
  // Without primary in the prediction, F_i = 0 (θ = 0): the MPC acts alone.
  primary::PrimaryArtifact prim_used = prim_in;
  if (!s.primary_in_prediction)
    for (auto& t : prim_used.theta) t = primary::PrimaryParameters{};
  const primary::PrimaryArtifact& prim = prim_used;
  if (s.architecture == Architecture::kCentralised) {
    // Fail at once, before the observer design, if the dense QP cannot be built.
    const QpSize size = condensed_size(s, static_cast<int>(N), red.num_tie_lines());
    if (static_cast<double>(size.variables) * static_cast<double>(size.constraints) >
        kMaxDenseQpEntries)
      (void)condense(PredictionModel{PrimaryEmbedding::kExact, s.dt_s, Eigen::MatrixXd::Zero(1, 1),
                                     Eigen::MatrixXd::Zero(1, N), Eigen::MatrixXd::Zero(1, N),
                                     Eigen::MatrixXd::Zero(N, 1), Eigen::MatrixXd::Zero(red.num_tie_lines(), 1),
                                     Eigen::MatrixXd::Zero(N, 1), 1},
                     s, red.ibr_share, red.f0_hz);
  }
  ControllerDesign d;
  Controller& c = d.controller;
  c.grid_name = red.grid_name;
  c.grid_hash = red.grid_hash;
  c.reduced = {red.file, red.hash, red.edited};
  c.primary = {prim.file, prim.hash, prim.edited};
  c.settings_file = {cfg.file, cfg.hash};
  c.f0_hz = red.f0_hz;
  c.region_names = red.region_names;
  c.tie_names.assign(red.output_names.begin() + N, red.output_names.end());
  c.ibr_share = red.ibr_share;
  c.settings = s;
  c.observer_settings = cfg.observer;
  c.qp_settings = cfg.qp;
  c.converter = prim.converter;
  c.theta = prim.theta;

  // Observer: the centralised Kalman-Bucy filter, or (distributed) one per area.
  std::vector<std::pair<int, int>> ties;
  observer::ObserverModel om{red.A,           red.B_disturbance,  red.B_ibr,       red.C,
                             red.state_names, red.output_names, red.region_names};
  if (s.architecture == Architecture::kDistributed) {
    const observer::AreaObservers ao = observer::design_area_observers(om, cfg.observer);
    // Each tie-line's two end regions (the neighbourhoods' graph): the areas it enters.
    std::vector<std::vector<int>> ends(static_cast<std::size_t>(red.num_tie_lines()));
    for (const observer::AreaObserver& a : ao.areas)
      for (int y : a.tie_outputs) ends[static_cast<std::size_t>(y - N)].push_back(a.region_index);
    for (std::size_t l = 0; l < ends.size(); ++l) {
      if (ends[l].size() != 2)
        throw InputError(red.file + ": tie-line " +
                         red.output_names[static_cast<std::size_t>(N) + l] + " enters " +
                         std::to_string(ends[l].size()) + " areas; expected its two end regions");
      ties.emplace_back(ends[l][0], ends[l][1]);
    }
    c.observer_A = ao.F;
    c.observer_B_ibr = ao.B;
    c.observer_C = Eigen::MatrixXd::Zero(ao.num_outputs, ao.num_z);
    c.observer_gain = ao.K;
    // F is blockdiag(F_i) up to a symmetric permutation of z (each ΔP̂_i sits after all the
    // x̂): its eigenvalues are the areas', area by area.
    {
      Eigen::Index total = 0;
      for (const observer::AreaObserver& a : ao.areas) total += a.F.rows();
      if (total != ao.F.rows())
        throw std::logic_error("design-controller: the areas' observer blocks do not fill F");
      c.observer_error_eigenvalues.resize(total);
      Eigen::Index at = 0;
      for (const observer::AreaObserver& a : ao.areas) {
        const Eigen::VectorXcd ev = lti::eigenvalues(a.F);
        c.observer_error_eigenvalues.segment(at, ev.size()) = ev;
        at += ev.size();
      }
    }
    c.observer_state_index = ao.z_state_index;
    c.tie_state_index = ao.tie_state_index;
    c.tie_output_index = ao.tie_output_index;
    for (int x : ao.z_state_index) c.observer_state_names.push_back(red.state_names[static_cast<std::size_t>(x)]);
    for (const auto& n : red.region_names) c.observer_state_names.push_back("dP_" + n);
    c.detectable = ao.detectable;
    d.area_observers = ao.message;
    Json areas = Json::array();
    for (const observer::AreaObserver& a : ao.areas)
      areas.push_back({{"region", a.region},
                       {"certificate", a.design.certificate.message},
                       {"riccati_relative_residual", a.design.riccati_relative_residual}});
    d.area_record = std::make_shared<Json>(std::move(areas));
  } else {
    d.observer = observer::design_kalman_bucy(om, cfg.observer);
    c.observer_A = d.observer.A;
    c.observer_B_ibr = d.observer.B_ibr;
    c.observer_C = d.observer.C;
    c.observer_gain = d.observer.gain;
    c.observer_error_eigenvalues = d.observer.error_eigenvalues;
    c.observer_state_names = d.observer.state_names;
    c.detectable = d.observer.certificate.detectable;
  }

  // Prediction: both embeddings measured against the continuous loop (0.02 pu steps, the
  // horizon), the configured one kept.
  const int steps = s.horizon_steps;
  const PredictionModel exact = make_prediction_model(red, prim, s.dt_s, PrimaryEmbedding::kExact);
  const PredictionModel tustin =
      make_prediction_model(red, prim, s.dt_s, PrimaryEmbedding::kTustin);
  const std::vector<double> errors = prediction_errors_hz(red, prim, {&exact, &tustin}, -0.02, steps);
  c.prediction_error_exact_hz = errors[0];
  c.prediction_error_tustin_hz = errors[1];
  c.prediction = s.embedding == PrimaryEmbedding::kExact ? exact : tustin;
  {
    // A Tustin prediction that diverges where the continuous loop does not (a dt_s too long for
    // the loop's fast modes) is named here: the QP built on it fails, and that failure would
    // otherwise look like one of the weights' scaling.
    auto spectral_radius = [](const Eigen::MatrixXd& M) {
      return M.size() ? lti::eigenvalues(M).cwiseAbs().maxCoeff() : 0.0;
    };
    constexpr double kStable = 1.0 + 1e-9;
    // (Two dense eigenvalue problems of the whole loop: only for the Tustin embedding.)
    const bool tustin_used = s.embedding == PrimaryEmbedding::kTustin;
    const double rho_exact = tustin_used ? spectral_radius(exact.Phi) : 0.0;
    const double rho_tustin = tustin_used ? spectral_radius(tustin.Phi) : 0.0;
    if (tustin_used && rho_exact <= kStable &&
        (!(rho_tustin <= kStable) || !std::isfinite(c.prediction_error_tustin_hz))) {
      throw NumericalError(
          "design-controller: the tustin prediction is unstable at dt_s = " +
          format_number(s.dt_s) + " s (spectral radius of Phi " + format_number(rho_tustin) +
          " > 1; the continuous loop's, by the exact embedding, " + format_number(rho_exact) +
          "); its prediction error against the continuous loop over the horizon (" +
          std::to_string(steps) + " steps after a -0.02 pu step) is " +
          format_number(c.prediction_error_tustin_hz) + " Hz, the exact embedding's " +
          format_number(c.prediction_error_exact_hz) +
          " Hz; use primary_embedding \"exact\" or a shorter dt_s in " + cfg.file);
    }
  }
  if (c.is_distributed()) {
    design_distributed(red, cfg, reference_solve, ties, d);
    return d;
  }
  c.qp = condense(c.prediction, s, red.ibr_share, red.f0_hz);
  if (s.terminal == TerminalKind::kLqr) {
    d.terminal = design_terminal(c.prediction, s);
    add_terminal(d.terminal, c.prediction, s, c.qp);
    d.has_terminal = true;
  }

  // Test solve: 1 s after a 0.02 pu load step in the first region (continuous loop, matrix
  // exponential), the estimate 90 % of the true step, no setpoint yet.
  const ContinuousLoop cl = continuous_loop(red, prim);
  const Eigen::Index n = cl.A.rows(), nxi = c.prediction.Phi.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = cl.A;
  aug.topRightCorner(n, 1) = cl.B_d.col(0) * -0.02;
  const Eigen::VectorXd x1 = lti::expm(aug).topRightCorner(n, 1);
  d.test_parameter = Eigen::VectorXd::Zero(c.qp.num_parameters());
  // Exact: ξ = [x̂; z] is the continuous loop's state. Tustin: [x̂; w], w the discrete filter
  // states; w is taken as zero (the filter state at rest), x̂ the same.
  if (s.embedding == PrimaryEmbedding::kExact)
    d.test_parameter.head(n) = x1;
  else
    d.test_parameter.head(red.A.rows()) = x1.head(red.A.rows());
  d.test_parameter(nxi) = -0.018;
  d.test_parameter_description = "1 s after a -0.02 pu step in " + red.region_names[0] +
                                 ", estimate -0.018 pu, no setpoint yet";
  const qp::QpProblem problem = c.qp.instantiate(d.test_parameter);
  auto gi = qp::make_goldfarb_idnani_solver();
  d.test_solves.push_back({gi->name(), gi->solve(problem, cfg.qp)});
  // The Ipopt reference on the lifted QP, when its (dense-stored) matrices stay moderate: the
  // lifted form has Ω n_ξ more variables and rows, and is only a check.
  const double lifted_entries =
      static_cast<double>(c.qp.num_constraints() + s.horizon_steps * (nxi + N)) *
      static_cast<double>(c.qp.num_variables() + s.horizon_steps * (nxi + N));
  if (!reference_solve) {
    d.skipped_reference = "Ipopt reference skipped (--no-reference-solve)";
  } else if (d.has_terminal) {
    d.skipped_reference =
        "Ipopt reference skipped: the lifted QP has no terminal cost and set (terminal \"lqr\")";
  } else if (lifted_entries <= kMaxDenseQpEntries) {
    const LiftedQp lifted = lift(c.prediction, s, red.ibr_share, red.f0_hz, d.test_parameter);
    auto ip = qp::make_ipopt_qp_solver();
    TestSolve ipopt{ip->name() + " (lifted QP)", ip->solve(lifted.problem, cfg.qp)};
    ipopt.result.objective -= lifted.free_response_cost;  // the condensed objective
    d.test_solves.push_back(ipopt);
  } else {
    d.skipped_reference = "Ipopt reference skipped: the lifted QP would have " +
                          format_number(lifted_entries) + " dense entries (limit " +
                          format_number(kMaxDenseQpEntries) + ")";
  }
  for (const TestSolve& t : d.test_solves) {
    if (t.result.status != qp::QpStatus::kSolved) {
      const char* cause =
          t.result.status == qp::QpStatus::kMaxIterations
              ? "raise qp.max_iterations in "
              : (t.result.status == qp::QpStatus::kInfeasible
                     ? "the hard rows (headroom, slew) contradict each other: check p_star and "
                       "slew_pu_per_step in "
                     : "check the weights' scaling (q, r, slack_weights) in ");
      throw NumericalError("design-controller: the test solve with " + t.backend + " ended " +
                           qp::to_string(t.result.status) + " after " +
                           std::to_string(t.result.iterations) + " iterations (" +
                           t.result.message + "; limit " +
                           std::to_string(cfg.qp.max_iterations) + "); " + cause + cfg.file);
    }
  }
  // The design record controller.json keeps beside what the runner reads.
  c.record = std::make_shared<const Json>(design_record(d));
  return d;
}


std::string format_controller_report(const ControllerDesign& d) {
  const Controller& c = d.controller;
  const observer::KalmanBucyObserver& o = d.observer;
  std::string out;
  char line[512];
  if (c.per_area_observers()) {
    std::snprintf(line, sizeof line,
                  "Observer: %d per-area Kalman-Bucy filters (each: its region's states and "
                  "disturbance, from its frequency; its tie flows measured inputs), %d states\n",
                  c.num_regions(), static_cast<int>(c.observer_A.rows()));
    out += line;
    out += "  " + d.area_observers + "\n";
  } else {
    std::snprintf(line, sizeof line,
                  "Observer: continuous Kalman-Bucy filter on %d states (%d reduced + %d "
                  "disturbances), %d outputs\n",
                  static_cast<int>(o.A.rows()), c.num_reduced_states(), c.num_regions(),
                  static_cast<int>(o.C.rows()));
    out += line;
    out += "  certificate: " + o.certificate.message + "\n";
    std::snprintf(line, sizeof line, "  Riccati relative residual %.2e\n",
                  o.riccati_relative_residual);
    out += line;
  }
  out += "  error eigenvalues (1/s):";
  const Eigen::VectorXcd& ev = c.observer_error_eigenvalues;
  const Eigen::Index shown = std::min<Eigen::Index>(ev.size(), 40);
  for (Eigen::Index i = 0; i < shown; ++i) {
    const auto e = ev(i);
    if (e.imag() < 0) continue;
    if (e.imag() > 0)
      std::snprintf(line, sizeof line, " %.4g±%.4gj", e.real(), e.imag());
    else
      std::snprintf(line, sizeof line, " %.4g", e.real());
    out += line;
  }
  if (ev.size() > shown) out += " ... (" + std::to_string(ev.size() - shown) + " more)";
  out += "\n";
  std::snprintf(line, sizeof line,
                "Prediction (dt %.3g s, horizon %d, %d applied): %s embedding, %d states; "
                "prediction error vs the continuous loop: exact %.2e Hz, Tustin %.2e Hz\n",
                c.settings.dt_s, c.settings.horizon_steps, c.settings.applied_steps,
                embedding_name(c.prediction.embedding), static_cast<int>(c.prediction.Phi.rows()),
                c.prediction_error_exact_hz, c.prediction_error_tustin_hz);
  out += line;
  // What the two figures mean (docs/controller.md, "Prediction model and the primary embedding").
  const double band = c.settings.frequency_band_hz, tustin = c.prediction_error_tustin_hz;
  std::string verdict;
  if (!std::isfinite(tustin) || tustin > 0.5 * c.f0_hz)
    verdict = "diverges: its predicted frequency grows without bound where the continuous loop settles";
  else if (tustin > band)
    verdict = "is " + format_number(tustin / band) + " times the +-" + format_number(band) + " Hz band the MPC keeps";
  else
    verdict = "is within the +-" + format_number(band) + " Hz band the MPC keeps";
  out += "  (the largest |df| error over the horizon after a -0.02 pu step in each region, u = 0, against the "
         "matrix exponential of the continuous loop; the paper's Tustin discretisation of each F_i at dt " +
         format_number(c.settings.dt_s) + " s " + verdict + "; the " + embedding_name(c.prediction.embedding) +
         " embedding is used)\n";
  if (c.is_distributed()) {
    const DistributedQp& q = c.distributed;
    std::size_t rmin = q.blocks.empty() ? 0 : q.blocks[0].regions.size(), rmax = 0, rsum = 0;
    for (const RegionBlock& b : q.blocks) {
      rmin = std::min(rmin, b.regions.size());
      rmax = std::max(rmax, b.regions.size());
      rsum += b.regions.size();
    }
    std::snprintf(line, sizeof line,
                  "Distributed MPC: %d local QPs (cooperative Jacobi, %d colours: step 1/%d), each "
                  "region's moves reach %zu-%zu regions (mean %.1f; coupling tolerance %.1e); "
                  "%lld response entries; at most %d coordination iterations per instant "
                  "(tolerance %.1e)\n",
                  c.num_regions(), q.num_colours, q.num_colours, rmin, rmax,
                  static_cast<double>(rsum) / std::max<std::size_t>(1, q.blocks.size()),
                  c.settings.coordination.coupling_tolerance, q.num_response_entries(),
                  c.settings.coordination.max_iterations, c.settings.coordination.tolerance);
    out += line;
  } else {
    std::snprintf(line, sizeof line,
                  "QP: %d variables (%d moves, %d slacks), %d constraints, %d parameters\n",
                  c.qp.num_variables(), c.qp.num_moves, c.qp.num_slacks, c.qp.num_constraints(),
                  c.qp.num_parameters());
    out += line;
  }
  if (d.has_terminal) {
    const TerminalDesign& t = d.terminal;
    std::snprintf(line, sizeof line,
                  "Terminal (lqr): DARE on %d of %d augmented states [xi; u_-1] (%d equilibria "
                  "the stage cost does not see removed: tie-line loop, setpoint redistributions), "
                  "relative residual %.2e, LQR spectral radius %.6f per step\n",
                  static_cast<int>(t.P.rows()), t.num_augmented, static_cast<int>(t.V2.cols()),
                  t.dare_relative_residual, t.spectral_radius);
    out += line;
    std::snprintf(line, sizeof line,
                  "  terminal set: ellipsoid e'Pe <= alpha = %.3e (slew %.3e, headroom %.3e), "
                  "headroom margin %.2e pu; %d rows (box |T e| <= %.3e, %d on mu_inf)\n",
                  t.alpha, t.alpha_slew, t.alpha_headroom, t.beta.maxCoeff(),
                  t.num_terminal_rows, t.box_bound, c.num_regions());
    out += line;
  }
  out += "Test solve (" + d.test_parameter_description + "):\n";
  if (!d.skipped_reference.empty()) out += "  " + d.skipped_reference + "\n";
  for (const auto& t : d.test_solves) {
    std::snprintf(line, sizeof line,
                  "  %-22s %-8s %4d iterations  objective %.10g  primal %.1e  dual %.1e "
                  "(%.1e of the QP's scale; tolerance %.0e)  %.3f ms\n",
                  t.backend.c_str(), qp::to_string(t.result.status).c_str(), t.result.iterations,
                  t.result.objective, t.result.primal_residual, t.result.dual_residual,
                  t.result.dual_residual_relative, qp::kDualResidualTolerance,
                  1e3 * t.result.solve_time_s);
    out += line;
  }
  return out;
}

}  // namespace ffr::mpc
