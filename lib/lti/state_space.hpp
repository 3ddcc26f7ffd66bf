#pragma once
/// @file state_space.hpp
/// A continuous-time LTI system x' = A x + B u, y = C x (D = 0 throughout ffr: every block of the
/// SFR model is strictly proper), and the LTI numerics ffr needs for model reduction. SLICOT
/// (the library behind MATLAB's and Octave's control toolboxes) does the delicate parts; these
/// wrappers check sizes, own the workspaces and turn SLICOT's INFO codes into NumericalError.
#include <Eigen/Dense>
#include <string>

namespace ffr::lti {

struct StateSpace {
  Eigen::MatrixXd A;  ///< num_states x num_states
  Eigen::MatrixXd B;  ///< num_states x num_inputs
  Eigen::MatrixXd C;  ///< num_outputs x num_states

  int num_states() const { return static_cast<int>(A.rows()); }
  int num_inputs() const { return static_cast<int>(B.cols()); }
  int num_outputs() const { return static_cast<int>(C.rows()); }
  /// Throws InputError naming `who` if the sizes do not fit or an entry is not finite.
  void Validate(const std::string& who) const;
};

/// The largest real part of the eigenvalues of A.
double spectral_abscissa(const Eigen::MatrixXd& A);

/// G(s) = C (sI - A)^-1 B at a complex frequency.
Eigen::MatrixXcd frequency_response(const StateSpace& sys, std::complex<double> s);

/// The error system G1 - G2 (same inputs and outputs): [A1 0; 0 A2], [B1; B2], [C1, -C2].
StateSpace difference(const StateSpace& g1, const StateSpace& g2);

/// x' = T^-1 A T ... : the system in the coordinates x = T z.
StateSpace similarity_transform(const StateSpace& sys, const Eigen::MatrixXd& T);

}  // namespace ffr::lti
