#include "lti/state_space.hpp"

#include "io/errors.hpp"
#include "lti/dense.hpp"

namespace ffr::lti {

void StateSpace::Validate(const std::string& who) const {
  const auto shape = [](const Eigen::MatrixXd& m) {
    return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
  };
  if (A.rows() != A.cols() || B.rows() != A.rows() || C.cols() != A.rows()) {
    throw InputError(who + ": inconsistent system sizes: A " + shape(A) + ", B " + shape(B) +
                     ", C " + shape(C) + "; expected A n x n, B n x m, C p x n");
  }
  if (!A.allFinite() || !B.allFinite() || !C.allFinite()) {
    throw InputError(who + ": the system matrices contain a non-finite entry");
  }
}

double spectral_abscissa(const Eigen::MatrixXd& A) {
  if (A.rows() == 0) return -std::numeric_limits<double>::infinity();
  return eigenvalues(A).real().maxCoeff();
}

Eigen::MatrixXcd frequency_response(const StateSpace& sys, std::complex<double> s) {
  const Eigen::Index n = sys.A.rows();
  Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - sys.A.cast<std::complex<double>>();
  return sys.C.cast<std::complex<double>>() *
         M.partialPivLu().solve(sys.B.cast<std::complex<double>>());
}

StateSpace difference(const StateSpace& g1, const StateSpace& g2) {
  if (g1.num_inputs() != g2.num_inputs() || g1.num_outputs() != g2.num_outputs()) {
    throw InputError("difference: the two systems have different input or output counts");
  }
  const Eigen::Index n1 = g1.A.rows(), n2 = g2.A.rows();
  StateSpace e;
  e.A = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  e.A.topLeftCorner(n1, n1) = g1.A;
  e.A.bottomRightCorner(n2, n2) = g2.A;
  e.B.resize(n1 + n2, g1.B.cols());
  e.B << g1.B, g2.B;
  e.C.resize(g1.C.rows(), n1 + n2);
  e.C << g1.C, -g2.C;
  return e;
}

StateSpace similarity_transform(const StateSpace& sys, const Eigen::MatrixXd& T) {
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(T);
  StateSpace out;
  out.A = lu.solve(sys.A * T);
  out.B = lu.solve(sys.B);
  out.C = sys.C * T;
  return out;
}

}  // namespace ffr::lti
