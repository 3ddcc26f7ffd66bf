#include "observer/kalman_bucy.hpp"

#include <algorithm>
#include <cmath>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "lti/riccati.hpp"

namespace ffr::observer {
namespace {

using Complex = std::complex<double>;

// The states carrying most of v (|v_i| >= 10 % of max), by name.
std::string dominant_states(const Eigen::VectorXcd& v, const std::vector<std::string>& names) {
  const double top = v.cwiseAbs().maxCoeff();
  std::string out;
  int shown = 0;
  for (Eigen::Index i = 0; i < v.size() && shown < 8; ++i) {
    if (std::abs(v(i)) >= 0.1 * top) {
      out += (out.empty() ? "" : ", ") + names[static_cast<std::size_t>(i)];
      ++shown;
    }
  }
  return out;
}

}  // namespace

DetectabilityCertificate certify_detectability(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                                               const std::vector<std::string>& state_names,
                                               const std::vector<std::string>& output_names,
                                               int num_regions, double tolerance) {
  const Eigen::Index n = A.rows(), p = C.rows();
  DetectabilityCertificate cert;
  Eigen::MatrixXd stacked(n + p, n);
  stacked << A, C;
  const double scale = std::max(1.0, stacked.norm());
  const double re_tol = 1e-9 * std::max(1.0, A.norm());
  const Eigen::VectorXcd eig = lti::eigenvalues(A);
  std::vector<Complex> candidates;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Complex l = eig(i);
    if (l.real() < -re_tol) continue;
    if (l.imag() < 0) continue;  // conjugates give the same rank
    Complex snapped = std::abs(l) <= re_tol ? Complex(0.0, 0.0) : l;
    bool seen = false;
    for (const Complex& c : candidates)
      seen = seen || std::abs(c - snapped) <= 1e-6 * std::max(1.0, std::abs(c));
    if (!seen) candidates.push_back(snapped);
  }
  std::string failure;
  for (const Complex& l : candidates) {
    Eigen::MatrixXcd H(n + p, n);
    H.topRows(n) = A.cast<Complex>() - l * Eigen::MatrixXcd::Identity(n, n);
    H.bottomRows(p) = C.cast<Complex>();
    const lti::ComplexSvd svd = lti::svd_with_right_vectors(H);
    HautusMode mode;
    mode.eigenvalue = l;
    mode.sigma_min_relative = svd.values(n - 1) / scale;
    mode.detectable = mode.sigma_min_relative > tolerance;
    if (!mode.detectable && failure.empty()) {
      const Eigen::VectorXcd v = svd.V.col(n - 1);
      // Which outputs would see it if measured: none of the given ones do; name the output
      // family by the states involved.
      failure = "the mode at lambda = " + format_number(l.real()) +
                (l.imag() != 0.0 ? (l.imag() > 0 ? "+" : "") + format_number(l.imag()) + "i" : "") +
                " is not detectable from the measured outputs (" + std::to_string(p) +
                " of them); it lives on " + dominant_states(v, state_names) +
                "; measuring an output that depends on these states (a frequency of their region, "
                "or the flow of a tie-line in the loop) would make it detectable";
    }
    cert.modes.push_back(mode);
    cert.detectable = cert.detectable && mode.detectable;
  }
  // Rosenbrock matrix at s = 0 of (Â, B̂_d, Ĉ): the last N states of A are the disturbances.
  const Eigen::Index r = n - num_regions;
  Eigen::MatrixXd ros(r + p, n);
  ros.topRows(r) = A.topRows(r);
  ros.bottomRows(p) = C;
  const Eigen::VectorXd sv0 = lti::singular_values(ros);
  cert.rosenbrock_full_rank = static_cast<int>(n);
  cert.rosenbrock_rank_at_zero = 0;
  for (Eigen::Index i = 0; i < sv0.size(); ++i)
    cert.rosenbrock_rank_at_zero += sv0(i) > tolerance * std::max(1.0, ros.norm());
  std::string list;
  for (const auto& m : cert.modes) {
    list += (list.empty() ? "" : ", ") + format_number(m.eigenvalue.real()) +
            (m.eigenvalue.imag() != 0.0 ? "±" + format_number(m.eigenvalue.imag()) + "i" : "");
  }
  (void)output_names;
  cert.message =
      cert.detectable
          ? "detectable: Hautus rank n = " + std::to_string(n) +
                " at every eigenvalue with Re >= 0 (" + list +
                "); Rosenbrock rank at s = 0: " + std::to_string(cert.rosenbrock_rank_at_zero) +
                " of " + std::to_string(n)
          : failure;
  return cert;
}

KalmanBucyObserver design_kalman_bucy(const ObserverModel& m, const ObserverSettings& s) {
  const Eigen::Index r = m.A.rows(), N = m.B_disturbance.cols(), p = m.C.rows();
  if (m.A.cols() != r || m.B_disturbance.rows() != r || m.B_ibr.rows() != r ||
      m.B_ibr.cols() != N || m.C.cols() != r ||
      static_cast<Eigen::Index>(m.state_names.size()) != r ||
      static_cast<Eigen::Index>(m.region_names.size()) != N) {
    throw InputError("design_kalman_bucy: inconsistent model sizes");
  }
  const Eigen::Index n = r + N;
  KalmanBucyObserver o;
  o.A = Eigen::MatrixXd::Zero(n, n);
  o.A.topLeftCorner(r, r) = m.A;
  o.A.topRightCorner(r, N) = m.B_disturbance;
  o.B_ibr = Eigen::MatrixXd::Zero(n, N);
  o.B_ibr.topRows(r) = m.B_ibr;
  o.C = Eigen::MatrixXd::Zero(p, n);
  o.C.leftCols(r) = m.C;
  o.state_names = m.state_names;
  for (const auto& name : m.region_names) o.state_names.push_back("dP_" + name);
  o.Q = s.Q.size() ? s.Q : Eigen::MatrixXd(s.q_scale * Eigen::MatrixXd::Identity(n, n));
  o.R = s.R.size() ? s.R : Eigen::MatrixXd(s.r_scale * Eigen::MatrixXd::Identity(p, p));
  if (o.Q.rows() != n || o.Q.cols() != n || o.R.rows() != p || o.R.cols() != p) {
    throw InputError("design_kalman_bucy: Q_omega must be " + std::to_string(n) + " x " +
                     std::to_string(n) + " and R_nu " + std::to_string(p) + " x " +
                     std::to_string(p));
  }
  o.certificate = certify_detectability(o.A, o.C, o.state_names, m.output_names,
                                        static_cast<int>(N), s.hautus_tolerance);
  if (!o.certificate.detectable) {
    throw NumericalError("observer design refused: " + o.certificate.message);
  }
  // The filter equation is the dual control CARE: A := A_aᵀ, B := C_aᵀ.
  const lti::CareSolution care =
      lti::solve_continuous_care(o.A.transpose(), o.C.transpose(), o.Q, o.R);
  o.Sigma = care.X;
  o.riccati_relative_residual = care.relative_residual;
  o.gain = o.Sigma * o.C.transpose() * o.R.inverse();
  o.error_eigenvalues = lti::eigenvalues(o.A - o.gain * o.C);
  return o;
}

}  // namespace ffr::observer
