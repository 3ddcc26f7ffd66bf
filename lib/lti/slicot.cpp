// Typed wrappers of the SLICOT routines (see slicot_internal.hpp for the prototypes).
#include <algorithm>
#include <cmath>
#include <vector>

#include "io/errors.hpp"
#include "lti/balanced_truncation.hpp"
#include "lti/gramians.hpp"
#include "lti/hinf_norm.hpp"
#include "lti/minimal_realization.hpp"
#include "lti/slicot_internal.hpp"

namespace {
thread_local std::string g_xerbla_message;
}

// LAPACK's reference XERBLA prints and STOPs the process on an illegal argument. ffr's returns,
// so that the routine returns INFO < 0 and the wrapper throws a NumericalError instead.
extern "C" void xerbla_(const char* name, const int* info, std::size_t len) {
  std::string routine(name, std::min<std::size_t>(len, 16));
  while (!routine.empty() && routine.back() == ' ') routine.pop_back();
  g_xerbla_message = routine + ": argument " + std::to_string(*info) + " has an illegal value";
}

namespace ffr::lti {
namespace internal {

void check_info(const char* routine, int info, const std::string& meaning) {
  if (info == 0) return;
  if (info < 0) {
    throw NumericalError(std::string("SLICOT ") + routine + ": internal error, " +
                         (g_xerbla_message.empty()
                              ? "argument " + std::to_string(-info) + " has an illegal value"
                              : g_xerbla_message));
  }
  throw NumericalError(std::string("SLICOT ") + routine +
                       " failed (INFO = " + std::to_string(info) + "): " + meaning);
}

}  // namespace internal

using internal::check_info;

namespace {

void require_hurwitz(const Eigen::MatrixXd& A, const char* who) {
  const double alpha = spectral_abscissa(A);
  if (!(alpha < 0.0)) {
    throw NumericalError(std::string(who) + ": the system is not stable (largest real part of an " +
                         "eigenvalue of A is " + format_number(alpha) + "; expected < 0)");
  }
}

}  // namespace

Eigen::MatrixXd solve_continuous_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const int n = static_cast<int>(A.rows());
  if (A.cols() != n || Q.rows() != n || Q.cols() != n) {
    throw InputError("solve_continuous_lyapunov: A and Q must be square and of the same size");
  }
  if (n == 0) return Eigen::MatrixXd(0, 0);
  Eigen::MatrixXd a = A, u(n, n), c = -0.5 * (Q + Q.transpose());
  std::vector<double> wr(n), wi(n), dwork(std::max({1, n * n, 3 * n}));
  int iwork = 0, info = 0, ld = n, ldwork = static_cast<int>(dwork.size());
  double scale = 1.0, sep = 0.0, ferr = 0.0;
  // TRANA = 'T': op(A) = A^T, so SB03MD solves A X + X A^T = scale C.
  internal::sb03md_("C", "X", "N", "T", &n, a.data(), &ld, u.data(), &ld, c.data(), &ld, &scale,
                    &sep, &ferr, wr.data(), wi.data(), &iwork, dwork.data(), &ldwork, &info, 1, 1,
                    1, 1);
  if (info == n + 1) {
    throw NumericalError(
        "SLICOT SB03MD: A and -A^T have common or very close eigenvalues; the Lyapunov equation "
        "has no unique solution (is A stable?)");
  }
  check_info("SB03MD", info, "the QR algorithm for the eigenvalues of A did not converge");
  return c / scale;
}

Eigen::MatrixXd controllability_gramian(const StateSpace& sys) {
  sys.Validate("controllability_gramian");
  require_hurwitz(sys.A, "controllability_gramian");
  return solve_continuous_lyapunov(sys.A, sys.B * sys.B.transpose());
}

Eigen::MatrixXd observability_gramian(const StateSpace& sys) {
  sys.Validate("observability_gramian");
  require_hurwitz(sys.A, "observability_gramian");
  return solve_continuous_lyapunov(sys.A.transpose(), sys.C.transpose() * sys.C);
}

Eigen::VectorXd hankel_singular_values(const StateSpace& sys) {
  sys.Validate("hankel_singular_values");
  require_hurwitz(sys.A, "hankel_singular_values");
  const int n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  if (n == 0 || m == 0 || p == 0) return Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd a = sys.A, b = sys.B, c = sys.C;
  const int lda = std::max(1, n), ldc = std::max(1, p);
  const int ldwork = std::max(1, n * (std::max({n, m, p}) + 5) + n * (n + 1) / 2);
  std::vector<double> hsv(n), dwork(ldwork);
  int ns = 0, info = 0;
  const double alpha = 0.0;
  internal::ab13ad_("C", "N", &n, &m, &p, &alpha, a.data(), &lda, b.data(), &lda, c.data(), &ldc,
                    &ns, hsv.data(), dwork.data(), &ldwork, &info, 1, 1);
  check_info("AB13AD", info,
             info == 3 ? "A has eigenvalues too close to the imaginary axis"
                       : "Schur form, stable/unstable separation or HSV computation failed");
  if (ns != n) {
    throw NumericalError("SLICOT AB13AD: only " + std::to_string(ns) + " of " + std::to_string(n) +
                         " eigenvalues of A are stable");
  }
  return Eigen::Map<Eigen::VectorXd>(hsv.data(), n);
}

MinimalRealization minimal_realization(const StateSpace& sys,
                                       const MinimalRealizationOptions& options) {
  sys.Validate("minimal_realization");
  if (!(options.tolerance > 0.0 && options.tolerance < 1.0)) {
    throw InputError("minimal_realization: tolerance = " + format_number(options.tolerance) +
                     "; expected a number in (0, 1)");
  }
  const int n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  MinimalRealization out;
  out.order_full = n;
  out.tolerance = options.tolerance;
  const int mp = std::max(m, p);
  const int lda = std::max(1, n), ldc = std::max({1, m, p});
  // TB01PD uses B as n x max(m, p) and C as max(m, p) x n workspace.
  Eigen::MatrixXd a = sys.A, b = Eigen::MatrixXd::Zero(lda, std::max(1, mp)),
                  c = Eigen::MatrixXd::Zero(ldc, std::max(1, n));
  b.topLeftCorner(n, m) = sys.B;
  c.topLeftCorner(p, n) = sys.C;
  const int ldwork = std::max(1, n + std::max(n, 3 * mp));
  std::vector<int> iwork(n + mp + 1);
  std::vector<double> dwork(ldwork);
  int nr = 0, info = 0;
  internal::tb01pd_("M", options.equilibrate ? "S" : "N", &n, &m, &p, a.data(), &lda, b.data(),
                    &lda, c.data(), &ldc, &nr, &options.tolerance, iwork.data(), dwork.data(),
                    &ldwork, &info, 1, 1);
  check_info("TB01PD", info, "minimal realisation failed");
  out.order_minimal = nr;
  out.system.A = a.topLeftCorner(nr, nr);
  out.system.B = b.topLeftCorner(nr, m);
  out.system.C = c.topLeftCorner(p, nr);
  return out;
}

BalancedTruncation balanced_truncation(const StateSpace& sys, int order) {
  sys.Validate("balanced_truncation");
  const int n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  if (order < 0 || order > n) {
    throw InputError("balanced_truncation: order = " + std::to_string(order) + "; expected 0.." +
                     std::to_string(n));
  }
  require_hurwitz(sys.A, "balanced_truncation");
  BalancedTruncation out;
  if (n == 0) return out;
  Eigen::MatrixXd a = sys.A, b = sys.B, c = sys.C;
  const int lda = std::max(1, n), ldc = std::max(1, p);
  const int ldwork = std::max(1, n * (2 * n + std::max({n, m, p}) + 5) + n * (n + 1) / 2);
  std::vector<double> hsv(n, 0.0), dwork(ldwork);
  std::vector<int> iwork(std::max(1, n));
  int nr = order, iwarn = 0, info = 0;
  const double tol = 0.0;
  internal::ab09ad_("C", "B", "N", "F", &n, &m, &p, &nr, a.data(), &lda, b.data(), &lda, c.data(),
                    &ldc, hsv.data(), &tol, iwork.data(), dwork.data(), &ldwork, &iwarn, &info, 1,
                    1, 1, 1);
  check_info("AB09AD", info,
             info == 2 ? "A is not stable"
                       : (info == 1 ? "the reduction of A to real Schur form failed"
                                    : "the Hankel singular values could not be computed"));
  out.order = nr;
  out.hsv = Eigen::Map<Eigen::VectorXd>(hsv.data(), n);
  out.reduced.A = a.topLeftCorner(nr, nr);
  out.reduced.B = b.topLeftCorner(nr, m);
  out.reduced.C = c.topLeftCorner(p, nr);
  out.error_bound = 2.0 * out.hsv.tail(n - nr).sum();
  return out;
}

HinfNorm hinf_norm(const StateSpace& sys, double relative_tolerance) {
  sys.Validate("hinf_norm");
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    throw InputError("hinf_norm: relative_tolerance = " + format_number(relative_tolerance) +
                     "; expected a number in (0, 1)");
  }
  require_hurwitz(sys.A, "hinf_norm");
  const int n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  HinfNorm out;
  if (n == 0 || m == 0 || p == 0) return out;
  const int lda = std::max(1, n), ldc = std::max(1, p), one = 1;
  const int mn = std::min(p, m), mx = std::max(p, m);
  const int ldwork = std::max(
      1, 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m + n * m + 22 * n + 7 * mn);
  const int lcwork = std::max(1, (n + m) * (n + p) + 2 * mn + mx);
  std::vector<double> dwork(ldwork);
  std::vector<std::complex<double>> cwork(lcwork);
  std::vector<int> iwork(std::max(1, n));
  double fpeak[2] = {0.0, 1.0}, gpeak[2] = {0.0, 0.0}, dummy = 0.0;
  int info = 0;
  internal::ab13dd_("C", "I", "N", "Z", &n, &m, &p, fpeak, sys.A.data(), &lda, &dummy, &one,
                    sys.B.data(), &lda, sys.C.data(), &ldc, &dummy, &one, gpeak,
                    &relative_tolerance, iwork.data(), dwork.data(), &ldwork, cwork.data(), &lcwork,
                    &info, 1, 1, 1, 1);
  check_info("AB13DD", info,
             info == 4 ? "the tolerance is too small for the algorithm to converge"
                       : "an eigenvalue or singular value computation did not converge");
  if (gpeak[1] == 0.0) throw NumericalError("SLICOT AB13DD: the norm is infinite");
  out.norm = gpeak[0];
  out.peak_frequency_rad_s = fpeak[1] == 0.0 ? std::numeric_limits<double>::infinity() : fpeak[0];
  return out;
}

}  // namespace ffr::lti
