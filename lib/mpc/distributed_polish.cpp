#include "mpc/distributed_polish.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_set>
#include <vector>

#include "io/errors.hpp"

namespace ffr::mpc {
// Not in an anonymous namespace: Impl's lambdas capture these (the class is ffr::mpc's own).
namespace polish_detail {

using SpMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Triplet = Eigen::Triplet<double>;

// The working set's dense columns P⁻¹e (rows x variables) are held up to this many entries.
constexpr double kMaxWorkingEntries = 2e7;

// The kinds of rows, in the order of the local QPs' (docs/controller.md).
enum Kind : int { kFreq = 0, kRocof, kSched, kTie, kHeadroom, kSlew, kSlackSign };

struct Row {
  int kind, a, k, side;  // a: region, line or slack index; side +1: upper, −1: lower
};

}  // namespace polish_detail

using namespace polish_detail;

struct ActiveSetPolish::Impl {
  const DistributedQp& d;
  MpcSettings s;
  Eigen::VectorXd sched;
  double f0, feas, rs;
  int N, L, Om, nrw, nx, nz;
  SpMat gf, gm, gt;  // (N (Ω+1)) x nx, (N Ω) x nx, (L (Ω+1)) x nx
  Eigen::LLT<Eigen::MatrixXd> llt;  // P's factor (dense: the reach makes P mostly full)
  Eigen::VectorXd solve_p(const Eigen::VectorXd& v) const { return llt.solve(v); }
  Eigen::VectorXd qf;  // per row of gf: the frequency weight (0 at k = 0)
  std::string unavailable;  // why the polish cannot run (empty: it can)

  Impl(const DistributedQp& dq, const MpcSettings& settings, const Eigen::VectorXd& sb, double f0_hz,
       double feasibility)
      : d(dq), s(settings), sched(sb), f0(f0_hz), feas(feasibility) {
    N = d.num_regions;
    L = d.num_lines;
    Om = d.horizon_steps;
    nrw = Om - s.rocof_window_steps + 1;
    rs = f0 / (s.rocof_window_steps * s.dt_s);
    nx = N * Om;
    nz = nx + 3 * N + L;
    if (nz > kMaxPolishVariables) {
      unavailable = "the whole problem has " + std::to_string(nz) + " variables, above the polish's limit of " +
                    std::to_string(kMaxPolishVariables);
      return;
    }
    std::vector<Triplet> tf, tm, tt;
    for (int i = 0; i < N; ++i) {
      const RegionBlock& b = d.blocks[static_cast<std::size_t>(i)];
      for (std::size_t a = 0; a < b.regions.size(); ++a) {
        const int j = b.regions[a];
        const Eigen::Index r = static_cast<Eigen::Index>(a);
        for (int k = 0; k <= Om; ++k)
          for (int t = 0; t < k; ++t) tf.emplace_back(j * (Om + 1) + k, i * Om + t, b.f(r, k - t));
        for (int k = 0; k < Om; ++k)
          for (int t = 0; t <= k; ++t) {
            const double v = (k > t ? b.nu(r, k - t) : 0.0) + (j == i ? 1.0 : 0.0);
            if (v != 0.0) tm.emplace_back(j * Om + k, i * Om + t, v);
          }
      }
      for (std::size_t a = 0; a < b.lines.size(); ++a)
        for (int k = 1; k <= Om; ++k)
          for (int t = 0; t < k; ++t)
            tt.emplace_back(b.lines[a] * (Om + 1) + k, i * Om + t,
                            b.tie(static_cast<Eigen::Index>(a), k - t));
    }
    gf.resize(N * (Om + 1), nx);
    gf.setFromTriplets(tf.begin(), tf.end());
    gm.resize(N * Om, nx);
    gm.setFromTriplets(tm.begin(), tm.end());
    gt.resize(L * (Om + 1), nx);
    gt.setFromTriplets(tt.begin(), tt.end());
    qf = Eigen::VectorXd::Zero(N * (Om + 1));
    for (int j = 0; j < N; ++j)
      qf.segment(j * (Om + 1) + 1, Om).setConstant(s.q_diag[static_cast<std::size_t>(j)]);
    // P = 2 G_fᵀ Q G_f + 2 R on the moves, 2 w on the slacks.
    const Eigen::SparseMatrix<double> gfc = gf;
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nz, nz);
    P.topLeftCorner(nx, nx) = Eigen::MatrixXd(2.0 * (gfc.transpose() * qf.asDiagonal() * gfc));
    for (int i = 0; i < N; ++i)
      for (int t = 0; t < Om; ++t) P(i * Om + t, i * Om + t) += 2.0 * s.r_diag[static_cast<std::size_t>(i)];
    for (int g = nx; g < nz; ++g) P(g, g) = 2.0 * s.slack_quadratic_weight;
    llt.compute(P);
    if (llt.info() != Eigen::Success) unavailable = "the whole problem's Hessian could not be factorised";
  }

  // Slack index (into z) of a soft row's group.
  int slack_of(const Row& r) const {
    switch (r.kind) {
      case kFreq: return nx + r.a;
      case kRocof: return nx + N + r.a;
      case kTie: return nx + 2 * N + r.a;
      case kSched: return nx + 2 * N + L + r.a;
      default: return -1;
    }
  }
  double bound_of(const Row& r) const {
    switch (r.kind) {
      case kFreq: return s.frequency_band_hz;
      case kRocof: return s.rocof_limit_hz_per_s;
      case kTie: return s.tie_limit_pu;
      case kSched: return sched(r.a);
      case kHeadroom: return r.side > 0 ? 1.0 - s.p_star : s.p_star;
      case kSlew: return s.slew_pu_per_step;
      default: return 0.0;
    }
  }
  std::int64_t key(const Row& r) const {
    return ((static_cast<std::int64_t>(r.kind) * (N + L + nz + 1) + r.a) * (Om + 2) + r.k) * 2 +
           (r.side > 0 ? 1 : 0);
  }

  // The row as e·z <= h: e's entries (index, value) and h, from the free response.
  void row_form(const Row& r, const Eigen::MatrixXd& ff, const Eigen::MatrixXd& fm,
                const Eigen::MatrixXd& ft, std::vector<std::pair<int, double>>& e, double& h) const {
    e.clear();
    auto add_row = [&](const SpMat& G, int row, double scale) {
      for (SpMat::InnerIterator it(G, row); it; ++it) e.emplace_back(static_cast<int>(it.col()), scale * it.value());
    };
    const double sd = r.side;
    switch (r.kind) {
      case kFreq:
        add_row(gf, r.a * (Om + 1) + r.k, sd * f0);
        h = s.frequency_band_hz - sd * f0 * ff(r.a, r.k);
        break;
      case kRocof: {
        const int w = s.rocof_window_steps;
        add_row(gf, r.a * (Om + 1) + r.k + w, sd * rs);
        add_row(gf, r.a * (Om + 1) + r.k, -sd * rs);
        h = s.rocof_limit_hz_per_s - sd * rs * (ff(r.a, r.k + w) - ff(r.a, r.k));
        break;
      }
      case kSched:
        add_row(gm, r.a * Om + r.k, sd);
        h = sched(r.a) - sd * fm(r.a, r.k);
        break;
      case kTie:
        add_row(gt, r.a * (Om + 1) + r.k, sd);
        h = s.tie_limit_pu - sd * ft(r.a, r.k);
        break;
      case kHeadroom:
        add_row(gm, r.a * Om + r.k, sd);
        h = bound_of(r) - sd * fm(r.a, r.k);
        break;
      case kSlew:
        e.emplace_back(r.a * Om + r.k, sd);
        h = s.slew_pu_per_step;
        break;
      case kSlackSign:
        e.emplace_back(r.a, -1.0);
        h = 0.0;
        break;
      default:
        break;
    }
    const int g = slack_of(r);
    if (g >= 0) e.emplace_back(g, -1.0);
  }

  // Every row's excess e·z − h at z (trajectories F, M, T in full), calling fn(row, excess).
  template <class Fn>
  void scan(const Eigen::VectorXd& z, const Eigen::MatrixXd& F, const Eigen::MatrixXd& M,
            const Eigen::MatrixXd& T, Fn&& fn) const {
    for (int j = 0; j < N; ++j) {
      const double ef = z(nx + j), er = z(nx + N + j), eu = z(nx + 2 * N + L + j);
      for (int side : {1, -1}) {
        for (int k = 1; k <= Om; ++k) fn(Row{kFreq, j, k, side}, side * f0 * F(j, k) - ef - s.frequency_band_hz);
        for (int k = 0; k < nrw; ++k)
          fn(Row{kRocof, j, k, side},
             side * rs * (F(j, k + s.rocof_window_steps) - F(j, k)) - er - s.rocof_limit_hz_per_s);
        for (int k = 0; k < Om; ++k) {
          fn(Row{kSched, j, k, side}, side * M(j, k) - eu - sched(j));
          fn(Row{kHeadroom, j, k, side}, side * M(j, k) - (side > 0 ? 1.0 - s.p_star : s.p_star));
        }
      }
    }
    for (int l = 0; l < L; ++l) {
      const double et = z(nx + 2 * N + l);
      for (int side : {1, -1})
        for (int k = 1; k <= Om; ++k) fn(Row{kTie, l, k, side}, side * T(l, k) - et - s.tie_limit_pu);
    }
    for (int i = 0; i < nx; ++i)
      for (int side : {1, -1}) fn(Row{kSlew, i / Om, i % Om, side}, side * z(i) - s.slew_pu_per_step);
    for (int g = nx; g < nz; ++g) fn(Row{kSlackSign, g, 0, 1}, -z(g));
  }

  void trajectories(const Eigen::VectorXd& z, const Eigen::MatrixXd& ff, const Eigen::MatrixXd& fm,
                    const Eigen::MatrixXd& ft, Eigen::MatrixXd& F, Eigen::MatrixXd& M,
                    Eigen::MatrixXd& T) const {
    const Eigen::VectorXd x = z.head(nx);
    const Eigen::VectorXd fx = gf * x, mx = gm * x, tx = gt * x;
    F = ff + Eigen::Map<const Eigen::MatrixXd>(fx.data(), Om + 1, N).transpose();
    M = fm + Eigen::Map<const Eigen::MatrixXd>(mx.data(), Om, N).transpose();
    T = ft + Eigen::Map<const Eigen::MatrixXd>(tx.data(), Om + 1, L).transpose();
  }

  PolishResult polish(const Eigen::MatrixXd& ff, const Eigen::MatrixXd& fm, const Eigen::MatrixXd& ft,
                      const Eigen::MatrixXd& D, const Eigen::VectorXd& slacks, int max_rounds) {
    PolishResult out;
    if (!unavailable.empty()) {
      out.why = unavailable;
      return out;
    }
    // z at the iterations' answer: the moves and their smallest slacks.
    Eigen::VectorXd z(nz);
    for (int i = 0; i < N; ++i) z.segment(i * Om, Om) = D.row(i).transpose();
    z.tail(nz - nx) = slacks;
    Eigen::MatrixXd F, M, T;
    trajectories(z, ff, fm, ft, F, M, T);
    // The first working set: the rows at their bounds (to the feasibility tolerance) at the
    // iterations' answer, so that the answer lies on it and every step keeps the working set's
    // rows where they are; rows nearly at their bounds join through the ratio test.
    std::vector<Row> active;
    std::unordered_set<std::int64_t> in;
    scan(z, F, M, T, [&](const Row& r, double excess) {
      if (excess >= -feas) {
        active.push_back(r);
        in.insert(key(r));
      }
    });
    // The linear term (the free response's frequency cost) and the unconstrained optimum.
    Eigen::VectorXd q = Eigen::VectorXd::Zero(nz);
    {
      Eigen::VectorXd ffv(N * (Om + 1));
      for (int j = 0; j < N; ++j) ffv.segment(j * (Om + 1), Om + 1) = ff.row(j).transpose();
      q.head(nx) = 2.0 * (gf.transpose() * qf.cwiseProduct(ffv));
      q.segment(nx, N).setConstant(s.eta_frequency);
      q.segment(nx + N, N).setConstant(s.eta_rocof);
      q.segment(nx + 2 * N, L).setConstant(s.eta_tie);
      q.segment(nx + 2 * N + L, N).setConstant(s.eta_scheduled);
    }
    const Eigen::VectorXd z0 = -solve_p(q);
    if (!z0.allFinite()) {
      out.why = "the unconstrained optimum is not finite";
      return out;
    }
    // The primal active-set method (Nocedal and Wright, Numerical Optimization, algorithm
    // 16.3): from the feasible answer, a step towards the optimum of the working set's rows
    // held as equalities, cut at the first row it would break (which joins the set); at that
    // optimum, the row with the most negative multiplier leaves, or, with none, the KKT
    // conditions hold. Every point meets every row to the tolerance, and J does not rise
    // beyond what moving the first working set's rows the tolerance onto their bounds costs.
    // The working set's rows (e sparse, h), their columns P⁻¹e and S = E P⁻¹ Eᵀ, kept up to
    // date as rows join and leave (S_ab = e_a · P⁻¹ e_b).
    std::vector<std::vector<std::pair<int, double>>> erow;
    std::vector<double> hrow;
    std::vector<Eigen::VectorXd> ycol;
    Eigen::MatrixXd S(0, 0);
    auto dot = [](const std::vector<std::pair<int, double>>& e, const Eigen::VectorXd& v) {
      double x = 0.0;
      for (const auto& [idx, val] : e) x += val * v(idx);
      return x;
    };
    Eigen::VectorXd dense(nz);
    auto join = [&](const Row& r) {
      erow.emplace_back();
      hrow.push_back(0.0);
      row_form(r, ff, fm, ft, erow.back(), hrow.back());
      dense.setZero();
      for (const auto& [idx, val] : erow.back()) dense(idx) += val;
      ycol.push_back(solve_p(dense));
      const Eigen::Index m = static_cast<Eigen::Index>(erow.size());
      S.conservativeResize(m, m);
      for (Eigen::Index c = 0; c < m; ++c) {
        S(c, m - 1) = dot(erow[static_cast<std::size_t>(c)], ycol.back());
        S(m - 1, c) = S(c, m - 1);
      }
    };
    auto leave = [&](Eigen::Index c) {
      const Eigen::Index m = static_cast<Eigen::Index>(erow.size());
      erow.erase(erow.begin() + c);
      hrow.erase(hrow.begin() + c);
      ycol.erase(ycol.begin() + c);
      Eigen::MatrixXd T2(m - 1, m - 1);
      for (Eigen::Index a = 0, ra = 0; a < m; ++a) {
        if (a == c) continue;
        for (Eigen::Index b = 0, cb = 0; b < m; ++b) {
          if (b == c) continue;
          T2(ra, cb++) = S(a, b);
        }
        ++ra;
      }
      S = std::move(T2);
    };
    // More rows than variables cannot be independent (S would be singular).
    auto too_many = [&](std::size_t m) {
      return static_cast<double>(m) * nz > kMaxWorkingEntries || m > static_cast<std::size_t>(nz);
    };
    if (too_many(active.size())) {
      out.why = "the working set has " + std::to_string(active.size()) + " rows, above the polish's limit of " +
                format_number(kMaxWorkingEntries / nz);
      return out;
    }
    for (const Row& r : active) join(r);
    Eigen::MatrixXd Fn, Mn, Tn;
    std::vector<double> excess_now;
    for (int round = 0; round < max_rounds; ++round) {
      out.rounds = round + 1;
      const Eigen::Index m = static_cast<Eigen::Index>(active.size());
      Eigen::VectorXd lambda = Eigen::VectorXd::Zero(m);
      Eigen::VectorXd target = z0;
      if (m > 0) {
        Eigen::VectorXd rhs(m);
        for (Eigen::Index c = 0; c < m; ++c) rhs(c) = dot(erow[static_cast<std::size_t>(c)], z0) - hrow[static_cast<std::size_t>(c)];
        // Dependent rows (ties that coincide) make S singular; the minimum-norm multipliers
        // then still give the unique point.
        Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
        lambda = ldlt.solve(rhs);
        if (ldlt.info() != Eigen::Success || !lambda.allFinite() ||
            (S * lambda - rhs).norm() > 1e-9 * std::max(1.0, rhs.norm()))
          lambda = S.completeOrthogonalDecomposition().solve(rhs);
        for (Eigen::Index c = 0; c < m; ++c) target.noalias() -= lambda(c) * ycol[static_cast<std::size_t>(c)];
        double eq = 0.0;
        for (Eigen::Index c = 0; c < m; ++c)
          eq = std::max(eq, std::abs(dot(erow[static_cast<std::size_t>(c)], target) - hrow[static_cast<std::size_t>(c)]));
        if (!(eq <= feas)) {
          out.why = "the working set's rows are inconsistent (off by " + format_number(eq) + ")";
          out.active_rows = static_cast<int>(m);
          return out;
        }
      }
      if (!target.allFinite()) {
        out.why = "the working set's optimum is not finite";
        return out;
      }
      out.active_rows = static_cast<int>(m);
      // The step z → target, cut at the first row outside the set it would break.
      trajectories(target, ff, fm, ft, Fn, Mn, Tn);
      excess_now.clear();
      scan(z, F, M, T, [&](const Row&, double x) { excess_now.push_back(x); });
      // (A row inside its tolerance but past its bound counts as at it.)
      double alpha = 1.0;
      bool blocked = false;
      Row blocking{};
      std::size_t n_row = 0;
      scan(target, Fn, Mn, Tn, [&](const Row& r, double x1) {
        // A row blocks only when the target breaks it beyond the tolerance (a row just dropped,
        // at its bound to round-off, would otherwise block at once and cycle).
        const double x0 = std::min(0.0, excess_now[n_row++]);
        if (x1 <= feas || in.count(key(r))) return;
        const double a = -x0 / (x1 - x0);
        if (a < alpha) {
          alpha = a;
          blocked = true;
          blocking = r;
        }
      });
      z += alpha * (target - z);
      trajectories(z, ff, fm, ft, F, M, T);
      if (blocked) {
        if (too_many(active.size() + 1)) {
          out.why = "the working set would pass the polish's limit of " +
                    format_number(kMaxWorkingEntries / nz) + " rows";
          return out;
        }
        active.push_back(blocking);
        in.insert(key(blocking));
        join(blocking);
        continue;
      }
      // At the working set's optimum: the signs (λ >= 0, to round-off of the largest). Not
      // looser: the slacks' multipliers are eta's size (1e6), and a row kept with a multiplier
      // of −1e-9 of that (−1e-3) holds a move up to λ / (2 r) = 5e-4 pu from the optimum
      // (ring-8 s7 at t = 2 s once stopped there; the agreement test asks 1e-5 pu).
      const double lam_tol = 1e-12 * std::max(1.0, m > 0 ? lambda.cwiseAbs().maxCoeff() : 0.0);
      Eigen::Index leaving = -1;
      for (Eigen::Index c = 0; c < m; ++c)
        if (lambda(c) < -lam_tol && (leaving < 0 || lambda(c) < lambda(leaving))) leaving = c;
      if (leaving < 0) {
        out.solved = true;
        out.moves.resize(N, Om);
        for (int i = 0; i < N; ++i) out.moves.row(i) = z.segment(i * Om, Om).transpose();
        return out;
      }
      in.erase(key(active[static_cast<std::size_t>(leaving)]));
      active.erase(active.begin() + leaving);
      leave(leaving);
    }
    out.why = "no active set met the KKT conditions in " + std::to_string(max_rounds) + " rounds";
    return out;
  }
};

ActiveSetPolish::ActiveSetPolish(const DistributedQp& d, const MpcSettings& s,
                                 const Eigen::VectorXd& sched_bound, double f0_hz, double feasibility)
    : impl_(std::make_unique<Impl>(d, s, sched_bound, f0_hz, feasibility)) {}

ActiveSetPolish::~ActiveSetPolish() = default;

PolishResult ActiveSetPolish::polish(const Eigen::MatrixXd& free_f, const Eigen::MatrixXd& free_m,
                                     const Eigen::MatrixXd& free_t, const Eigen::MatrixXd& moves,
                                     const Eigen::VectorXd& slacks, int max_rounds) {
  if (slacks.size() != 3 * impl_->N + impl_->L)
    throw std::logic_error("polish: the slacks do not match the problem");
  return impl_->polish(free_f, free_m, free_t, moves, slacks, max_rounds);
}



}  // namespace ffr::mpc
