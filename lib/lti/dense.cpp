#include "lti/dense.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/errors.hpp"

namespace ffr::lti {

Eigen::MatrixXd expm(const Eigen::MatrixXd& M) { return M.exp(); }

Eigen::MatrixXcd expm(const Eigen::MatrixXcd& M) { return M.exp(); }

ZeroOrderHold zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double tau) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = A * tau;
  aug.topRightCorner(n, m) = B * tau;
  const Eigen::MatrixXd E = aug.exp();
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
