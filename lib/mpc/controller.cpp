#include "mpc/controller.hpp"

#include <cstdio>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"

namespace ffr::mpc {
namespace {

using io::Json;
using io::JsonView;
using io::Range;

const char* embedding_name(PrimaryEmbedding e) {
  return e == PrimaryEmbedding::kTustin ? "tustin" : "exact";
}

}  // namespace

void check_same_grid(const ReducedArtifact& r, const PrimaryArtifact& p) {
  if (r.grid_hash != p.grid_hash) {
    throw InputError(p.file + ": /source/grid_hash_fnv1a64: got \"" + p.grid_hash +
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

void check_artifacts_agree(const ReducedArtifact& r, const PrimaryArtifact& p) {
  check_grid_not_stale(r, "ffr reduce-model " + r.grid_file + " -o " + r.file +
                              " with the settings it was made with");
  check_grid_not_stale(p, "ffr design-primary " + p.grid_file + " -o " + p.file +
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

// The QP's row kinds as runs {kind, first, count} (1200 strings would dominate the file).
Json row_kind_runs(const std::vector<std::string>& kinds) {
  Json runs = Json::array();
  for (std::size_t i = 0; i < kinds.size();) {
    std::size_t j = i;
    while (j < kinds.size() && kinds[j] == kinds[i]) ++j;
    runs.push_back({{"kind", kinds[i]}, {"first", i}, {"count", j - i}});
    i = j;
  }
  return runs;
}

Json complex_list(const Eigen::VectorXcd& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back({v(i).real(), v(i).imag()});
  return out;
}

Json qp_result_json(const TestSolve& t) {
  const qp::QpResult& r = t.result;
  return Json{{"backend", t.backend},
              {"status", qp::to_string(r.status)},
              {"iterations", r.iterations},
              {"objective", r.objective},
              {"primal_residual", r.primal_residual},
              {"dual_residual", r.dual_residual},
              {"active_constraints", r.active.rows.size()}};  // no time: the file is reproducible
}

std::vector<std::string> names_of(const JsonView& v, std::size_t size) {
  if (!v.json().is_array() || (size != 0 && v.size() != size))
    v.fail("an array of " + (size ? std::to_string(size) : std::string("N")) + " names");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(v.element(i).as_string("a name"));
  return out;
}

}  // namespace

ControllerDesign design_controller(const ReducedArtifact& red, const PrimaryArtifact& prim_in,
                                   const MpcConfig& cfg, bool reference_solve) {
  check_artifacts_agree(red, prim_in);
  const MpcSettings& s = cfg.mpc;
  s.Validate();
  const Eigen::Index N = red.num_regions();
  // Without primary in the prediction, F_i = 0 (θ = 0): the MPC acts alone.
  PrimaryArtifact prim_used = prim_in;
  if (!s.primary_in_prediction)
    for (auto& t : prim_used.theta) t = primary::PrimaryParameters{};
  const PrimaryArtifact& prim = prim_used;
  {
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
  c.reduced = {red.file, red.hash};
  c.primary = {prim.file, prim.hash};
  c.settings_file = {cfg.file, cfg.hash};
  c.f0_hz = red.f0_hz;
  c.region_names = red.region_names;
  c.tie_names.assign(red.output_names.begin() + N, red.output_names.end());
  c.ibr_share = red.ibr_share;
  c.settings = s;
  c.qp_settings = cfg.qp;
  c.converter = prim.converter;
  c.theta = prim.theta;

  // Observer.
  observer::ObserverModel om{red.A,           red.B_disturbance,  red.B_ibr,       red.C,
                             red.state_names, red.output_names, red.region_names};
  d.observer = observer::design_kalman_bucy(om, cfg.observer);
  c.observer_A = d.observer.A;
  c.observer_B_ibr = d.observer.B_ibr;
  c.observer_C = d.observer.C;
  c.observer_gain = d.observer.gain;
  c.observer_error_eigenvalues = d.observer.error_eigenvalues;
  c.observer_state_names = d.observer.state_names;
  c.detectable = d.observer.certificate.detectable;

  // Prediction: both embeddings measured against the continuous loop (0.02 pu steps, the
  // horizon), the configured one kept.
  const int steps = s.horizon_steps;
  const PredictionModel exact = make_prediction_model(red, prim, s.dt_s, PrimaryEmbedding::kExact);
  const PredictionModel tustin =
      make_prediction_model(red, prim, s.dt_s, PrimaryEmbedding::kTustin);
  c.prediction_error_exact_hz = prediction_error_hz(red, prim, exact, -0.02, steps);
  c.prediction_error_tustin_hz = prediction_error_hz(red, prim, tustin, -0.02, steps);
  c.prediction = s.embedding == PrimaryEmbedding::kExact ? exact : tustin;
  c.qp = condense(c.prediction, s, red.ibr_share, red.f0_hz);

  // Test solve: 1 s after a 0.02 pu load step in the first region (continuous loop, matrix
  // exponential), the estimate 90 % of the true step, no setpoint yet.
  const ContinuousLoop cl = continuous_loop(red, prim);
  const Eigen::Index n = cl.A.rows(), nxi = c.prediction.Phi.rows();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + 1, n + 1);
  aug.topLeftCorner(n, n) = cl.A;
  aug.topRightCorner(n, 1) = cl.B_d.col(0) * -0.02;
  const Eigen::VectorXd x1 = aug.exp().topRightCorner(n, 1);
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
                     : "check the weights' scaling in ");
      throw NumericalError("design-controller: the test solve with " + t.backend + " ended " +
                           qp::to_string(t.result.status) + " after " +
                           std::to_string(t.result.iterations) + " iterations (" +
                           t.result.message + "; limit " +
                           std::to_string(cfg.qp.max_iterations) + "); " + cause + cfg.file);
    }
  }
  return d;
}

Json controller_to_json(const ControllerDesign& d) {
  const Controller& c = d.controller;
  const observer::KalmanBucyObserver& o = d.observer;
  Json regions = Json::array();
  for (std::size_t i = 0; i < c.region_names.size(); ++i)
    regions.push_back({{"name", c.region_names[i]}, {"ibr_share", c.ibr_share[i]}});
  Json modes = Json::array();
  for (const auto& m : o.certificate.modes) {
    modes.push_back({{"eigenvalue", {m.eigenvalue.real(), m.eigenvalue.imag()}},
                     {"sigma_min_relative", m.sigma_min_relative},
                     {"detectable", m.detectable}});
  }
  Json theta = Json::array();
  for (std::size_t i = 0; i < c.theta.size(); ++i) {
    const auto& t = c.theta[i];
    theta.push_back({{"name", c.region_names[i]},
                     {"h_c", t.h_c},
                     {"d_c", t.d_c},
                     {"kbar_d", t.kbar_d},
                     {"gamma", t.gamma}});
  }
  const PredictionModel& pm = c.prediction;
  const CondensedQp& q = c.qp;
  Json tests = Json::array();
  for (const auto& t : d.test_solves) tests.push_back(qp_result_json(t));
  return Json{
      {"schema", "ffr.controller/1"},
      {"source",
       {{"grid_name", c.grid_name},
        {"grid_hash_fnv1a64", c.grid_hash},
        {"reduced", {{"file", c.reduced.file}, {"hash_fnv1a64", c.reduced.hash}}},
        {"primary", {{"file", c.primary.file}, {"hash_fnv1a64", c.primary.hash}}},
        {"mpc_settings", {{"file", c.settings_file.file}, {"hash_fnv1a64", c.settings_file.hash}}}}},
      {"f0_hz", c.f0_hz},
      {"regions", regions},
      {"tie_names", c.tie_names},
      {"settings", mpc_config_to_json(MpcConfig{c.settings, {}, c.qp_settings, "", ""}, c.region_names)},
      {"observer",
       {{"kind", "continuous-time Kalman-Bucy filter; gain M = Sigma C^T R^-1"},
        {"state_names", o.state_names},
        {"input", "total IBR injection mu = u_prim + u_mpc (pu of IBR rating)"},
        {"outputs", "frequency deviations (pu) then tie-line flows (pu of the system base)"},
        {"A", io::matrix_to_json(o.A)},
        {"B_ibr", io::matrix_to_json(o.B_ibr)},
        {"C", io::matrix_to_json(o.C)},
        {"Q", io::matrix_to_json(o.Q)},
        {"R", io::matrix_to_json(o.R)},
        {"Sigma", io::matrix_to_json(o.Sigma)},
        {"gain", io::matrix_to_json(o.gain)},
        {"error_eigenvalues", complex_list(o.error_eigenvalues)},
        {"riccati_relative_residual", o.riccati_relative_residual},
        {"detectable", o.certificate.detectable},
        {"certificate",
         {{"message", o.certificate.message},
          {"hautus_modes", modes},
          {"rosenbrock_rank_at_zero", o.certificate.rosenbrock_rank_at_zero},
          {"rosenbrock_full_rank", o.certificate.rosenbrock_full_rank}}}}},
      {"primary",
       {{"converter",
         {{"t_d_s", c.converter.t_d_s},
          {"t_c_s", c.converter.t_c_s},
          {"r_d_pu", c.converter.r_d_pu}}},
        {"regions", theta}}},
      {"prediction",
       {{"embedding", embedding_name(pm.embedding)},
        {"dt_s", pm.dt_s},
        {"num_reduced_states", pm.num_reduced_states},
        {"state_layout",
         pm.embedding == PrimaryEmbedding::kExact
             ? "[reduced states; per region the continuous primary states (z_d, z_c)]"
             : "[reduced states; per region the two Tustin filter states]"},
        {"Phi", io::matrix_to_json(pm.Phi)},
        {"Gamma_u", io::matrix_to_json(pm.Gamma_u)},
        {"Gamma_d", io::matrix_to_json(pm.Gamma_d)},
        {"C_f", io::matrix_to_json(pm.C_f)},
        {"C_t", io::matrix_to_json(pm.C_t)},
        {"C_nu", io::matrix_to_json(pm.C_nu)},
        {"prediction_error_hz",
         {{"exact", c.prediction_error_exact_hz},
          {"tustin", c.prediction_error_tustin_hz},
          {"test", "largest |f_pred - f_continuous| over the horizon, -0.02 pu step in each "
                   "region in turn, u = 0, from rest"}}}}},
      {"qp",
       {{"num_variables", q.num_variables()},
        {"num_constraints", q.num_constraints()},
        {"num_parameters", q.num_parameters()},
        {"num_moves", q.num_moves},
        {"num_slacks", q.num_slacks},
        {"variables", "[du_0 .. du_{Omega-1} (region order); eps_f (N); eps_r (N); eps_t (L); "
                      "eps_u (N)]"},
        {"parameters", "[xi_0; dP_hat (N); u_{-1} (N)]"},
        {"form", "min 1/2 v'Hv + (G p + c)'v  s.t.  lower - E p <= A v <= upper - E p"},
        {"row_kinds", row_kind_runs(q.row_kind)},
        {"H", io::matrix_to_packed_json(q.H)},
        {"G", io::matrix_to_packed_json(q.G)},
        {"c", io::matrix_to_packed_json(q.c)},
        {"A", io::matrix_to_packed_json(q.A)},
        {"E", io::matrix_to_packed_json(q.E)},
        {"lower", io::matrix_to_packed_json(q.lower)},
        {"upper", io::matrix_to_packed_json(q.upper)}}},
      {"test_solves",
       {{"parameter", d.test_parameter_description}, {"results", tests}}}};
}

Controller load_controller(const std::string& path) {
  Controller c;
  const Json doc = io::parse_json_file(path, c.hash);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.controller/1\"";
  if (root.string("schema", schema) != "ffr.controller/1") root.at("schema", schema).fail(schema);
  c.file = path;
  const JsonView src = root.at("source", "an object");
  c.grid_name = src.name("grid_name");
  c.grid_hash = src.string("grid_hash_fnv1a64", "a string");
  auto input = [&](const char* key) {
    const JsonView v = src.at(key, "an object");
    return InputRecord{v.string("file", "a file name"), v.string("hash_fnv1a64", "a hash")};
  };
  c.reduced = input("reduced");
  c.primary = input("primary");
  c.settings_file = input("mpc_settings");
  c.f0_hz = root.number("f0_hz", Range::open_closed(0.0, 1000.0), "Hz");
  const JsonView regions = root.at("regions", "an array");
  regions.expect_array(1, "a non-empty array of regions");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    c.region_names.push_back(regions.element(i).name("name"));
    c.ibr_share.push_back(regions.element(i).number("ibr_share", Range::closed(0.0, 1.0), ""));
  }
  const Eigen::Index N = static_cast<Eigen::Index>(c.region_names.size());
  c.tie_names = names_of(root.at("tie_names", "an array of names"), 0);
  const Eigen::Index L = static_cast<Eigen::Index>(c.tie_names.size());

  // Settings: the resolved values, read back through the same loader rules.
  const JsonView st = root.at("settings", "an object");
  MpcSettings& s = c.settings;
  s.dt_s = st.number("dt_s", Range::open_closed(0.0, 60.0), "s");
  s.horizon_steps = static_cast<int>(st.integer_or("horizon_steps", -1, 2, 1000));
  if (s.horizon_steps < 0) st.at("horizon_steps", "an integer").fail("an integer in [2, 1000]");
  s.applied_steps = static_cast<int>(st.integer_or("applied_steps", -1, 1, s.horizon_steps - 1));
  if (s.applied_steps < 0) st.at("applied_steps", "an integer").fail("an integer >= 1");
  s.q_diag.assign(static_cast<std::size_t>(N), 0.0);
  s.r_diag.assign(static_cast<std::size_t>(N), 0.0);
  const JsonView qv = st.at("q", "an object"), rv = st.at("r", "an object");
  for (Eigen::Index i = 0; i < N; ++i) {
    s.q_diag[static_cast<std::size_t>(i)] =
        qv.number(c.region_names[static_cast<std::size_t>(i)], Range::nonnegative(), "");
    s.r_diag[static_cast<std::size_t>(i)] =
        rv.number(c.region_names[static_cast<std::size_t>(i)], Range::positive(), "");
  }
  const JsonView sw = st.at("slack_weights", "an object");
  s.eta_frequency = sw.number("frequency", Range::positive(), "");
  s.eta_rocof = sw.number("rocof", Range::positive(), "");
  s.eta_tie = sw.number("tie", Range::positive(), "");
  s.eta_scheduled = sw.number("scheduled", Range::positive(), "");
  s.slack_quadratic_weight = st.number("slack_quadratic_weight", Range::positive(), "");
  s.frequency_band_hz = st.number("frequency_band_hz", Range::positive(), "Hz");
  s.rocof_limit_hz_per_s = st.number("rocof_limit_hz_per_s", Range::positive(), "Hz/s");
  s.rocof_window_steps = static_cast<int>(st.integer_or("rocof_window_steps", 3, 1, 1000));
  s.tie_limit_pu = st.number("tie_limit_pu", Range::positive(), "pu");
  s.slew_pu_per_step = st.number("slew_pu_per_step", Range::positive(), "pu per step");
  s.p_star = st.number("p_star", Range::closed(0.0, 1.0), "pu");
  s.scheduled_band_pu = st.number("scheduled_band_pu", Range::positive(), "pu");
  s.embedding = st.choice_or("primary_embedding", "exact", {"exact", "tustin"}) == "tustin"
                    ? PrimaryEmbedding::kTustin
                    : PrimaryEmbedding::kExact;
  s.primary_in_prediction = st.boolean_or("primary_in_prediction", true);
  const JsonView qps = st.at("qp", "an object");
  c.qp_settings.max_iterations = static_cast<int>(qps.integer_or("max_iterations", 1000, 1, 1000000));
  c.qp_settings.feasibility_tolerance =
      qps.number("feasibility_tolerance", Range::open(0.0, 1e-2), "");

  // Observer.
  const JsonView ob = root.at("observer", "an object");
  c.observer_A = io::matrix_from_json(ob.at("A", "a square matrix"));
  const Eigen::Index nz = c.observer_A.rows();
  if (c.observer_A.cols() != nz) ob.at("A", "").fail("a square matrix");
  c.observer_B_ibr = io::matrix_from_json(ob.at("B_ibr", "a matrix"), nz, N);
  c.observer_C = io::matrix_from_json(ob.at("C", "a matrix"), N + L, nz);
  c.observer_gain = io::matrix_from_json(ob.at("gain", "a matrix"), nz, N + L);
  c.observer_state_names = names_of(ob.at("state_names", "names"), static_cast<std::size_t>(nz));
  const JsonView det = ob.at("detectable", "true");
  if (!det.json().is_boolean() || !det.json().get<bool>())
    det.fail("true (a controller is only written for a detectable pair)");
  c.detectable = true;
  const JsonView eig = ob.at("error_eigenvalues", "an array");
  if (!eig.json().is_array() || static_cast<Eigen::Index>(eig.size()) != nz)
    eig.fail("an array of " + std::to_string(nz) + " [re, im] pairs");
  c.observer_error_eigenvalues.resize(nz);
  for (std::size_t i = 0; i < eig.size(); ++i) {
    const Eigen::VectorXd v = io::vector_from_json(eig.element(i), 2);
    c.observer_error_eigenvalues(static_cast<Eigen::Index>(i)) = {v(0), v(1)};
    if (!(v(0) < 0.0)) eig.element(i).fail("an eigenvalue with a negative real part");
  }

  // Primary filters.
  const JsonView pr = root.at("primary", "an object");
  c.converter = read_converter(pr.at("converter", "an object"));
  const JsonView th = pr.at("regions", "an array");
  if (!th.json().is_array() || static_cast<Eigen::Index>(th.size()) != N)
    th.fail("an array of " + std::to_string(N) + " regions");
  for (std::size_t i = 0; i < th.size(); ++i) {
    const JsonView r = th.element(i);
    if (r.name("name") != c.region_names[i])
      r.at("name", "").fail("\"" + c.region_names[i] + "\" (the regions' order)");
    c.theta.push_back(read_theta(r));
  }

  // Prediction.
  const JsonView pv = root.at("prediction", "an object");
  PredictionModel& pm = c.prediction;
  pm.embedding = pv.choice_or("embedding", "exact", {"exact", "tustin"}) == "tustin"
                     ? PrimaryEmbedding::kTustin
                     : PrimaryEmbedding::kExact;
  if (pm.embedding != s.embedding)
    pv.at("embedding", "").fail("the embedding named in /settings/primary_embedding");
  pm.dt_s = pv.number("dt_s", Range::open_closed(0.0, 60.0), "s");
  if (pm.dt_s != s.dt_s) pv.at("dt_s", "").fail("/settings/dt_s");
  pm.num_reduced_states =
      static_cast<int>(pv.integer_or("num_reduced_states", -1, 1, nz - N));
  if (pm.num_reduced_states != nz - N)
    pv.at("num_reduced_states", "").fail(std::to_string(nz - N) + " (the observer's x-hat)");
  pm.Phi = io::matrix_from_json(pv.at("Phi", "a square matrix"));
  const Eigen::Index nxi = pm.Phi.rows();
  if (pm.Phi.cols() != nxi || nxi != pm.num_reduced_states + 2 * N)
    pv.at("Phi", "").fail("a square matrix of the reduced states plus 2 per region");
  pm.Gamma_u = io::matrix_from_json(pv.at("Gamma_u", "a matrix"), nxi, N);
  pm.Gamma_d = io::matrix_from_json(pv.at("Gamma_d", "a matrix"), nxi, N);
  pm.C_f = io::matrix_from_json(pv.at("C_f", "a matrix"), N, nxi);
  pm.C_t = io::matrix_from_json(pv.at("C_t", "a matrix"), L, nxi);
  pm.C_nu = io::matrix_from_json(pv.at("C_nu", "a matrix"), N, nxi);
  const JsonView pe = pv.at("prediction_error_hz", "an object");
  c.prediction_error_exact_hz = pe.number("exact", Range::nonnegative(), "Hz");
  c.prediction_error_tustin_hz = pe.number("tustin", Range::nonnegative(), "Hz");

  // QP.
  const JsonView qj = root.at("qp", "an object");
  CondensedQp& q = c.qp;
  const Eigen::Index nv = qj.integer_or("num_variables", -1, 1, 100000000);
  const Eigen::Index m = qj.integer_or("num_constraints", -1, 0, 100000000);
  const Eigen::Index np = qj.integer_or("num_parameters", -1, 1, 100000000);
  if (np != nxi + 2 * N) qj.at("num_parameters", "").fail(std::to_string(nxi + 2 * N));
  q.num_moves = static_cast<int>(qj.integer_or("num_moves", -1, 1, 100000000));
  q.num_slacks = static_cast<int>(qj.integer_or("num_slacks", -1, 0, 100000000));
  if (q.num_moves != N * s.horizon_steps)
    qj.at("num_moves", "").fail(std::to_string(N * s.horizon_steps) + " (regions x horizon)");
  if (q.num_moves + q.num_slacks != nv)
    qj.at("num_slacks", "").fail(std::to_string(nv - q.num_moves) + " (variables - moves)");
  q.H = io::matrix_from_json(qj.at("H", "a matrix"), nv, nv);
  q.G = io::matrix_from_json(qj.at("G", "a matrix"), nv, np);
  q.c = io::matrix_from_json(qj.at("c", "a matrix"), nv, 1);
  q.A = io::matrix_from_json(qj.at("A", "a matrix"), m, nv);
  q.E = io::matrix_from_json(qj.at("E", "a matrix"), m, np);
  q.lower = io::matrix_from_json(qj.at("lower", "a matrix"), m, 1, true);
  q.upper = io::matrix_from_json(qj.at("upper", "a matrix"), m, 1, true);
  for (Eigen::Index i = 0; i < m; ++i) {
    if (q.lower(i) > q.upper(i))
      qj.at("lower", "").fail_message("row " + std::to_string(i) + " has lower > upper");
  }
  const JsonView runs = qj.at("row_kinds", "an array");
  runs.expect_array(0, "an array of {kind, first, count}");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const JsonView r = runs.element(i);
    const std::string kind = r.string("kind", "a constraint kind");
    const long long count = r.integer_or("count", 0, 1, m);
    for (long long k = 0; k < count; ++k) q.row_kind.push_back(kind);
  }
  if (static_cast<Eigen::Index>(q.row_kind.size()) != m)
    runs.fail_message("covers " + std::to_string(q.row_kind.size()) + " rows; expected " +
                      std::to_string(m));
  // H and A are identified by the file they came from (hashing them again costs as much).
  q.structure_id = std::stoull(c.hash, nullptr, 16) | 1ULL;
  return c;
}

std::string format_controller_report(const ControllerDesign& d) {
  const Controller& c = d.controller;
  const observer::KalmanBucyObserver& o = d.observer;
  std::string out;
  char line[512];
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
  out += "  error eigenvalues (1/s):";
  for (Eigen::Index i = 0; i < o.error_eigenvalues.size(); ++i) {
    const auto e = o.error_eigenvalues(i);
    if (e.imag() < 0) continue;
    if (e.imag() > 0)
      std::snprintf(line, sizeof line, " %.4g±%.4gj", e.real(), e.imag());
    else
      std::snprintf(line, sizeof line, " %.4g", e.real());
    out += line;
  }
  out += "\n";
  std::snprintf(line, sizeof line,
                "Prediction (dt %.3g s, horizon %d, %d applied): %s embedding, %d states; "
                "prediction error vs the continuous loop: exact %.2e Hz, Tustin %.2e Hz\n",
                c.settings.dt_s, c.settings.horizon_steps, c.settings.applied_steps,
                embedding_name(c.prediction.embedding), static_cast<int>(c.prediction.Phi.rows()),
                c.prediction_error_exact_hz, c.prediction_error_tustin_hz);
  out += line;
  std::snprintf(line, sizeof line,
                "QP: %d variables (%d moves, %d slacks), %d constraints, %d parameters\n",
                c.qp.num_variables(), c.qp.num_moves, c.qp.num_slacks, c.qp.num_constraints(),
                c.qp.num_parameters());
  out += line;
  out += "Test solve (" + d.test_parameter_description + "):\n";
  if (!d.skipped_reference.empty()) out += "  " + d.skipped_reference + "\n";
  for (const auto& t : d.test_solves) {
    std::snprintf(line, sizeof line,
                  "  %-22s %-8s %4d iterations  objective %.10g  primal %.1e  dual %.1e  "
                  "%.3f ms\n",
                  t.backend.c_str(), qp::to_string(t.result.status).c_str(), t.result.iterations,
                  t.result.objective, t.result.primal_residual, t.result.dual_residual,
                  1e3 * t.result.solve_time_s);
    out += line;
  }
  return out;
}

}  // namespace ffr::mpc
