#include "primary/primary_cost.hpp"

#include <cmath>

#include "io/errors.hpp"
#include "lti/dense.hpp"

namespace ffr::primary {
namespace {

using Complex = std::complex<double>;
constexpr double kComplexStep = 1e-30;

template <class S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

double real_part(double v) { return v; }
double real_part(Complex v) { return v.real(); }

// F and H of the augmented closed loop ξ = [x; z_d; z_c; 1].
template <class S>
void build(const RegionProblem& p, const std::array<S, 4>& th, Mat<S>& F, Mat<S>& H) {
  const int n = static_cast<int>(p.A.rows());
  const int m = n + 3;
  const PrimaryBlock<S> b = primary_block(th[0], th[1], th[2], th[3], p.converter);
  F = Mat<S>::Zero(m, m);
  F.topLeftCorner(n, n) = p.A.cast<S>();
  const int f = p.frequency_state;
  // u = C z + D e, e = -Δf.
  Eigen::Matrix<S, 1, Eigen::Dynamic> u_row = Eigen::Matrix<S, 1, Eigen::Dynamic>::Zero(m);
  u_row(f) = -b.D;
  u_row(n) = b.C(0);
  u_row(n + 1) = b.C(1);
  F.topRows(n) += p.b_ibr.cast<S>() * u_row;
  F.block(n, n, 2, 2) = b.A;
  F.block(n, f, 2, 1) = -b.B;
  F.block(0, n + 2, n, 1) = (p.b_disturbance * p.cost.disturbance_pu).cast<S>();
  const double scale = p.cost.frequency_in_hz ? p.f0_hz : 1.0;
  H = Mat<S>::Zero(3, m);
  H(0, f) = S(scale);
  H.row(1) = F.row(f) * S(scale);
  H.row(2) = u_row;
}

template <class S>
S cost(const RegionProblem& p, const std::array<S, 4>& th) {
  Mat<S> F, H;
  build(p, th, F, H);
  const int m = static_cast<int>(F.rows());
  Eigen::Matrix<S, 3, 1> mu;
  mu << S(p.cost.mu_frequency), S(p.cost.mu_rocof), S(p.cost.mu_effort);
  const Mat<S> Q = H.transpose() * mu.asDiagonal() * H;
  const double T = p.cost.horizon_s;
  // The number of doublings depends on the real part only, so that it is the same for the
  // complex-step perturbation.
  Eigen::MatrixXd Fr(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) Fr(i, j) = real_part(F(i, j));
  const double norm = Fr.cwiseAbs().colwise().sum().maxCoeff();
  int k = 0;
  while (norm * T / std::ldexp(1.0, k) > 0.5 && k < 60) ++k;
  const double h = T / std::ldexp(1.0, k);
  Mat<S> V = Mat<S>::Zero(2 * m, 2 * m);
  V.topLeftCorner(m, m) = -F.transpose() * S(h);
  V.topRightCorner(m, m) = Q * S(h);
  V.bottomRightCorner(m, m) = F * S(h);
  const Mat<S> E = lti::expm(V);
  Mat<S> Phi = E.bottomRightCorner(m, m);
  Mat<S> G = Phi.transpose() * E.topRightCorner(m, m);
  for (int j = 0; j < k; ++j) {
    G = G + Phi.transpose() * G * Phi;
    Phi = Phi * Phi;
  }
  return G(m - 1, m - 1) / S(T);
}

template <class S>
std::vector<S> response(const RegionProblem& p, const std::array<S, 4>& th) {
  Mat<S> F, H;
  build(p, th, F, H);
  const int m = static_cast<int>(F.rows());
  const double dt = p.cost.nadir_dt_s;
  const long steps = std::lround(p.cost.horizon_s / dt);
  const Mat<S> Phi = lti::expm(Mat<S>(F * S(dt)));
  Eigen::Matrix<S, Eigen::Dynamic, 1> xi = Eigen::Matrix<S, Eigen::Dynamic, 1>::Zero(m);
  xi(m - 1) = S(1.0);
  std::vector<S> out;
  out.reserve(static_cast<std::size_t>(steps + 1));
  for (long s = 0; s <= steps; ++s) {
    out.push_back(xi(p.frequency_state) * S(p.f0_hz));
    xi = Phi * xi;
  }
  return out;
}

template <class S>
S nadir(const RegionProblem& p, const std::array<S, 4>& th) {
  const std::vector<S> y = response(p, th);
  std::size_t best = 0;
  for (std::size_t k = 1; k < y.size(); ++k) {
    if (real_part(y[k]) < real_part(y[best])) best = k;
  }
  return y[best];
}

std::array<double, 4> as_array(const PrimaryParameters& t) {
  return {t.h_c, t.d_c, t.kbar_d, t.gamma};
}

template <class Fn>
double with_complex_step(const PrimaryParameters& theta, std::array<double, 4>& gradient, Fn&& fn) {
  const std::array<double, 4> x = as_array(theta);
  std::array<Complex, 4> xc;
  for (int i = 0; i < 4; ++i)
    xc[static_cast<std::size_t>(i)] = Complex(x[static_cast<std::size_t>(i)], 0.0);
  double value = 0.0;
  for (std::size_t k = 0; k < 4; ++k) {
    std::array<Complex, 4> xk = xc;
    xk[k] += Complex(0.0, kComplexStep);
    const Complex v = fn(xk);
    gradient[k] = v.imag() / kComplexStep;
    value = v.real();
  }
  return value;
}

void check_finite(double v, const RegionProblem& p, const char* what) {
  if (!std::isfinite(v)) {
    throw NumericalError("design-primary: region \"" + p.name + "\": the " + what +
                         " is not finite (the closed loop is unstable or the horizon too long)");
  }
}

}  // namespace

RegionProblem make_region_problem(const model::Model& r, const ConverterSettings& converter,
                                  const CostSettings& cost) {
  if (r.num_regions() != 1 || r.num_tie_lines() != 0) {
    throw InputError("make_region_problem: expected an isolated single-region model");
  }
  RegionProblem p;
  p.name = r.regions[0].name;
  p.A = r.A;
  p.b_disturbance = r.B_disturbance.col(0);
  p.b_ibr = r.B_ibr.col(0);
  p.frequency_state = r.regions[0].frequency_state;
  p.f0_hz = r.f0_hz;
  p.converter = converter;
  p.cost = cost;
  return p;
}

double design_cost(const RegionProblem& p, const PrimaryParameters& t) {
  const double v = cost<double>(p, as_array(t));
  check_finite(v, p, "cost");
  return v;
}

double design_cost_gradient(const RegionProblem& p, const PrimaryParameters& t,
                            std::array<double, 4>& g) {
  const double v =
      with_complex_step(t, g, [&](const std::array<Complex, 4>& x) { return cost<Complex>(p, x); });
  check_finite(v, p, "cost");
  for (double gi : g) check_finite(gi, p, "cost gradient");
  return v;
}

double isolated_nadir_hz(const RegionProblem& p, const PrimaryParameters& t) {
  const double v = nadir<double>(p, as_array(t));
  check_finite(v, p, "isolated nadir");
  return v;
}

double isolated_nadir_gradient(const RegionProblem& p, const PrimaryParameters& t,
                               std::array<double, 4>& g) {
  const double v = with_complex_step(
      t, g, [&](const std::array<Complex, 4>& x) { return nadir<Complex>(p, x); });
  check_finite(v, p, "isolated nadir");
  return v;
}

std::vector<double> isolated_response_hz(const RegionProblem& p, const PrimaryParameters& t) {
  return response<double>(p, as_array(t));
}

void cost_matrices(const RegionProblem& p, const PrimaryParameters& t, Eigen::MatrixXd& F,
                   Eigen::MatrixXd& H) {
  build<double>(p, as_array(t), F, H);
}

}  // namespace ffr::primary
