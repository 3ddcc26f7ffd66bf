#include "mpc/distributed_qp.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "mpc/distributed_polish.hpp"
#include "mpc/parallel.hpp"

namespace ffr::mpc {
namespace {

using detail::parallel_for;
using qp::kInf;

// Coordination iterations without a new best objective (by more than the tolerance) after
// which the iterates are taken to wander under the local QPs' noise floor.
constexpr int kStaleIterations = 20;

// A local QP's dual active-set iterations from the warm set before the primal method from the
// iterate takes over (solve_local). Most warm-started solves end within a few (median 9 on the
// 16-region mesh), and some need tens (KSA s4's first instant: 77, where the primal method
// from the iterate took 349); the ones that do not end within 100 are those that add and drop
// slew rows for thousands (up to 5355 on that mesh).
constexpr int kDualFirstIterations = 100;

double max_abs_row(const std::vector<Eigen::MatrixXd>& y, Eigen::Index row, Eigen::Index col) {
  double m = 0.0;
  for (const Eigen::MatrixXd& Y : y) m = std::max(m, std::abs(Y(row, col)));
  return m;
}

}  // namespace

long long DistributedQp::num_response_entries() const {
  long long n = 0;
  for (const RegionBlock& b : blocks) n += b.f.size() + b.nu.size() + b.tie.size();
  return n;
}

namespace {

// The regions and lines a block's local QP touches: the union of its movers' reach.
void block_union(const DistributedQp& d, int i, std::vector<int>& regions, std::vector<int>& lines) {
  regions.clear();
  lines.clear();
  for (int v : d.blocks[static_cast<std::size_t>(i)].movers) {
    const RegionBlock& b = d.blocks[static_cast<std::size_t>(v)];
    for (int r : b.regions)
      if (std::find(regions.begin(), regions.end(), r) == regions.end()) regions.push_back(r);
    for (int l : b.lines)
      if (std::find(lines.begin(), lines.end(), l) == lines.end()) lines.push_back(l);
  }
}

}  // namespace

DistributedQp make_distributed_qp(const PredictionModel& pm, const MpcSettings& s,
                                  const std::vector<std::pair<int, int>>& ties) {
  const Eigen::Index N = pm.Gamma_u.cols(), L = pm.C_t.rows();
  const int Om = s.horizon_steps;
  const double tol = s.coordination.coupling_tolerance;
  // σ(n) = Σ_{m<n} Φ^m Γ_u: the state's response at step n to unit steps of every u_i at 0.
  std::vector<Eigen::MatrixXd> yf, yn, yt;
  Eigen::MatrixXd sigma = Eigen::MatrixXd::Zero(pm.Phi.rows(), N), next;
  // A large grid's Φ is mostly zero (its round-off dropped, prediction.cpp): by its non-zeros.
  const bool sparse = lti::mostly_zero(pm.Phi);
  const Eigen::SparseMatrix<double, Eigen::RowMajor> phi_s =
      sparse ? Eigen::SparseMatrix<double, Eigen::RowMajor>(pm.Phi.sparseView(0.0, 0.0))
             : Eigen::SparseMatrix<double, Eigen::RowMajor>();
  // The outputs pick a few states each.
  using RowSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  const RowSparse cf = pm.C_f.sparseView(0.0, 0.0), cnu = pm.C_nu.sparseView(0.0, 0.0),
                  ct = pm.C_t.sparseView(0.0, 0.0);
  for (int n = 0; n <= Om; ++n) {
    yf.push_back(cf * sigma);
    yn.push_back(cnu * sigma);
    yt.push_back(ct * sigma);
    if (n < Om) {
      if (sparse)
        next = phi_s * sigma;
      else
        next.noalias() = pm.Phi * sigma;
      sigma = next + pm.Gamma_u;
    }
  }
  DistributedQp d;
  d.num_regions = static_cast<int>(N);
  d.num_lines = static_cast<int>(L);
  d.horizon_steps = Om;
  for (Eigen::Index i = 0; i < N; ++i) {
    RegionBlock b;
    b.region = static_cast<int>(i);
    const double own_f = max_abs_row(yf, i, i), own_nu = max_abs_row(yn, i, i);
    b.regions.push_back(static_cast<int>(i));
    for (Eigen::Index j = 0; j < N; ++j) {
      if (j == i) continue;
      const bool reach = tol == 0.0 || max_abs_row(yf, j, i) > tol * own_f ||
                         (own_nu > 0.0 && max_abs_row(yn, j, i) > tol * own_nu);
      if (reach) b.regions.push_back(static_cast<int>(j));
    }
    double own_t = 0.0;
    for (Eigen::Index l = 0; l < L; ++l) own_t = std::max(own_t, max_abs_row(yt, l, i));
    for (Eigen::Index l = 0; l < L; ++l)
      if (tol == 0.0 || max_abs_row(yt, l, i) > tol * own_t) b.lines.push_back(static_cast<int>(l));
    const Eigen::Index nr = static_cast<Eigen::Index>(b.regions.size());
    const Eigen::Index nl = static_cast<Eigen::Index>(b.lines.size());
    b.f.resize(nr, Om + 1);
    b.nu.resize(nr, Om + 1);
    b.tie.resize(nl, Om + 1);
    for (int n = 0; n <= Om; ++n) {
      for (Eigen::Index a = 0; a < nr; ++a) {
        b.f(a, n) = yf[static_cast<std::size_t>(n)](b.regions[static_cast<std::size_t>(a)], i);
        b.nu(a, n) = yn[static_cast<std::size_t>(n)](b.regions[static_cast<std::size_t>(a)], i);
      }
      for (Eigen::Index a = 0; a < nl; ++a)
        b.tie(a, n) = yt[static_cast<std::size_t>(n)](b.lines[static_cast<std::size_t>(a)], i);
    }
    d.blocks.push_back(std::move(b));
  }
  // The movers: the regions within neighbourhood_hops tie-lines (breadth first).
  for (Eigen::Index i = 0; i < N; ++i) {
    std::vector<int> dist(static_cast<std::size_t>(N), -1), frontier{static_cast<int>(i)};
    dist[static_cast<std::size_t>(i)] = 0;
    std::vector<int>& movers = d.blocks[static_cast<std::size_t>(i)].movers;
    movers.push_back(static_cast<int>(i));
    for (int h = 0; h < s.coordination.neighbourhood_hops && !frontier.empty(); ++h) {
      std::vector<int> next_frontier;
      for (int r : frontier)
        for (const auto& [a, b] : ties) {
          const int o = a == r ? b : (b == r ? a : -1);
          if (o >= 0 && dist[static_cast<std::size_t>(o)] < 0) {
            dist[static_cast<std::size_t>(o)] = h + 1;
            next_frontier.push_back(o);
            movers.push_back(o);
          }
        }
      frontier = std::move(next_frontier);
    }
  }
  // Greedy colouring of the interaction graph: i and j interact if their local QPs touch a
  // common region or line (a shared row, slack, cost term or mover).
  d.colour.assign(static_cast<std::size_t>(N), -1);
  std::vector<std::vector<int>> ur(static_cast<std::size_t>(N)), ul(static_cast<std::size_t>(N));
  for (Eigen::Index i = 0; i < N; ++i)
    block_union(d, static_cast<int>(i), ur[static_cast<std::size_t>(i)], ul[static_cast<std::size_t>(i)]);
  std::vector<int> region_mark(static_cast<std::size_t>(N), -1),
      line_mark(static_cast<std::size_t>(L), -1);
  for (Eigen::Index i = 0; i < N; ++i) {
    for (int r : ur[static_cast<std::size_t>(i)]) region_mark[static_cast<std::size_t>(r)] = static_cast<int>(i);
    for (int l : ul[static_cast<std::size_t>(i)]) line_mark[static_cast<std::size_t>(l)] = static_cast<int>(i);
    std::vector<char> used(static_cast<std::size_t>(N) + 1, 0);
    for (Eigen::Index j = 0; j < i; ++j) {
      bool meet = false;
      for (int r : ur[static_cast<std::size_t>(j)]) meet = meet || region_mark[static_cast<std::size_t>(r)] == i;
      for (int l : ul[static_cast<std::size_t>(j)]) meet = meet || line_mark[static_cast<std::size_t>(l)] == i;
      if (meet) used[static_cast<std::size_t>(d.colour[static_cast<std::size_t>(j)])] = 1;
    }
    int c = 0;
    while (used[static_cast<std::size_t>(c)]) ++c;
    d.colour[static_cast<std::size_t>(i)] = c;
    d.num_colours = std::max(d.num_colours, c + 1);
  }
  return d;
}

void check_distributed_qp(const DistributedQp& d, int N, int L, int Om, const std::string& where) {
  auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
  if (d.num_regions != N || static_cast<int>(d.blocks.size()) != N ||
      static_cast<int>(d.colour.size()) != N)
    fail(std::to_string(d.blocks.size()) + " region blocks; expected " + std::to_string(N));
  if (d.num_lines != L) fail("the blocks' tie-lines do not match the controller's " + std::to_string(L));
  if (d.horizon_steps != Om) fail("the blocks' horizon does not match /settings/horizon_steps");
  for (int i = 0; i < N; ++i) {
    const RegionBlock& b = d.blocks[static_cast<std::size_t>(i)];
    const std::string at = "/distributed/blocks/" + std::to_string(i);
    if (b.region != i || b.regions.empty() || b.regions.front() != i)
      fail(at + "/regions: expected region " + std::to_string(i) + " first");
    for (int r : b.regions)
      if (r < 0 || r >= N) fail(at + "/regions: got " + std::to_string(r) + "; expected 0.." + std::to_string(N - 1));
    for (int l : b.lines)
      if (l < 0 || l >= L) fail(at + "/lines: got " + std::to_string(l) + "; expected 0.." + std::to_string(L - 1));
    const Eigen::Index nr = static_cast<Eigen::Index>(b.regions.size());
    const Eigen::Index nl = static_cast<Eigen::Index>(b.lines.size());
    if (b.f.rows() != nr || b.f.cols() != Om + 1 || b.nu.rows() != nr || b.nu.cols() != Om + 1 ||
        b.tie.rows() != nl || b.tie.cols() != Om + 1)
      fail(at + ": the responses' sizes do not match its regions, lines and the horizon");
    if (!b.f.allFinite() || !b.nu.allFinite() || !b.tie.allFinite())
      fail(at + ": a response is not finite");
    if (b.movers.empty() || b.movers.front() != i)
      fail(at + "/movers: expected region " + std::to_string(i) + " first");
    for (int v : b.movers)
      if (v < 0 || v >= N) fail(at + "/movers: got " + std::to_string(v) + "; expected 0.." + std::to_string(N - 1));
    const int c = d.colour[static_cast<std::size_t>(i)];
    if (c < 0 || c >= d.num_colours) fail("/distributed/colours/" + std::to_string(i) + ": out of range");
  }
  // Two blocks of one colour must not meet (the feasibility argument rests on it).
  std::vector<int> rmark(static_cast<std::size_t>(N), -1), lmark(static_cast<std::size_t>(L), -1);
  for (int c = 0; c < d.num_colours; ++c) {
    for (int i = 0; i < N; ++i) {
      if (d.colour[static_cast<std::size_t>(i)] != c) continue;
      std::vector<int> regions, lines;
      block_union(d, i, regions, lines);
      for (int r : regions) {
        int& m = rmark[static_cast<std::size_t>(r)];
        if (m == c) fail("/distributed/colours: two regions of colour " + std::to_string(c) + " both reach region " + std::to_string(r) + "; expected regions of one colour to reach disjoint regions and lines");
        m = c;
      }
      for (int l : lines) {
        int& m = lmark[static_cast<std::size_t>(l)];
        if (m == c) fail("/distributed/colours: two regions of colour " + std::to_string(c) + " both reach tie-line " + std::to_string(l) + "; expected regions of one colour to reach disjoint regions and lines");
        m = c;
      }
    }
  }
}

// ---- the runtime ------------------------------------------------------------------------------

// The grid's predicted trajectories for moves D: frequency F (N x Ω+1, pu), the total IBR
// injection M (N x Ω, μ_k for k = 0..Ω−1) and the tie flows T (L x Ω+1). (Not in an anonymous
// namespace: the worker threads' lambdas capture it, and Impl is the class's own.)
struct DistributedTrajectories {
  Eigen::MatrixXd F, M, T;
};

struct DistributedSolver::Impl {
  using Trajectories = DistributedTrajectories;
  const DistributedQp& d;
  const PredictionModel& pm;
  MpcSettings s;
  std::vector<double> lambda;
  double f0;
  qp::QpSettings qs;
  int threads;
  int N, L, Om;
  struct Local {
    std::vector<int> movers, regions, lines;  ///< 𝒱(i); the union of their reach
    int nm = 0, nr = 0, nl = 0, nv = 0, nd = 0;  ///< movers, regions, lines, variables, moves
    // The movers' sensitivities are held once, in the rows' base (problem.shared.base, built
    // in build()): per region f0 Δf at steps 1..Ω, the RoCoF windows, μ at steps 0..Ω−1; then
    // per line its flow at steps 1..Ω. solve_local reads the movers' share from it.
    int region_rows = 0;  ///< base rows per region (Ω + RoCoF windows + Ω)
    qp::QpProblem problem;
    std::unique_ptr<qp::QpSolver> solver;
    qp::ActiveSet warm;
    Eigen::VectorXd ax, work;  ///< scratch of start_point
    // Per iteration:
    qp::QpResult result;
    double time_s = 0.0;
    int cold_restarts = 0;  ///< warm-started answers that missed the tolerances, solved again
    int primal_solves = 0;  ///< this instant's solves finished by the primal method
  };
  std::vector<Local> local;
  Eigen::MatrixXd last_moves;  ///< N x Ω of the last solved instant (empty: none)
  std::unique_ptr<ActiveSetPolish> polisher;  ///< built at the first polish
  double hard_tol = 0.0;  ///< hard rows (headroom, slew) are met to 10 × the QP's tolerance
  Eigen::VectorXd group_bound;  ///< per soft group (ε_f, ε_r, ε_t, ε_u order): its bound

  Impl(const DistributedQp& dq, const PredictionModel& model, const MpcSettings& settings,
       const std::vector<double>& lam, double f0_hz, const qp::QpSettings& q, int th)
      : d(dq), pm(model), s(settings), lambda(lam), f0(f0_hz), qs(q), threads(th) {
    N = d.num_regions;
    L = d.num_lines;
    Om = d.horizon_steps;
    threads = detail::worker_threads(threads);
    hard_tol = 10.0 * qs.feasibility_tolerance;
    group_bound.resize(3 * N + L);
    for (int j = 0; j < N; ++j) {
      group_bound(j) = s.frequency_band_hz;
      group_bound(N + j) = s.rocof_limit_hz_per_s;
      group_bound(2 * N + L + j) = sched_bound(j);
    }
    group_bound.segment(2 * N, L).setConstant(s.tie_limit_pu);
    local.resize(static_cast<std::size_t>(N));
    // Each region's local QP in the worker threads too (build(i) writes only local[i]).
    parallel_for(N, threads, [this](int i) { build(i); });
  }

  double sched_bound(int j) const {
    return s.scheduled_band_pu / std::max(lambda[static_cast<std::size_t>(j)], 1e-9);
  }

  // The block's sensitivities, H, A and the fixed parts of the bounds.
  void build(int i) {
    Local& lc = local[static_cast<std::size_t>(i)];
    lc.movers = d.blocks[static_cast<std::size_t>(i)].movers;
    block_union(d, i, lc.regions, lc.lines);
    lc.nm = static_cast<int>(lc.movers.size());
    lc.nr = static_cast<int>(lc.regions.size());
    lc.nl = static_cast<int>(lc.lines.size());
    const int nr = lc.nr, nl = lc.nl, nd = lc.nm * Om;
    lc.nd = nd;
    lc.nv = nd + 3 * nr + nl;
    // Δf (steps 0..Ω), μ (steps 0..Ω−1) and tie flows (steps 1..Ω) for unit moves, while the
    // rows are built; afterwards only the rows' base holds them.
    Eigen::MatrixXd Sf = Eigen::MatrixXd::Zero(nr * (Om + 1), nd);
    Eigen::MatrixXd Sm = Eigen::MatrixXd::Zero(nr * Om, nd);
    Eigen::MatrixXd St = Eigen::MatrixXd::Zero(nl * Om, nd);
    auto index_of = [](const std::vector<int>& v, int x) {
      return static_cast<int>(std::find(v.begin(), v.end(), x) - v.begin());
    };
    for (int m = 0; m < lc.nm; ++m) {
      const int v = lc.movers[static_cast<std::size_t>(m)];
      const RegionBlock& bv = d.blocks[static_cast<std::size_t>(v)];
      for (std::size_t av = 0; av < bv.regions.size(); ++av) {
        const int j = bv.regions[av], a = index_of(lc.regions, j);
        const Eigen::Index r = static_cast<Eigen::Index>(av);
        for (int k = 0; k <= Om; ++k)
          for (int t = 0; t < k; ++t) Sf(a * (Om + 1) + k, m * Om + t) = bv.f(r, k - t);
        for (int k = 0; k < Om; ++k)
          for (int t = 0; t <= k; ++t)
            Sm(a * Om + k, m * Om + t) = (k > t ? bv.nu(r, k - t) : 0.0) + (j == v ? 1.0 : 0.0);
      }
      for (std::size_t bl = 0; bl < bv.lines.size(); ++bl) {
        const int a = index_of(lc.lines, bv.lines[bl]);
        for (int k = 1; k <= Om; ++k)
          for (int t = 0; t < k; ++t)
            St(a * Om + k - 1, m * Om + t) = bv.tie(static_cast<Eigen::Index>(bl), k - t);
      }
    }
    // Cost.
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(lc.nv, lc.nv);
    for (int a = 0; a < nr; ++a) {
      const double q = s.q_diag[static_cast<std::size_t>(lc.regions[static_cast<std::size_t>(a)])];
      const auto S = Sf.block(a * (Om + 1) + 1, 0, Om, nd);
      H.topLeftCorner(nd, nd).noalias() += 2.0 * q * S.transpose() * S;
    }
    for (int m = 0; m < lc.nm; ++m)
      H.block(m * Om, m * Om, Om, Om).diagonal().array() +=
          2.0 * s.r_diag[static_cast<std::size_t>(lc.movers[static_cast<std::size_t>(m)])];
    H.bottomRightCorner(lc.nv - nd, lc.nv - nd).diagonal().array() += 2.0 * s.slack_quadratic_weight;
    lc.problem.H = 0.5 * (H + H.transpose());
    lc.problem.g = Eigen::VectorXd::Zero(lc.nv);
    // Rows (the order solve_local follows), as shared rows (qp.hpp): the moves' part of each
    // distinct linear form once (a soft row's two sides and a region's scheduled-band and
    // headroom rows share theirs), the slacks' ±1 and the slew and sign rows as entries.
    const int nrw = Om - s.rocof_window_steps + 1;
    lc.region_rows = Om + nrw + Om;
    const int m = nr * (2 * Om + 2 * nrw + 2 * Om + Om) + nl * 2 * Om + nd + (lc.nv - nd);
    lc.problem.A.resize(0, 0);
    qp::SharedRows& R = lc.problem.shared;
    R.base.resize(nr * lc.region_rows + nl * Om, nd);
    R.base_of.clear();
    R.start.assign(1, 0);
    R.col.clear();
    R.value.clear();
    R.base_of.reserve(static_cast<std::size_t>(m));
    const double rs = f0 / (s.rocof_window_steps * s.dt_s);
    int base = 0;
    auto row = [&](int b, int col, double value) {  // one row of A: base b, one entry or none
      R.base_of.push_back(b);
      if (col >= 0) {
        R.col.push_back(col);
        R.value.push_back(value);
      }
      R.start.push_back(static_cast<int>(R.col.size()));
    };
    auto soft_pair = [&](const Eigen::RowVectorXd& form, int slack) {
      R.base.row(base) = form;
      row(base, slack, -1.0);
      row(base, slack, 1.0);
      ++base;
    };
    for (int a = 0; a < nr; ++a) {
      const int ef = nd + a, er = nd + nr + a, eu = nd + 2 * nr + a;
      for (int k = 1; k <= Om; ++k) soft_pair(f0 * Sf.row(a * (Om + 1) + k), ef);
      for (int k = 0; k < nrw; ++k)
        soft_pair(rs * (Sf.row(a * (Om + 1) + k + s.rocof_window_steps) - Sf.row(a * (Om + 1) + k)), er);
      for (int k = 0; k < Om; ++k) {
        soft_pair(Sm.row(a * Om + k), eu);
        row(base - 1, -1, 0.0);  // headroom: the same μ, no slack
      }
    }
    for (int a = 0; a < nl; ++a) {
      const int et = nd + 3 * nr + a;
      for (int k = 1; k <= Om; ++k) soft_pair(St.row(a * Om + k - 1), et);
    }
    for (int t = 0; t < nd; ++t) row(-1, t, 1.0);          // slew
    for (int j = nd; j < lc.nv; ++j) row(-1, j, 1.0);      // ε >= 0
    if (static_cast<int>(R.base_of.size()) != m || base != R.base.rows())
      throw std::logic_error("distributed MPC: the local QP's rows do not add up");
    lc.problem.lower = Eigen::VectorXd::Constant(m, -kInf);
    lc.problem.upper = Eigen::VectorXd::Constant(m, kInf);
    lc.problem.structure_id = static_cast<std::uint64_t>(i) + 1;
    lc.solver = qp::make_goldfarb_idnani_solver();
    for (int j = 0; j < lc.nv - nd; ++j) {  // first warm start: the slacks at zero
      lc.warm.rows.push_back(m - (lc.nv - nd) + j);
      lc.warm.sides.push_back(1);
    }
  }

  // The trajectories for moves D from the free response.
  void trajectories(const Trajectories& free, const Eigen::MatrixXd& D, Trajectories& out) const {
    out = free;
    for (int i = 0; i < N; ++i) {
      const Eigen::VectorXd Di = D.row(i).transpose();
      if (Di.isZero(0.0)) continue;
      const RegionBlock& b = d.blocks[static_cast<std::size_t>(i)];
      for (std::size_t a = 0; a < b.regions.size(); ++a) {
        const int j = b.regions[a];
        const Eigen::Index r = static_cast<Eigen::Index>(a);
        for (int k = 0; k <= Om; ++k) {
          double f = 0.0, nu = 0.0;
          for (int t = 0; t < k; ++t) {
            f += b.f(r, k - t) * Di(t);
            nu += b.nu(r, k - t) * Di(t);
          }
          out.F(j, k) += f;
          if (k < Om) out.M(j, k) += nu + (j == i ? Di.head(k + 1).sum() : 0.0);
        }
      }
      for (std::size_t a = 0; a < b.lines.size(); ++a) {
        const Eigen::Index r = static_cast<Eigen::Index>(a);
        for (int k = 1; k <= Om; ++k) {
          double x = 0.0;
          for (int t = 0; t < k; ++t) x += b.tie(r, k - t) * Di(t);
          out.T(b.lines[a], k) += x;
        }
      }
    }
  }

  // Each soft group's worst value over the horizon minus its bound (ε_f (N), ε_r (N), ε_t (L),
  // ε_u (N), as the slacks), in the group's unit.
  Eigen::VectorXd worst_excess(const Trajectories& tr) const {
    Eigen::VectorXd e(3 * N + L);
    const int nrw = Om - s.rocof_window_steps + 1;
    const double rs = f0 / (s.rocof_window_steps * s.dt_s);
    for (int j = 0; j < N; ++j) {
      double wf = 0.0, wr = 0.0, wu = 0.0;
      for (int k = 1; k <= Om; ++k) wf = std::max(wf, std::abs(f0 * tr.F(j, k)));
      for (int k = 0; k < nrw; ++k)
        wr = std::max(wr, std::abs(rs * (tr.F(j, k + s.rocof_window_steps) - tr.F(j, k))));
      for (int k = 0; k < Om; ++k) wu = std::max(wu, std::abs(tr.M(j, k)));
      e(j) = wf;
      e(N + j) = wr;
      e(2 * N + L + j) = wu;
    }
    for (int l = 0; l < L; ++l) {
      double wt = 0.0;
      for (int k = 1; k <= Om; ++k) wt = std::max(wt, std::abs(tr.T(l, k)));
      e(2 * N + l) = wt;
    }
    return e - group_bound;
  }

  // The smallest slacks for the trajectories: ε = max(0, the worst violation over the horizon).
  Eigen::VectorXd min_slacks(const Trajectories& tr) const { return worst_excess(tr).cwiseMax(0.0); }

  // Whether a row that several regions' moves reach binds: a soft group at or past its bound,
  // or a headroom row at its limit (within the polish's tolerance for "active"). Where none
  // does, the problem is smooth near the answer and the iterations converge to the optimum.
  bool coupled_rows_bind(const Trajectories& tr) const {
    if ((worst_excess(tr).array() >= -kPolishActiveRelative * group_bound.array()).any()) return true;
    return headroom_violation(tr) >= -kPolishActiveRelative;
  }

  // The largest headroom violation of the trajectories (pu; <= 0 when met).
  double headroom_violation(const Trajectories& tr) const {
    return std::max((-s.p_star - tr.M.array()).maxCoeff(), (tr.M.array() - (1.0 - s.p_star)).maxCoeff());
  }

  // The centralised QP's objective at (D, ε).
  double objective(const Trajectories& free, const Trajectories& tr, const Eigen::MatrixXd& D,
                   const Eigen::VectorXd& e) const {
    double J = 0.0;
    for (int j = 0; j < N; ++j) {
      const double q = s.q_diag[static_cast<std::size_t>(j)];
      J += q * (tr.F.row(j).tail(Om).squaredNorm() - free.F.row(j).tail(Om).squaredNorm());
      J += s.r_diag[static_cast<std::size_t>(j)] * D.row(j).squaredNorm();
    }
    J += s.eta_frequency * e.head(N).sum() + s.eta_rocof * e.segment(N, N).sum() +
         s.eta_tie * e.segment(2 * N, L).sum() + s.eta_scheduled * e.tail(N).sum();
    J += s.slack_quadratic_weight * e.squaredNorm();
    return J;
  }

  // The local QP's point with moves v and the smallest slacks that meet the soft rows.
  Eigen::VectorXd start_point(Local& lc, const Eigen::VectorXd& v) const {
    const qp::QpProblem& P = lc.problem;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(lc.nv);
    x.head(lc.nd) = v;
    qp::multiply_rows(P, x, lc.ax, lc.work);
    const qp::SharedRows& R = P.shared;
    for (std::size_t i = 0; i + 1 < R.start.size(); ++i)
      for (int k = R.start[i]; k < R.start[i + 1]; ++k) {
        const int c = R.col[static_cast<std::size_t>(k)];
        const double a = R.value[static_cast<std::size_t>(k)];
        if (c < lc.nd || a == 0.0) continue;
        const Eigen::Index r = static_cast<Eigen::Index>(i);
        const double need = a < 0.0 ? (lc.ax(r) - P.upper(r)) / -a : (P.lower(r) - lc.ax(r)) / a;
        if (std::isfinite(need)) x(c) = std::max(x(c), need);
      }
    return x;
  }

  // Region i's local QP at the iterate (D, tr): its linear term and bounds, then the solve.
  void solve_local(int i, const Eigen::MatrixXd& D, const Trajectories& tr) {
    Local& lc = local[static_cast<std::size_t>(i)];
    const auto t0 = std::chrono::steady_clock::now();
    const int nr = lc.nr, nl = lc.nl, nd = lc.nd;
    Eigen::VectorXd Dv(nd);
    for (int m = 0; m < lc.nm; ++m) Dv.segment(m * Om, Om) = D.row(lc.movers[static_cast<std::size_t>(m)]).transpose();
    // The others' part of each quantity: the trajectory minus the movers' share (the rows'
    // base times the moves: f0 Δf at steps 1..Ω, μ at 0..Ω−1, tie flows at 1..Ω; Δf at step 0
    // does not depend on the moves).
    qp::QpProblem& P = lc.problem;
    const Eigen::MatrixXd& B = P.shared.base;
    const int rr = lc.region_rows, nrw = Om - s.rocof_window_steps + 1, lines_at = nr * rr;
    // Only the frequency, μ and tie blocks are multiplied (not the RoCoF windows').
    Eigen::MatrixXd Fo(nr, Om + 1), Mo(nr, Om), To(nl, Om + 1);
    Eigen::VectorXd own(Om);
    for (int a = 0; a < nr; ++a) {
      const int j = lc.regions[static_cast<std::size_t>(a)];
      Fo(a, 0) = tr.F(j, 0);
      own.noalias() = B.middleRows(a * rr, Om) * Dv;
      Fo.row(a).tail(Om) = tr.F.row(j).tail(Om) - own.transpose() / f0;
      own.noalias() = B.middleRows(a * rr + Om + nrw, Om) * Dv;
      Mo.row(a) = tr.M.row(j) - own.transpose();
    }
    const Eigen::VectorXd own_t = B.middleRows(lines_at, nl * Om) * Dv;
    for (int a = 0; a < nl; ++a) {
      To.row(a) = tr.T.row(lc.lines[static_cast<std::size_t>(a)]);
      To.row(a).tail(Om) -= own_t.segment(a * Om, Om).transpose();
    }
    // The moves' linear term: Σ_a 2 q_a S_a^T Fo_a over the regions' frequency blocks of the
    // base (f0 S_a).
    P.g.setZero();
    for (int a = 0; a < nr; ++a) {
      const double q = s.q_diag[static_cast<std::size_t>(lc.regions[static_cast<std::size_t>(a)])];
      P.g.head(nd).noalias() +=
          B.middleRows(a * rr, Om).transpose() * ((2.0 * q / f0) * Fo.row(a).tail(Om).transpose());
      P.g(nd + a) = s.eta_frequency;
      P.g(nd + nr + a) = s.eta_rocof;
      P.g(nd + 2 * nr + a) = s.eta_scheduled;
    }
    for (int a = 0; a < nl; ++a) P.g(nd + 3 * nr + a) = s.eta_tie;
    const double rs = f0 / (s.rocof_window_steps * s.dt_s);
    int row = 0;
    auto soft = [&](double value, double bound) {
      P.lower(row) = -kInf;
      P.upper(row++) = bound - value;
      P.lower(row) = -bound - value;
      P.upper(row++) = kInf;
    };
    for (int a = 0; a < nr; ++a) {
      const int j = lc.regions[static_cast<std::size_t>(a)];
      for (int k = 1; k <= Om; ++k) soft(f0 * Fo(a, k), s.frequency_band_hz);
      for (int k = 0; k < nrw; ++k)
        soft(rs * (Fo(a, k + s.rocof_window_steps) - Fo(a, k)), s.rocof_limit_hz_per_s);
      for (int k = 0; k < Om; ++k) {
        soft(Mo(a, k), sched_bound(j));
        P.lower(row) = -s.p_star - Mo(a, k);
        P.upper(row++) = 1.0 - s.p_star - Mo(a, k);
      }
    }
    for (int a = 0; a < nl; ++a)
      for (int k = 1; k <= Om; ++k) soft(To(a, k), s.tie_limit_pu);
    for (int t = 0; t < nd; ++t) {
      P.lower(row) = -s.slew_pu_per_step;
      P.upper(row++) = s.slew_pu_per_step;
    }
    for (int j = nd; j < lc.nv; ++j) {
      P.lower(row) = 0.0;
      P.upper(row++) = kInf;
    }
    // First the dual method from the warm set (the last answer's active rows), which ends in a
    // few iterations where the active set changes little; where it has not ended within
    // kDualFirstIterations, the primal method from the iterate (which meets every row: its
    // moves meet the hard rows, and its slacks are made the smallest that meet the soft ones).
    // The dual method from a start far from the answer adds and drops the same slew rows many
    // times over (the mesh: up to 8705 iterations at N = 25; docs/controller.md, "The local
    // QPs' solver"); the primal method needs about as many as the active set changes by. The
    // solver ends on a scan of every row (primal feasible to the tolerance) and checks its
    // stationarity (a miss is numerical_error); a warm-started answer that misses is solved
    // again from the unconstrained start.
    qp::QpSettings first_try = qs;
    first_try.max_iterations = std::min(qs.max_iterations, kDualFirstIterations);
    lc.result = lc.solver->solve(P, first_try, &lc.warm);
    if (lc.result.status == qp::QpStatus::kMaxIterations && qs.max_iterations > kDualFirstIterations) {
      const int spent = lc.result.iterations;
      qp::QpSettings rest = qs;
      rest.max_iterations = qs.max_iterations - spent;
      lc.result = lc.solver->solve_from(P, rest, start_point(lc, Dv), &lc.warm);
      lc.result.iterations += spent;
      if (lc.result.finished_by_primal) ++lc.primal_solves;
    }
    if (lc.result.status == qp::QpStatus::kNumericalError && !lc.warm.rows.empty()) {
      ++lc.cold_restarts;
      const int spent = lc.result.iterations;
      lc.result = lc.solver->solve(P, qs, nullptr);
      lc.result.iterations += spent;
    }
    if (lc.result.status == qp::QpStatus::kSolved && lc.result.x.allFinite())
      lc.warm = lc.result.active;
    else
      lc.warm = qp::ActiveSet{};
    lc.time_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // The coordinator's polish (distributed_polish.hpp) from the iterations' best answer; kept
  // when it meets the hard rows and does not raise J by more than the local QPs' noise floor
  // (the iterations' J carries their rows' tolerance).
  void polish(const Trajectories& free, Eigen::MatrixXd& D, Trajectories& tr, Eigen::VectorXd& e,
              double& J, double noise_floor, DistributedResult& r) {
    r.polish_tried = true;
    if (!polisher) {
      polisher = std::make_unique<ActiveSetPolish>(d, s, group_bound.tail(N), f0, hard_tol);
    }
    const PolishResult p = polisher->polish(free.F, free.M, free.T, D, e, s.coordination.polish_rounds);
    r.polish_rounds = p.rounds;
    if (!p.solved) {
      r.polish_note = p.why;
      return;
    }
    Trajectories tp;
    trajectories(free, p.moves, tp);
    const Eigen::VectorXd ep = min_slacks(tp);
    const double Jp = objective(free, tp, p.moves, ep);
    if (!(headroom_violation(tp) <= hard_tol) ||
        !(p.moves.cwiseAbs().maxCoeff() <= s.slew_pu_per_step + hard_tol) || !(Jp <= J + noise_floor)) {
      r.polish_note = "its answer broke a hard row or raised J from " + format_number(J) + " to " +
                      format_number(Jp);
      return;
    }
    r.polished = true;
    D = p.moves;
    tr = std::move(tp);
    e = ep;
    J = Jp;
  }

  DistributedResult solve(const Eigen::VectorXd& p, int shift, int max_it, const Eigen::MatrixXd* start,
                          bool evaluate_only = false) {
    const auto t_begin = std::chrono::steady_clock::now();
    const Eigen::Index nxi = pm.Phi.rows();
    if (p.size() != nxi + 2 * N)
      throw InputError("distributed MPC: parameter vector has " + std::to_string(p.size()) +
                       " entries; expected " + std::to_string(nxi + 2 * N));
    if (max_it < 1) max_it = s.coordination.max_iterations;
    // Free response.
    Trajectories free{Eigen::MatrixXd(N, Om + 1), Eigen::MatrixXd(N, Om), Eigen::MatrixXd(L, Om + 1)};
    {
      Eigen::VectorXd xi = p.head(nxi);
      const Eigen::VectorXd forcing = pm.Gamma_u * p.tail(N) + pm.Gamma_d * p.segment(nxi, N);
      Eigen::VectorXd next;
      for (int k = 0; k <= Om; ++k) {
        free.F.col(k) = pm.C_f * xi;
        free.T.col(k) = pm.C_t * xi;
        if (k < Om) {
          free.M.col(k) = p.tail(N) + pm.C_nu * xi;
          next.noalias() = pm.Phi * xi;
          xi = next + forcing;
        }
      }
    }
    DistributedResult r;
    // The first iterate: the given start, the last answer shifted, or zero moves.
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(N, Om);
    Trajectories tr;
    if (start) {
      D = *start;
    } else if (last_moves.size() && shift >= 0 && shift < Om) {
      D.leftCols(Om - shift) = last_moves.rightCols(Om - shift);
    }
    trajectories(free, D, tr);
    if (!start && headroom_violation(tr) > hard_tol && !D.isZero(0.0)) {
      D.setZero();
      trajectories(free, D, tr);
    }
    r.start_feasible = headroom_violation(tr) <= hard_tol;
    Eigen::VectorXd e = min_slacks(tr);
    double J = objective(free, tr, D, e);
    r.objective_by_iteration.push_back(J);
    if (evaluate_only) {
      r.moves = D;
      r.slacks = e;
      r.objective = J;
      return r;
    }
    for (Local& lc : local) {
      lc.time_s = 0.0;
      lc.primal_solves = 0;
    }
    const double alpha = 1.0 / std::max(1, d.num_colours);
    const Trajectories zero{Eigen::MatrixXd::Zero(N, Om + 1), Eigen::MatrixXd::Zero(N, Om),
                            Eigen::MatrixXd::Zero(L, Om + 1)};
    const double noise_floor =
        std::max({s.eta_frequency, s.eta_rocof, s.eta_tie, s.eta_scheduled}) * qs.feasibility_tolerance;
    double best_J = J;
    int stale = 0;
    Eigen::MatrixXd best_D = D;
    Trajectories best_tr = tr;
    Eigen::VectorXd best_e = e;
    int failures = 0;
    std::string failure;
    bool stopped_early = false;  // converged or stalled, not at the cap
    for (int it = 0; it < max_it; ++it) {
      // Every region's local QP at the iterate, in parallel (each writes only its own Local).
      parallel_for(N, threads, [&](int i) { solve_local(i, D, tr); });
      // The direction Σ_i (x_i − x) (slacks are re-minimised below: they follow the moves).
      Eigen::MatrixXd dir = Eigen::MatrixXd::Zero(N, Om);
      for (int i = 0; i < N; ++i) {
        const Local& lc = local[static_cast<std::size_t>(i)];
        r.qp_iterations_max = std::max(r.qp_iterations_max, lc.result.iterations);
        r.qp_iterations_total += lc.result.iterations;
        ++r.local_solves;
        if (lc.result.status != qp::QpStatus::kSolved || !lc.result.x.allFinite()) {
          if (failures++ == 0)
            failure = "region " + std::to_string(i) + "'s local QP ended " +
                      qp::to_string(lc.result.status) + " after " +
                      std::to_string(lc.result.iterations) + " iterations at coordination iteration " +
                      std::to_string(it + 1) + (lc.result.message.empty() ? "" : " (" + lc.result.message + ")");
          continue;  // its block keeps the iterate
        }
        for (int m = 0; m < lc.nm; ++m) {
          const int v = lc.movers[static_cast<std::size_t>(m)];
          dir.row(v) += lc.result.x.segment(m * Om, Om).transpose() - D.row(v);
        }
      }
      // The step along it: the convex combination's 1/χ, or a longer one (2/χ, 4/χ, ... up to
      // 1) when it meets the hard rows (headroom, slew) and lowers J more. The trajectories are
      // linear in the moves, so each candidate costs a sum and the slacks' maxima.
      Trajectories step_tr;
      trajectories(zero, dir, step_tr);
      Eigen::MatrixXd Dn;
      Trajectories trn;
      Eigen::VectorXd en;
      double Jn = kInf;
      // A longer step may not break the hard rows by more than the convex combination does
      // (which meets them to the local QPs' tolerance): slews and headroom carry multipliers
      // up to eta's size, and a breach of 1e-8 would buy J an unearned 1e-2.
      double headroom_limit = 0.0, slew_limit = 0.0;
      for (double a = alpha;; a = std::min(1.0, 2.0 * a)) {
        Trajectories tc{tr.F + a * step_tr.F, tr.M + a * step_tr.M, tr.T + a * step_tr.T};
        Eigen::MatrixXd Dc = D + a * dir;
        const bool guaranteed = a == alpha;
        const double hv = headroom_violation(tc), sv = Dc.cwiseAbs().maxCoeff();
        if (guaranteed) {
          headroom_limit = std::max(0.0, hv);
          slew_limit = std::max(s.slew_pu_per_step, sv);
        }
        if (guaranteed || (hv <= headroom_limit && sv <= slew_limit)) {
          Eigen::VectorXd ec = min_slacks(tc);
          const double Jc = objective(free, tc, Dc, ec);
          if (guaranteed || Jc < Jn) {
            Jn = Jc;
            Dn = std::move(Dc);
            trn = std::move(tc);
            en = std::move(ec);
          }
        }
        if (a >= 1.0) break;
      }
      r.coordination_iterations = it + 1;
      const double decrease = J - Jn;
      const double step = (Dn - D).cwiseAbs().maxCoeff();
      if (failures) break;
      // The combination lowers J in exact arithmetic. The local QPs meet their rows only to
      // feasibility_tolerance, and a row of a slack costing eta per unit, off by that much,
      // moves J by up to eta × tolerance (the noise floor): a step that raises J by less is
      // taken (the iterates go on converging under the noise) but never returned unless it is
      // the best; one that raises J by more is not taken and ends the iterations.
      if (!(decrease > -noise_floor)) {
        stopped_early = true;
        break;
      }
      D = std::move(Dn);
      tr = std::move(trn);
      e = en;
      J = Jn;
      r.objective_by_iteration.push_back(J);
      const double resolution = s.coordination.tolerance * std::max(1.0, std::abs(J));
      stale = J < best_J - resolution ? 0 : stale + 1;
      if (J < best_J) {
        best_J = J;
        best_D = D;
        best_tr = tr;
        best_e = e;
      }
      // Converged: the moves stand still, or J fell by less than the tolerance; or wandering
      // under the noise floor: no new best by more than the tolerance for a while.
      if (step <= s.coordination.tolerance * std::max(1.0, D.cwiseAbs().maxCoeff()) ||
          (decrease >= 0.0 && decrease <= resolution) || stale >= kStaleIterations) {
        stopped_early = true;
        break;
      }
    }
    D = std::move(best_D);
    tr = std::move(best_tr);
    e = std::move(best_e);
    J = best_J;
    if (s.coordination.polish && stopped_early && !failures && coupled_rows_bind(tr)) {
      const int variables = N * Om + 3 * N + L;
      if (variables <= s.coordination.polish_max_variables)
        polish(free, D, tr, e, J, noise_floor, r);
      else
        r.polish_note = "not run: the whole problem has " + std::to_string(variables) +
                        " variables, above coordination.polish_max_variables (" +
                        std::to_string(s.coordination.polish_max_variables) + ")";
    }
    for (const Local& lc : local) {
      r.area_solve_time_max_s = std::max(r.area_solve_time_max_s, lc.time_s);
      r.local_primal_finishes += lc.primal_solves;
    }
    r.moves = D;
    r.slacks = e;
    r.objective = J;
    const double hv = headroom_violation(tr);
    r.primal_residual = std::max(0.0, hv);
    for (const Local& lc : local) r.dual_residual = std::max(r.dual_residual, lc.result.dual_residual);
    if (failures) {
      r.status = local[0].result.status == qp::QpStatus::kSolved ? qp::QpStatus::kNumericalError
                                                                : local[0].result.status;
      for (const Local& lc : local)
        if (lc.result.status != qp::QpStatus::kSolved) r.status = lc.result.status;
      r.message = failure + (failures > 1 ? " (and " + std::to_string(failures - 1) + " more)" : "");
    } else if (hv > hard_tol) {
      r.status = qp::QpStatus::kInfeasible;
      r.message = "no move plan meets the headroom rows: the largest violation is " +
                  format_number(hv) + " pu";
    } else if (!D.allFinite() || !std::isfinite(J)) {
      r.status = qp::QpStatus::kNumericalError;
      r.message = "the iterate is not finite";
    }
    if (r.status == qp::QpStatus::kSolved) last_moves = D;
    r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
    return r;
  }
};

DistributedSolver::DistributedSolver(const DistributedQp& d, const PredictionModel& model,
                                     const MpcSettings& settings,
                                     const std::vector<double>& ibr_share, double f0_hz,
                                     const qp::QpSettings& qp_settings, int threads)
    : impl_(new Impl(d, model, settings, ibr_share, f0_hz, qp_settings, threads)) {}

DistributedSolver::~DistributedSolver() { delete impl_; }

DistributedResult DistributedSolver::solve(const Eigen::VectorXd& p, int shift, int max_iterations,
                                           const Eigen::MatrixXd* start) {
  return impl_->solve(p, shift, max_iterations, start);
}

double DistributedSolver::objective(const Eigen::VectorXd& p, const Eigen::MatrixXd& moves) {
  Eigen::MatrixXd start = moves;
  return impl_->solve(p, 0, 0, &start, true).objective;
}

void DistributedSolver::reset() { impl_->last_moves.resize(0, 0); }

}  // namespace ffr::mpc
