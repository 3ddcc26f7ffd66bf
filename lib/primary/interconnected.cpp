#include "primary/interconnected.hpp"

#include <cmath>
#include <complex>

#include <nlopt.h>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"

namespace ffr::primary {
namespace {

using Cplx = std::complex<double>;
constexpr double kStepIc = 1e-30;  // complex step
template <class S>
using MatIc = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

double re_ic(double v) { return v; }
double re_ic(Cplx v) { return v.real(); }

// F of ξ = [x; z_1..z_N; c_1..c_N] (size n + 3N): the closed primary loop of every region, and
// the incidents as constant states (column n + 2N + k holds B_d e_k ΔP_k).
template <class S>
MatIc<S> build_full(const InterconnectedProblem& p, const std::vector<std::array<S, 4>>& th) {
  const int n = static_cast<int>(p.A.rows()), N = static_cast<int>(p.B_ibr.cols());
  const int M = n + 3 * N;
  MatIc<S> F = MatIc<S>::Zero(M, M);
  F.topLeftCorner(n, n) = p.A.cast<S>();
  for (int i = 0; i < N; ++i) {
    const auto& t = th[static_cast<std::size_t>(i)];
    const PrimaryBlock<S> b = primary_block(t[0], t[1], t[2], t[3], p.converter);
    const int z = n + 2 * i, f = p.frequency_state[static_cast<std::size_t>(i)];
    for (int r = 0; r < n; ++r) {  // B_ibr e_i u_i, u_i = C z_i - D Δf_i
      const double bi = p.B_ibr(r, i);
      if (bi == 0.0) continue;
      F(r, f) -= S(bi) * b.D;
      F(r, z) += S(bi) * b.C(0);
      F(r, z + 1) += S(bi) * b.C(1);
    }
    F.block(z, z, 2, 2) = b.A;
    F.block(z, f, 2, 1) = -b.B;
  }
  for (int k = 0; k < N; ++k) {
    F.block(0, n + 2 * N + k, n, 1) =
        (p.B_disturbance.col(k) * p.incident_pu[static_cast<std::size_t>(k)]).cast<S>();
  }
  return F;
}

template <class S>
std::vector<std::array<S, 4>> stacked(const std::vector<PrimaryParameters>& theta) {
  std::vector<std::array<S, 4>> t;
  for (const auto& q : theta) t.push_back({S(q.h_c), S(q.d_c), S(q.kbar_d), S(q.gamma)});
  return t;
}

void check_sizes(const InterconnectedProblem& p, const std::vector<PrimaryParameters>& theta) {
  if (theta.size() != static_cast<std::size_t>(p.B_ibr.cols()) ||
      p.incident_pu.size() != theta.size()) {
    throw InputError("interconnected_nadirs: " + std::to_string(theta.size()) +
                     " parameter sets for " + std::to_string(p.B_ibr.cols()) + " regions");
  }
}

// Trajectories X[k] (M x steps+1) of every incident, the nadirs and their samples.
template <class S>
void trajectories(const InterconnectedProblem& p, const MatIc<S>& Phi, std::vector<MatIc<S>>& X,
                  MatIc<S>& nadir, Eigen::MatrixXi& sample) {
  const int N = static_cast<int>(p.B_ibr.cols()), M = static_cast<int>(Phi.rows());
  const long steps = std::lround(p.horizon_s / p.dt_s);
  X.assign(static_cast<std::size_t>(N), MatIc<S>(M, steps + 1));
  nadir = MatIc<S>::Zero(N, N);
  sample = Eigen::MatrixXi::Zero(N, N);
  for (int k = 0; k < N; ++k) {
    MatIc<S>& x = X[static_cast<std::size_t>(k)];
    x.col(0).setZero();
    x(M - N + k, 0) = S(1.0);
    for (long s = 1; s <= steps; ++s) {
      x.col(s).noalias() = Phi * x.col(s - 1);
      for (int j = 0; j < N; ++j) {
        const S y = x(p.frequency_state[static_cast<std::size_t>(j)], s) * S(p.f0_hz);
        if (re_ic(y) < re_ic(nadir(j, k))) {
          nadir(j, k) = y;
          sample(j, k) = static_cast<int>(s);
        }
      }
    }
  }
}

}  // namespace

InterconnectedProblem make_interconnected_problem(const model::Grid& grid,
                                                  const ConverterSettings& converter, double dt_s,
                                                  double horizon_s) {
  const model::Model m = model::build_model(grid);
  InterconnectedProblem p;
  p.A = m.A;
  p.B_disturbance = m.B_disturbance;
  p.B_ibr = m.B_ibr;
  for (const auto& r : m.regions) {
    p.frequency_state.push_back(r.frequency_state);
    p.region_names.push_back(r.name);
  }
  for (const auto& r : grid.regions) p.incident_pu.push_back(-r.dimensioning_incident_pu);
  p.f0_hz = m.f0_hz;
  p.dt_s = dt_s;
  p.horizon_s = horizon_s;
  p.converter = converter;
  return p;
}

Eigen::MatrixXd interconnected_nadirs(const InterconnectedProblem& p,
                                      const std::vector<PrimaryParameters>& theta,
                                      std::vector<Eigen::VectorXd>* gradient) {
  check_sizes(p, theta);
  const int N = static_cast<int>(theta.size());
  const Eigen::MatrixXd Ad = build_full(p, stacked<double>(theta)) * p.dt_s;
  const int M = static_cast<int>(Ad.rows());
  const Eigen::MatrixXd Phi = lti::expm(Ad);
  std::vector<Eigen::MatrixXd> X;
  Eigen::MatrixXd nadir;
  Eigen::MatrixXi sample;
  trajectories(p, Phi, X, nadir, sample);
  if (!gradient) return nadir;
  // dΦ_p = L(F dt, ∂F/∂θ_p dt) for every parameter p (complex step on the exponential).
  std::vector<Eigen::MatrixXd> dPhi(static_cast<std::size_t>(4 * N));
  for (int i = 0; i < N; ++i) {
    for (int q = 0; q < 4; ++q) {
      std::vector<std::array<Cplx, 4>> t = stacked<Cplx>(theta);
      t[static_cast<std::size_t>(i)][static_cast<std::size_t>(q)] += Cplx(0.0, kStepIc);
      const Eigen::MatrixXd dF = build_full(p, t).imag() / kStepIc;
      Eigen::MatrixXcd Z = Ad.cast<Cplx>();
      Z.imag() = dF * (p.dt_s * kStepIc);
      dPhi[static_cast<std::size_t>(4 * i + q)] = lti::expm(Z).imag() / kStepIc;
    }
  }
  gradient->assign(static_cast<std::size_t>(N * N), Eigen::VectorXd::Zero(4 * N));
  for (int j = 0; j < N; ++j) {
    const int smax = sample.row(j).maxCoeff();
    if (smax == 0) continue;
    Eigen::MatrixXd L(M, smax);  // column i: (Φᵀ)^i c_j
    L.col(0).setZero();
    L(p.frequency_state[static_cast<std::size_t>(j)], 0) = p.f0_hz;
    for (int i = 1; i < smax; ++i) L.col(i).noalias() = Phi.transpose() * L.col(i - 1);
    for (int k = 0; k < N; ++k) {
      const int s = sample(j, k);
      if (s == 0) continue;
      const Eigen::MatrixXd W = L.leftCols(s) * X[static_cast<std::size_t>(k)]
                                                    .leftCols(s)
                                                    .rowwise()
                                                    .reverse()
                                                    .transpose();
      Eigen::VectorXd& g = (*gradient)[static_cast<std::size_t>(j + N * k)];
      for (int q = 0; q < 4 * N; ++q) g(q) = W.cwiseProduct(dPhi[static_cast<std::size_t>(q)]).sum();
    }
  }
  return nadir;
}

Eigen::MatrixXd interconnected_nadirs_complex_step(const InterconnectedProblem& p,
                                                   const std::vector<PrimaryParameters>& theta,
                                                   std::vector<Eigen::VectorXd>& gradient) {
  check_sizes(p, theta);
  const int N = static_cast<int>(theta.size());
  gradient.assign(static_cast<std::size_t>(N * N), Eigen::VectorXd::Zero(4 * N));
  Eigen::MatrixXd value;
  for (int i = 0; i < N; ++i) {
    for (int q = 0; q < 4; ++q) {
      std::vector<std::array<Cplx, 4>> t = stacked<Cplx>(theta);
      t[static_cast<std::size_t>(i)][static_cast<std::size_t>(q)] += Cplx(0.0, kStepIc);
      const Eigen::MatrixXcd Phi = lti::expm(Eigen::MatrixXcd(build_full(p, t) * Cplx(p.dt_s)));
      std::vector<Eigen::MatrixXcd> X;
      Eigen::MatrixXcd nadir;
      Eigen::MatrixXi sample;
      trajectories(p, Phi, X, nadir, sample);
      value = nadir.real();
      for (int j = 0; j < N; ++j)
        for (int k = 0; k < N; ++k)
          gradient[static_cast<std::size_t>(j + N * k)](4 * i + q) =
              nadir(j, k).imag() / kStepIc;
    }
  }
  return value;
}

namespace {

struct JointData {
  const InterconnectedProblem* problem;
  const std::vector<ValueAndGradient>* costs;
  std::array<double, 4> lo, span;
  double floor_hz;
  int evaluations = 0;
  std::vector<PrimaryParameters> unscale(const double* y) const {
    std::vector<PrimaryParameters> t(costs->size());
    for (std::size_t i = 0; i < t.size(); ++i) {
      double x[4];
      for (std::size_t q = 0; q < 4; ++q) x[q] = lo[q] + span[q] * y[4 * i + q];
      t[i] = {x[0], x[1], x[2], x[3]};
    }
    return t;
  }
};

double joint_objective(unsigned, const double* y, double* grad, void* data) {
  auto* d = static_cast<JointData*>(data);
  ++d->evaluations;
  const std::vector<PrimaryParameters> t = d->unscale(y);
  double total = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    std::array<double, 4> g{};
    total += (*d->costs)[i]({t[i].h_c, t[i].d_c, t[i].kbar_d, t[i].gamma}, g);
    if (grad)
      for (std::size_t q = 0; q < 4; ++q) grad[4 * i + q] = g[q] * d->span[q];
  }
  return total;
}

void joint_constraints(unsigned m, double* result, unsigned n, const double* y, double* grad,
                       void* data) {
  auto* d = static_cast<JointData*>(data);
  const std::vector<PrimaryParameters> t = d->unscale(y);
  std::vector<Eigen::VectorXd> g;
  Eigen::MatrixXd nadir;
  try {
    nadir = interconnected_nadirs(*d->problem, t, grad ? &g : nullptr);
  } catch (const NumericalError&) {
    for (unsigned c = 0; c < m; ++c) result[c] = HUGE_VAL;
    return;
  }
  const long N = nadir.rows();
  for (unsigned c = 0; c < m; ++c) {
    const long j = static_cast<long>(c) % N, k = static_cast<long>(c) / N;
    result[c] = d->floor_hz - nadir(j, k);  // <= 0: nadir above the floor
    if (grad) {
      for (unsigned v = 0; v < n; ++v) grad[c * n + v] = -g[c](v) * d->span[v % 4];
    }
  }
}

}  // namespace

JointResult solve_interconnected(const InterconnectedProblem& p,
                                 const std::vector<ValueAndGradient>& costs,
                                 const std::array<double, 4>& lower,
                                 const std::array<double, 4>& upper,
                                 const std::vector<PrimaryParameters>& start, double floor_hz,
                                 const LocalOptions& o) {
  check_sizes(p, start);
  const unsigned N = static_cast<unsigned>(start.size()), n = 4 * N;
  JointData d{&p, &costs, lower, {}, floor_hz};
  std::vector<double> lb(n), ub(n), y(n);
  for (unsigned i = 0; i < N; ++i) {
    const double x[4] = {start[i].h_c, start[i].d_c, start[i].kbar_d, start[i].gamma};
    for (unsigned q = 0; q < 4; ++q) {
      d.span[q] = upper[q] > lower[q] ? upper[q] - lower[q] : 1.0;
      lb[4 * i + q] = 0.0;
      ub[4 * i + q] = upper[q] > lower[q] ? 1.0 : 0.0;
      y[4 * i + q] = std::clamp((x[q] - lower[q]) / d.span[q], lb[4 * i + q], ub[4 * i + q]);
    }
  }
  nlopt_opt opt = nlopt_create(NLOPT_LD_SLSQP, n);
  if (!opt) throw NumericalError("NLopt: nlopt_create failed");
  nlopt_set_lower_bounds(opt, lb.data());
  nlopt_set_upper_bounds(opt, ub.data());
  nlopt_set_min_objective(opt, &joint_objective, &d);
  const std::vector<double> tol(static_cast<std::size_t>(N * N), o.constraint_tolerance);
  nlopt_add_inequality_mconstraint(opt, N * N, &joint_constraints, &d, tol.data());
  nlopt_set_ftol_rel(opt, o.relative_tolerance);
  nlopt_set_xtol_rel(opt, 1e-10);
  nlopt_set_maxeval(opt, o.max_evaluations);
  double f = 0.0;
  nlopt_result code = NLOPT_FAILURE;
  try {
    code = nlopt_optimize(opt, y.data(), &f);
  } catch (...) {
    nlopt_destroy(opt);
    throw;
  }
  nlopt_destroy(opt);
  JointResult r;
  r.theta = d.unscale(y.data());
  for (auto& t : r.theta) {
    t.h_c = std::clamp(t.h_c, lower[0], upper[0]);
    t.d_c = std::clamp(t.d_c, lower[1], upper[1]);
    t.kbar_d = std::clamp(t.kbar_d, lower[2], upper[2]);
    t.gamma = std::clamp(t.gamma, lower[3], upper[3]);
  }
  r.nadir = interconnected_nadirs(p, r.theta);
  r.evaluations = d.evaluations;
  r.status = nlopt_result_to_string(code);
  r.converged = code > 0;
  return r;
}

}  // namespace ffr::primary
