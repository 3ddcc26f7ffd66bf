// The distributed MPC against the centralised one (docs/controller.md, "Distributed MPC"):
// at every SCADA instant of scenarios 4 and 7, on KSA and on an 8-region ring, the cooperative
// scheme iterated to convergence reaches the centralised QP's objective and applies its moves;
// at any iteration count its iterates meet the hard rows and the objective never rises; the
// closed loop with 1 and 3 iterations stays feasible and stable.
//
// tests/data/ring8.json was written by `ffr make-grid --regions 8 --topology ring --seed 1`.
#include <catch2/catch.hpp>
#include <unistd.h>
#include <cmath>
#include <filesystem>

#include "closedloop/closed_loop.hpp"
#include "io/json_reader.hpp"
#include "model/model_builder.hpp"
#include "mpc/condense.hpp"
#include "mpc/controller_design.hpp"
#include "mpc/distributed_qp.hpp"
#include "primary/primary_artifact.hpp"
#include "primary/primary_design.hpp"
#include "qp/qp.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"
#include "sim/scenario.hpp"
#include "test_support.hpp"

using namespace ffr;

namespace {

// The agreement criteria: the objective to 1e-6 relative, the moves to 1e-5 pu.
constexpr double kObjectiveRelative = 1e-6;
constexpr double kMovesPu = 1e-5;
// Iterated to convergence: the cap is far above what the cases take (tens to a few hundred);
// the tolerance stops the iterations when J falls by less than 1e-12 of itself in one
// iteration or sets no new best by that much in 20 (the local QPs' noise floor, eta × their
// feasibility tolerance, is far above J's round-off: docs/controller.md).
constexpr int kConverged = 20000;
constexpr double kConvergedTolerance = 1e-12;
// Superposition of step responses against simulation: round-off of Ω-term sums (1e-9 relative
// leaves room for the 1e-9 coupling tolerance's dropped responses on the ring).
constexpr double kSuperposition = 1e-9;
// Hard rows met to 10 x the QP's 1e-9 feasibility tolerance (pu of IBR rating).
constexpr double kHeadroomPu = 1e-8;

struct Plant {
  std::string grid_file;
  model::Grid grid;
  model::Model model;
  reduce::ReducedArtifact reduced;
  primary::PrimaryArtifact primary;
};

Plant make_plant(const std::string& grid_file) {
  Plant p;
  p.grid_file = grid_file;
  p.grid = model::load_grid(test::source_path(grid_file));
  p.model = model::build_model(p.grid);
  p.reduced = reduce::to_artifact(reduce::reduce_model(p.grid, {}));
  primary::DesignSettings s;
  s.starts = 2;
  p.primary = primary::to_artifact(primary::design_primary(p.grid, s));
  return p;
}

const Plant& ksa_plant() {
  static const Plant p = make_plant("configs/ksa-2030.json");
  return p;
}
const Plant& ring_plant() {
  static const Plant p = make_plant("tests/data/ring8.json");
  return p;
}

mpc::Controller design(const Plant& p, const std::string& mpc_file, bool distributed,
                       int max_iterations = kConverged, double tolerance = kConvergedTolerance) {
  mpc::MpcConfig cfg = mpc::load_mpc_config(test::source_path(mpc_file), p.reduced.region_names);
  if (distributed) {
    cfg.mpc.architecture = mpc::Architecture::kDistributed;
    cfg.mpc.coordination.max_iterations = max_iterations;
    cfg.mpc.coordination.tolerance = tolerance;
  }
  return mpc::design_controller(p.reduced, p.primary, cfg, false).controller;
}

// This process's scratch folder (the scenario loader wants the artifacts it names to exist),
// removed at exit.
struct DistributedScratch {
  std::string path;
  DistributedScratch() {
    path = (std::filesystem::temp_directory_path() /
            ("ffr-distributed-test-" + std::to_string(::getpid()))).string();
    std::filesystem::create_directories(path);
  }
  ~DistributedScratch() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};
const std::string& scratch() {
  static const DistributedScratch s;
  return s.path;
}

// A committed scenario (its events, first instant and event handling) on `p`'s grid, with the
// regions renamed by `regions` (KSA name -> this grid's), the artifacts in memory (and written
// to the scratch folder for the scenario's file names).
closedloop::RunInputs scenario(const Plant& p, const std::string& file,
                               const std::vector<std::pair<std::string, std::string>>& regions,
                               const mpc::Controller& controller) {
  const std::string path = test::source_path(file);
  io::Json doc = io::parse_json_file(path);
  for (auto& e : doc["events"])
    for (const auto& [from, to] : regions)
      if (e["region"] == from) e["region"] = to;
  if (!regions.empty() && doc["control"].contains("initial_disturbance_pu")) {
    io::Json renamed = io::Json::object();
    for (const auto& [from, to] : regions)
      if (doc["control"]["initial_disturbance_pu"].contains(from))
        renamed[to] = doc["control"]["initial_disturbance_pu"][from];
    doc["control"]["initial_disturbance_pu"] = renamed;
  }
  doc["grid"] = test::source_path(p.grid_file);
  primary::PrimaryArtifact prim = p.primary;
  mpc::Controller ctl = controller;
  test::write_artifact(scratch() + "/primary.json", primary::to_json(prim), prim);
  test::write_artifact(scratch() + "/controller.json", mpc::to_json(ctl), ctl);
  doc["control"]["primary"] = prim.file;
  doc["control"]["controller"] = ctl.file;
  closedloop::RunInputs in;
  in.scenario = sim::load_scenario_document(doc, path);
  sim::resolve_events(in.scenario, p.reduced.region_names);
  in.model = p.model;
  in.primary = p.primary;
  in.controller = controller;
  return in;
}

// The centralised QP's objective ½vᵀHv + (Gp + c)ᵀv for moves D (N x Ω) at p, with the smallest
// slacks they need: the prediction model SIMULATED step by step (ξ_{k+1} = Φ ξ_k + Γ_u u_k +
// Γ_d ΔP̂), independently of the distributed code's superposition of step responses. Also the
// largest headroom violation (pu) and the soft rows' largest excess over their bounds,
// relative to the bound (< 0: every soft row inside its band).
double simulated_objective(const mpc::Controller& k, const Eigen::VectorXd& p,
                           const Eigen::MatrixXd& D, double* headroom = nullptr,
                           double* soft_excess = nullptr) {
  const mpc::PredictionModel& pm = k.prediction;
  const mpc::MpcSettings& s = k.settings;
  const Eigen::Index N = pm.Gamma_u.cols(), L = pm.C_t.rows(), nxi = pm.Phi.rows();
  const int Om = s.horizon_steps, nr = s.rocof_window_steps;
  auto simulate = [&](const Eigen::MatrixXd& moves, Eigen::MatrixXd& F, Eigen::MatrixXd& T,
                      Eigen::MatrixXd& M) {
    Eigen::VectorXd xi = p.head(nxi), u = p.tail(N);
    F.resize(N, Om + 1);
    T.resize(L, Om + 1);
    M.resize(N, Om);
    for (int j = 0; j <= Om; ++j) {
      F.col(j) = pm.C_f * xi;
      T.col(j) = pm.C_t * xi;
      if (j == Om) break;
      u += moves.col(j);
      M.col(j) = u + pm.C_nu * xi;
      xi = (pm.Phi * xi + pm.Gamma_u * u + pm.Gamma_d * p.segment(nxi, N)).eval();
    }
  };
  Eigen::MatrixXd F, T, M, F0, T0, M0;
  simulate(D, F, T, M);
  simulate(Eigen::MatrixXd::Zero(N, Om), F0, T0, M0);
  const double f0 = k.f0_hz, rs = f0 / (nr * s.dt_s);
  double J = 0.0, eps2 = 0.0, excess = -qp::kInf;
  auto slack = [&](double worst, double bound, double eta) {
    const double e = std::max(0.0, worst - bound);
    J += eta * e;
    eps2 += e * e;
    excess = std::max(excess, (worst - bound) / bound);
  };
  for (Eigen::Index i = 0; i < N; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    J += s.q_diag[ii] * (F.row(i).tail(Om).squaredNorm() - F0.row(i).tail(Om).squaredNorm());
    J += s.r_diag[ii] * D.row(i).squaredNorm();
    double wf = 0.0, wr = 0.0;
    for (int j = 1; j <= Om; ++j) wf = std::max(wf, std::abs(f0 * F(i, j)));
    for (int j = 0; j + nr <= Om; ++j) wr = std::max(wr, std::abs(rs * (F(i, j + nr) - F(i, j))));
    slack(wf, s.frequency_band_hz, s.eta_frequency);
    slack(wr, s.rocof_limit_hz_per_s, s.eta_rocof);
    slack(M.row(i).cwiseAbs().maxCoeff(), s.scheduled_band_pu / k.ibr_share[ii], s.eta_scheduled);
  }
  for (Eigen::Index l = 0; l < L; ++l)
    slack(T.row(l).tail(Om).cwiseAbs().maxCoeff(), s.tie_limit_pu, s.eta_tie);
  if (headroom)
    *headroom = std::max((-s.p_star - M.array()).maxCoeff(), (M.array() - (1.0 - s.p_star)).maxCoeff());
  if (soft_excess) *soft_excess = excess;
  return J + s.slack_quadratic_weight * eps2;
}

// Where soft rows that several regions' moves reach bind (coupled constraints: their slacks
// are shared by the local QPs), the iterations alone can stop at a point no single
// neighbourhood improves; the coordinator's polish (coordination.polish) then solves the
// whole problem's KKT system on the answer's active set (docs/controller.md). Counted: the
// instants where the iterations' own answer (the polish off) is more than kMovesPu from the
// centralised optimum, and where a polish was kept.
struct Agreement {
  int unpolished_off = 0, polished = 0;
  int not_tried = 0;  // instants whose iterations stopped early with no coupled row binding
};

// The centralised run, then at each of its SCADA instants the distributed scheme from the same
// parameter, iterated to convergence.
void check_agreement(const Plant& p, const std::string& mpc_file, const std::string& scen,
                     const std::vector<std::pair<std::string, std::string>>& regions,
                     Agreement* agreement = nullptr) {
  const mpc::Controller central = design(p, mpc_file, false);
  const mpc::Controller dist = design(p, mpc_file, true);
  const closedloop::RunResult run = closedloop::run(scenario(p, scen, regions, central));
  REQUIRE(run.solves.size() >= 10);
  REQUIRE(run.failed_solves == 0);
  const int N = central.num_regions(), Om = central.settings.horizon_steps;
  mpc::DistributedSolver solver(dist.distributed, dist.prediction, dist.settings, dist.ibr_share,
                                dist.f0_hz, dist.qp_settings, 1);
  mpc::MpcSettings no_polish = dist.settings;
  no_polish.coordination.polish = false;
  mpc::DistributedSolver iterations_only(dist.distributed, dist.prediction, no_polish, dist.ibr_share,
                                         dist.f0_hz, dist.qp_settings, 1);
  Agreement counts;
  // The fixed point is the iterations' own property: checked with the polish off.
  mpc::DistributedSolver from_optimum(dist.distributed, dist.prediction, no_polish,
                                      dist.ibr_share, dist.f0_hz, dist.qp_settings, 1);
  double worst_obj = 0.0, worst_moves = 0.0, worst_fixed = 0.0;
  int most_iterations = 0, checked_moves = 0;
  for (const closedloop::SolveRecord& rec : run.solves) {
    CAPTURE(rec.t_s);
    const mpc::DistributedResult r = solver.solve(rec.parameter, central.settings.applied_steps);
    REQUIRE(r.status == qp::QpStatus::kSolved);
    REQUIRE(r.coordination_iterations < kConverged);
    // The centralised moves, from its plan of absolute setpoints.
    Eigen::MatrixXd moves(N, Om);
    moves.col(0) = rec.plan.col(0) - rec.parameter.tail(N);
    for (int j = 1; j < Om; ++j) moves.col(j) = rec.plan.col(j) - rec.plan.col(j - 1);
    // Both evaluated the same way (simulated, the slacks exact): the QPs' own objectives carry
    // their slacks' solver tolerance (1e-9 of rows whose slack costs 1e6 per unit).
    double headroom = 0.0;
    const double j_central = simulated_objective(central, rec.parameter, moves);
    const double j_dist = simulated_objective(central, rec.parameter, r.moves, &headroom);
    // Agreement to 1e-6 relative, above a floor: a local QP meets its rows only to
    // feasibility_tolerance, and one frequency row off by that much moves its slack's cost by
    // eta_frequency × tolerance (1e-3 here), which is what an objective near zero resolves.
    const double floor = central.settings.eta_frequency * central.qp_settings.feasibility_tolerance;
    const double obj = std::max(0.0, std::abs(j_dist - j_central) - floor) / std::max(1.0, std::abs(j_central));
    const double mv = (r.moves - moves).cwiseAbs().maxCoeff();
    CHECK(obj <= kObjectiveRelative);
    CAPTURE(r.coordination_iterations, r.polish_tried, r.polished, r.polish_rounds, r.polish_note);
    CHECK(mv <= kMovesPu);
    worst_moves = std::max(worst_moves, mv);
    ++checked_moves;
    counts.polished += r.polished ? 1 : 0;
    counts.not_tried += r.polish_tried ? 0 : 1;
    const mpc::DistributedResult r0 = iterations_only.solve(rec.parameter, central.settings.applied_steps);
    REQUIRE(r0.status == qp::QpStatus::kSolved);
    if ((r0.moves - moves).cwiseAbs().maxCoeff() > kMovesPu) ++counts.unpolished_off;
    // The centralised optimum is a fixed point: started there, the scheme stays there.
    from_optimum.reset();
    const mpc::DistributedResult fixed = from_optimum.solve(rec.parameter, 0, 0, &moves);
    REQUIRE(fixed.status == qp::QpStatus::kSolved);
    const double fx = (fixed.moves - moves).cwiseAbs().maxCoeff();
    CHECK(fx <= kMovesPu);
    worst_fixed = std::max(worst_fixed, fx);
    // The hard rows: met to the QP's feasibility tolerance (scaled as the solver scales it),
    // the slew limits too (the longer coordination steps may not break them).
    CHECK(headroom <= kHeadroomPu);
    CHECK(r.moves.cwiseAbs().maxCoeff() <= central.settings.slew_pu_per_step + kHeadroomPu);
    // The distributed objective (superposed step responses) is the simulated one.
    CHECK(std::abs(r.objective - j_dist) <= kSuperposition * std::max(1.0, std::abs(j_dist)));
    worst_obj = std::max(worst_obj, obj);
    most_iterations = std::max(most_iterations, r.coordination_iterations);
    // The objective never rises along the iterations by more than the local QPs' noise floor
    // (the convex-combination argument, with rows met to the feasibility tolerance), and the
    // answer is the best iterate.
    for (std::size_t k = 1; k < r.objective_by_iteration.size(); ++k)
      CHECK(r.objective_by_iteration[k] <= r.objective_by_iteration[k - 1] + floor);
    // A polished answer is the exact optimum: the iterates, whose rows the local QPs meet only
    // to their tolerance, can lie below it by up to the floor.
    for (double jk : r.objective_by_iteration) CHECK(r.objective <= jk + (r.polished ? floor : 0.0));
  }
  INFO("worst objective " << worst_obj << ", worst move " << worst_moves << " pu at "
                          << checked_moves << " instants, from the optimum " << worst_fixed
                          << " pu, iterations " << most_iterations);
  CHECK(worst_obj <= kObjectiveRelative);
  CHECK(checked_moves > 0);
  if (agreement) *agreement = counts;
}

// Ring-8 s7 with the centralised MPC (the QPs' parameters at its SCADA instants), run once.
struct CentralRun {
  mpc::Controller central;
  closedloop::RunResult run;
};
const CentralRun& ring_s7() {
  static const CentralRun r = [] {
    CentralRun c;
    c.central = design(ring_plant(), "configs/mpc/generic.json", false);
    c.run = closedloop::run(scenario(ring_plant(), "configs/scenarios/s7-multi-area.json",
                                     {{"Western", "R3"}, {"Eastern", "R6"}}, c.central));
    return c;
  }();
  return r;
}

}  // namespace

TEST_CASE("distributed MPC converges to the centralised QP at every instant of KSA s4",
          "[mpc][distributed]") {
  // Most of s4's instants bind no row that couples regions: there the polish is not run and
  // the iterations' own answer is what agrees (the gate, docs/controller.md).
  Agreement a;
  check_agreement(ksa_plant(), "configs/mpc/ksa-2030.json", "configs/scenarios/s4-central.json", {}, &a);
  CHECK(a.not_tried > 0);
}

TEST_CASE("distributed MPC converges to the centralised QP at every instant of KSA s7",
          "[mpc][distributed]") {
  check_agreement(ksa_plant(), "configs/mpc/ksa-2030-wide-band.json",
                  "configs/scenarios/s7-multi-area.json", {});
}

TEST_CASE("distributed MPC converges to the centralised QP at every instant of ring-8 s4",
          "[mpc][distributed]") {
  check_agreement(ring_plant(), "configs/mpc/generic.json", "configs/scenarios/s4-central.json",
                  {{"Central", "R1"}, {"Western", "R4"}});
}

TEST_CASE("distributed MPC converges to the centralised QP at every instant of ring-8 s7",
          "[mpc][distributed]") {
  // The case the polish is for: the iterations alone stop short here (6 of 15 instants were
  // 2e-5 to 3.6e-3 pu from the optimum when this test was written).
  Agreement a;
  check_agreement(ring_plant(), "configs/mpc/generic.json", "configs/scenarios/s7-multi-area.json",
                  {{"Western", "R3"}, {"Eastern", "R6"}}, &a);
  CHECK(a.unpolished_off > 0);
  CHECK(a.polished > 0);
}

TEST_CASE("the centralised QP's answers on ring-8 s7 are the exact optima of their active sets",
          "[mpc][distributed][qp]") {
  // The Goldfarb-Idnani refinement (docs/controller.md, "QP backends"): the QPs of the ring's
  // run, solved in order with warm starts as the runtime does, against the KKT system of each
  // answer's active set solved by full-pivot LU (independent of the solver's factors), which is
  // the optimum when its multipliers have their sides' signs and it meets every row. Without
  // the refinement the moves were up to 1e-3 pu off it.
  const mpc::Controller& central = ring_s7().central;
  const closedloop::RunResult& run = ring_s7().run;
  REQUIRE(run.solves.size() >= 10);
  const mpc::CondensedQp& cq = central.qp;
  auto solver = qp::make_goldfarb_idnani_solver();
  qp::ActiveSet warm = cq.slack_bounds();
  const Eigen::Index nm = cq.num_moves;
  double worst = 0.0;
  int with_slacks = 0;
  for (const closedloop::SolveRecord& rec : run.solves) {
    CAPTURE(rec.t_s);
    const qp::QpProblem P = cq.instantiate(rec.parameter);
    const qp::QpResult r = solver->solve(P, central.qp_settings, &warm);
    REQUIRE(r.status == qp::QpStatus::kSolved);
    warm = r.active;
    const Eigen::Index n = P.g.size(), q = static_cast<Eigen::Index>(r.active.rows.size());
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + q, n + q);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + q);
    K.topLeftCorner(n, n) = P.H;
    rhs.head(n) = -P.g;
    for (Eigen::Index k = 0; k < q; ++k) {
      const int row = r.active.rows[static_cast<std::size_t>(k)];
      const int side = r.active.sides[static_cast<std::size_t>(k)];
      K.block(0, n + k, n, 1) = -P.A.row(row).transpose();
      K.block(n + k, 0, 1, n) = P.A.row(row);
      rhs(n + k) = side > 0 ? P.lower(row) : P.upper(row);
    }
    const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
    // Its multipliers' signs (y = multiplier of aᵀx at its lower bound, > 0; at its upper, < 0),
    // to 1e-6 of multipliers up to 1e6, and its rows met to 10 × the QP's feasibility tolerance.
    for (Eigen::Index k = 0; k < q; ++k)
      CHECK(sol(n + k) * r.active.sides[static_cast<std::size_t>(k)] >= -1e-6);
    const Eigen::VectorXd ax = P.A * sol.head(n);
    CHECK((P.lower - ax).cwiseMax(ax - P.upper).maxCoeff() <= kHeadroomPu);
    if (sol.segment(nm, n - nm).maxCoeff() > 0.0) ++with_slacks;
    // The moves (pu) to 1e-8: both answers carry the KKT matrix's conditioning (multipliers of
    // 1e6 against the moves' curvature 2r = 2) times round-off; measured up to 1.1e-9, and 4e-3
    // without the refinement.
    const double dx = (r.x.head(nm) - sol.head(nm)).cwiseAbs().maxCoeff();
    worst = std::max(worst, dx);
    CHECK(dx <= 1e-8);
  }
  INFO("largest move error " << worst << " pu; instants with active slacks " << with_slacks);
  CHECK(with_slacks > 0);  // the case the test is about
}

TEST_CASE("distributed MPC with 1 and 3 coordination iterations keeps KSA s4 feasible and stable",
          "[mpc][distributed]") {
  const Plant& p = ksa_plant();
  for (int iterations : {1, 3}) {
    CAPTURE(iterations);
    const mpc::Controller k = design(p, "configs/mpc/ksa-2030.json", true, iterations, 1e-9);
    const closedloop::RunResult r = closedloop::run(scenario(p, "configs/scenarios/s4-central.json", {}, k));
    REQUIRE(r.solves.size() >= 10);
    CHECK(r.failed_solves == 0);
    for (const closedloop::SolveRecord& s : r.solves) {
      CHECK(s.applied);
      CHECK(s.coordination_iterations <= iterations);
    }
    // Stable: every region's frequency back inside the MPC's band by the end of the run, and
    // the last 10 s no larger than the 10 s before (a decaying, not a growing, response).
    const Eigen::Index n = static_cast<Eigen::Index>(r.t_s.size());
    const double f0 = p.model.f0_hz, band = k.settings.frequency_band_hz;
    double late = 0.0, before = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double dev = f0 * r.df.row(j).cwiseAbs().maxCoeff();
      if (r.t_s[static_cast<std::size_t>(j)] >= 50.0) late = std::max(late, dev);
      else if (r.t_s[static_cast<std::size_t>(j)] >= 40.0) before = std::max(before, dev);
    }
    CHECK(late <= band);
    CHECK(late <= before + 1e-6);  // 1e-6 Hz: the settled tail's round-off
  }
}

TEST_CASE("the polish runs only where coupled rows bind and the problem is within polish_max_variables",
          "[mpc][distributed]") {
  // Ring-8 s7's first instant: several regions' frequency rows bind (the case the polish is
  // for). With the limit below the problem's 8 x 30 + 3 x 8 + 8 = 272 variables the polish is
  // not run and the answer says why; with the default it runs and is kept.
  const Plant& p = ring_plant();
  const closedloop::RunResult& run = ring_s7().run;
  REQUIRE(!run.solves.empty());
  const mpc::Controller dist = design(p, "configs/mpc/generic.json", true);
  const int variables = 8 * dist.settings.horizon_steps + 3 * 8 + 8;
  REQUIRE(variables <= dist.settings.coordination.polish_max_variables);
  mpc::DistributedSolver with(dist.distributed, dist.prediction, dist.settings, dist.ibr_share,
                              dist.f0_hz, dist.qp_settings, 1);
  const mpc::DistributedResult a = with.solve(run.solves.front().parameter, 0);
  CHECK(a.polish_tried);
  CHECK(a.polished);
  mpc::MpcSettings small = dist.settings;
  small.coordination.polish_max_variables = variables - 1;
  mpc::DistributedSolver without(dist.distributed, dist.prediction, small, dist.ibr_share, dist.f0_hz,
                                 dist.qp_settings, 1);
  const mpc::DistributedResult b = without.solve(run.solves.front().parameter, 0);
  CHECK_FALSE(b.polish_tried);
  CHECK_FALSE(b.polished);
  CHECK(b.polish_note.find("polish_max_variables") != std::string::npos);
  CHECK(b.polish_note.find(std::to_string(variables)) != std::string::npos);
}
