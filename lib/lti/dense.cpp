#include "lti/dense.hpp"

#include <limits>

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/errors.hpp"

namespace ffr::lti {

Eigen::MatrixXd expm(const Eigen::MatrixXd& M) {
  return expm_takes_sparse(M) ? sparse_expm(M) : Eigen::MatrixXd(M.exp());
}

Eigen::MatrixXcd expm(const Eigen::MatrixXcd& M) { return M.exp(); }

Eigen::Index drop_roundoff(Eigen::Ref<Eigen::MatrixXd> m) {
  if (m.size() == 0) return 0;
  const double floor = std::numeric_limits<double>::epsilon() * m.cwiseAbs().maxCoeff();
  m = (m.array().abs() <= floor).select(0.0, m);
  return (m.array() != 0.0).count();
}

bool mostly_zero(const Eigen::MatrixXd& m) {
  return mostly_zero(static_cast<Eigen::Index>((m.array() != 0.0).count()), m.size());
}

namespace {

// The Padé numerator coefficients b_0..b_m of degree m (Higham 2005, Table 2.3's recurrences).
constexpr double kPade3[] = {120.0, 60.0, 12.0, 1.0};
constexpr double kPade5[] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
constexpr double kPade7[] = {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0};
constexpr double kPade9[] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                             2162160.0, 110880.0, 3960.0, 90.0, 1.0};
constexpr double kPade13[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                              1187353796428800.0,  129060195264000.0,   10559470521600.0,
                              670442572800.0,      33522128640.0,       1323241920.0,
                              40840800.0,          960960.0,            16380.0,
                              182.0,               1.0};
// ℓ_m of Al-Mohy and Higham 2009, Table 6.1: the largest ‖A‖₁ for which degree m's backward
// error in e^A and in L(A, E) stays below the unit roundoff.
constexpr double kEll3 = 1.08e-2, kEll5 = 2.00e-1, kEll7 = 7.83e-1, kEll9 = 1.78, kEll13 = 4.74;

}  // namespace

Eigen::MatrixXd expm_frechet(const Eigen::MatrixXd& A_in, const Eigen::MatrixXd& E_in) {
  using M = Eigen::MatrixXd;
  const Eigen::Index n = A_in.rows();
  const M I = M::Identity(n, n);
  const double norm = n ? A_in.cwiseAbs().colwise().sum().maxCoeff() : 0.0;
  M U, V, Lu, Lv;
  int s = 0;
  if (norm <= kEll9) {
    const M A2 = A_in * A_in;
    const M M2 = A_in * E_in + E_in * A_in;
    if (norm <= kEll3) {
      const double* b = kPade3;
      const M W = b[3] * A2 + b[1] * I;
      U = A_in * W;
      V = b[2] * A2 + b[0] * I;
      Lu = A_in * (b[3] * M2) + E_in * W;
      Lv = b[2] * M2;
    } else {
      const M A4 = A2 * A2;
      const M M4 = A2 * M2 + M2 * A2;
      if (norm <= kEll5) {
        const double* b = kPade5;
        const M W = b[5] * A4 + b[3] * A2 + b[1] * I;
        U = A_in * W;
        V = b[4] * A4 + b[2] * A2 + b[0] * I;
        Lu = A_in * (b[5] * M4 + b[3] * M2) + E_in * W;
        Lv = b[4] * M4 + b[2] * M2;
      } else {
        const M A6 = A2 * A4;
        const M M6 = A4 * M2 + M4 * A2;
        if (norm <= kEll7) {
          const double* b = kPade7;
          const M W = b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I;
          U = A_in * W;
          V = b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I;
          Lu = A_in * (b[7] * M6 + b[5] * M4 + b[3] * M2) + E_in * W;
          Lv = b[6] * M6 + b[4] * M4 + b[2] * M2;
        } else {
          const M A8 = A4 * A4;
          const M M8 = A4 * M4 + M4 * A4;
          const double* b = kPade9;
          const M W = b[9] * A8 + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I;
          U = A_in * W;
          V = b[8] * A8 + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I;
          Lu = A_in * (b[9] * M8 + b[7] * M6 + b[5] * M4 + b[3] * M2) + E_in * W;
          Lv = b[8] * M8 + b[6] * M6 + b[4] * M4 + b[2] * M2;
        }
      }
    }
  } else {
    s = std::max(0, static_cast<int>(std::ceil(std::log2(norm / kEll13))));
    const double scale = std::ldexp(1.0, -s);
    const M A = A_in * scale, E = E_in * scale;
    const M A2 = A * A, M2 = A * E + E * A;
    const M A4 = A2 * A2, M4 = A2 * M2 + M2 * A2;
    const M A6 = A2 * A4, M6 = A4 * M2 + M4 * A2;
    const double* b = kPade13;
    const M W1 = b[13] * A6 + b[11] * A4 + b[9] * A2;
    const M W2 = b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I;
    const M Z1 = b[12] * A6 + b[10] * A4 + b[8] * A2;
    const M Z2 = b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I;
    const M W = A6 * W1 + W2;
    U = A * W;
    V = A6 * Z1 + Z2;
    const M Lw1 = b[13] * M6 + b[11] * M4 + b[9] * M2;
    const M Lw2 = b[7] * M6 + b[5] * M4 + b[3] * M2;
    const M Lz1 = b[12] * M6 + b[10] * M4 + b[8] * M2;
    const M Lz2 = b[6] * M6 + b[4] * M4 + b[2] * M2;
    const M Lw = A6 * Lw1 + M6 * W1 + Lw2;
    Lu = A * Lw + E * W;
    Lv = A6 * Lz1 + M6 * Z1 + Lz2;
  }
  const Eigen::PartialPivLU<M> lu(V - U);
  M R = lu.solve(U + V);
  M L = lu.solve(Lu + Lv + (Lu - Lv) * R);
  for (int k = 0; k < s; ++k) {
    L = R * L + L * R;
    R = R * R;
  }
  return L;
}

ZeroOrderHold zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double tau) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = A * tau;
  aug.topRightCorner(n, m) = B * tau;
  const Eigen::MatrixXd E = expm(aug);
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

Eigen::VectorXd singular_values(const Eigen::MatrixXd& M) {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(M).singularValues();
}

Eigen::VectorXd singular_values(const Eigen::MatrixXcd& M) {
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues();
}

ComplexSvd svd_with_right_vectors(const Eigen::MatrixXcd& M) {
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(M, Eigen::ComputeFullV);
  return {svd.singularValues(), svd.matrixV()};
}

Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& A) {
  const Eigen::EigenSolver<Eigen::MatrixXd> es(A, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) {
    throw NumericalError("eigenvalues: the QR iteration did not converge on a " +
                         std::to_string(A.rows()) + " x " + std::to_string(A.cols()) + " matrix");
  }
  return es.eigenvalues();
}

}  // namespace ffr::lti
