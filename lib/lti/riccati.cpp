#include "lti/riccati.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Eigenvalues>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "lti/slicot_internal.hpp"
#include "lti/state_space.hpp"

namespace ffr::lti {

namespace {

// SB02OD on either equation: the checks, the call, X symmetrised (residual and stability are
// the caller's). `discrete`: DICO = 'D', the stable set inside the unit circle.
CareSolution solve_are(bool discrete, const char* who, const Eigen::MatrixXd& A,
                       const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                       const Eigen::MatrixXd& R) {
  const int n = static_cast<int>(A.rows()), m = static_cast<int>(B.cols());
  if (A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n || R.rows() != m ||
      R.cols() != m || n == 0 || m == 0) {
    throw InputError(std::string(who) +
                     ": inconsistent sizes (A n x n, B n x m, Q n x n, R m x m)");
  }
  if ((R - R.transpose()).norm() > 1e-12 * R.norm() ||
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(R).eigenvalues().minCoeff() <= 0.0) {
    throw InputError(std::string(who) + ": R must be symmetric positive definite");
  }
  {
    // A mode of A that B does not reach keeps its eigenvalue in the closed loop for every X: if
    // it is unstable or on the stability boundary (imaginary axis; unit circle), there is no
    // stabilising solution (Hautus test, sigma_min([A − λI, B]) relative to ||[A, B]||; 1e-10:
    // far above the rounding of an exact zero, far below the margin of a reachable mode of the
    // grid models).
    const double scale = std::max(1e-300, std::sqrt(A.squaredNorm() + B.squaredNorm()));
    const Eigen::VectorXcd lambda = eigenvalues(A);
    for (Eigen::Index i = 0; i < lambda.size(); ++i) {
      if (discrete ? std::abs(lambda(i)) < 1.0 - 1e-12 : lambda(i).real() < -1e-12 * scale)
        continue;
      Eigen::MatrixXcd M(n, n + m);
      M.leftCols(n) = A.cast<std::complex<double>>() -
                      lambda(i) * Eigen::MatrixXcd::Identity(n, n);
      M.rightCols(m) = B.cast<std::complex<double>>();
      const double sigma = singular_values(M)(n - 1) / scale;
      if (sigma <= 1e-10) {
        const double re = !discrete && std::abs(lambda(i).real()) <= 1e-12 * scale
                              ? 0.0
                              : lambda(i).real();
        throw NumericalError(
            std::string(who) + ": no stabilising solution: the mode at lambda = " +
            format_number(re) +
            (lambda(i).imag() != 0.0 ? (lambda(i).imag() > 0 ? " + " : " - ") +
                                           format_number(std::abs(lambda(i).imag())) + "i"
                                     : std::string()) +
            (discrete ? " (|lambda| = " + format_number(std::abs(lambda(i))) + " >= 1)"
                      : std::string(" (real part >= 0)")) +
            " is not reached by B (sigma_min([A - lambda I, B]) = " + format_number(sigma) +
            " relative; expected > 1e-10): an unstable or undamped mode no input moves (for an "
            "observer, one no output sees)");
      }
    }
  }
  Eigen::MatrixXd q = 0.5 * (Q + Q.transpose()), r = R, l = Eigen::MatrixXd::Zero(n, m);
  Eigen::MatrixXd x(n, n), s(2 * n + m, 2 * n + m), t(2 * n + m, 2 * n), u(2 * n, 2 * n);
  std::vector<double> alfar(2 * n), alfai(2 * n), beta(2 * n);
  // LDWORK >= max(7(2N+1)+16, 16N, 2N+M, 3M) (discrete), max(14N+23, 16N, 2N+M, 3M) (continuous).
  const int ldwork = std::max({14 * n + 23, 16 * n, 2 * n + m, 3 * m});
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max({1, m, 2 * n})), bwork(2 * n);
  const int p = 1, lda = n, ldr = m, ldl = n, lds = 2 * n + m, ldu = 2 * n;
  double rcond = 0.0;
  const double tol = 0.0;
  int info = 0;
  internal::sb02od_(discrete ? "D" : "C", "B", "N", "U", "Z", "S", &n, &m, &p, A.data(), &lda,
                    B.data(), &lda, q.data(), &lda, r.data(), &ldr, l.data(), &ldl, &rcond,
                    x.data(), &lda, alfar.data(), alfai.data(), beta.data(), s.data(), &lds,
                    t.data(), &lds, u.data(), &ldu, &tol, iwork.data(), dwork.data(), &ldwork,
                    bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  internal::check_info("SB02OD", info,
                       info == 5 || info == 6
                           ? "no stabilising solution (the pair is not stabilisable/detectable)"
                           : "the generalised Schur form could not be computed or ordered");
  CareSolution sol;
  sol.X = 0.5 * (x + x.transpose());
  sol.rcond = rcond;
  return sol;
}

}  // namespace

CareSolution solve_continuous_care(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  CareSolution sol = solve_are(false, "solve_continuous_care", A, B, Q, R);
  const Eigen::MatrixXd G = B * R.llt().solve(B.transpose());
  const Eigen::MatrixXd res = Q + A.transpose() * sol.X + sol.X * A - sol.X * G * sol.X;
  sol.relative_residual = res.norm() / (Q.norm() + 2.0 * A.norm() * sol.X.norm());
  const double alpha = spectral_abscissa(A - G * sol.X);
  if (!(alpha < 0.0) || !sol.X.allFinite()) {
    throw NumericalError(
        "SLICOT SB02OD: the Riccati solution is not stabilising (largest real "
        "part of the closed-loop eigenvalues " +
        format_number(alpha) + ")");
  }
  return sol;
}

DareSolution solve_discrete_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                 const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  DareSolution sol = solve_are(true, "solve_discrete_dare", A, B, Q, R);
  const Eigen::MatrixXd& X = sol.X;
  sol.K = (R + B.transpose() * X * B).ldlt().solve(B.transpose() * X * A);
  const Eigen::MatrixXd res = A.transpose() * X * A - X - A.transpose() * X * B * sol.K + Q;
  sol.relative_residual = res.norm() / (Q.norm() + X.norm() + A.squaredNorm() * X.norm());
  const Eigen::MatrixXd Acl = A - B * sol.K;
  const double rho = Acl.size() ? eigenvalues(Acl).cwiseAbs().maxCoeff() : 0.0;
  if (!(rho < 1.0) || !X.allFinite()) {
    throw NumericalError(
        "SLICOT SB02OD: the discrete Riccati solution is not stabilising (spectral radius of "
        "A - B K " +
        format_number(rho) + ")");
  }
  return sol;
}

}  // namespace ffr::lti
