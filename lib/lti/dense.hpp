#pragma once
/// @file dense.hpp
/// The dense kernels every stage shares: the matrix exponential (in sparse arithmetic for a
/// large sparse matrix, lti/sparse_expm.cpp), the zero-order hold, the singular values and the
/// eigenvalues of a general real matrix. They are compiled once, in
/// lti/dense.cpp (Eigen's MatrixFunctions, JacobiSVD and EigenSolver are heavy templates: one
/// instantiation instead of one per file that needs them), and belong to the runtime libraries
/// (Eigen only).
#include <Eigen/Core>

namespace ffr::lti {

/// e^M by scaling and squaring with a Padé approximant (Higham 2005; Eigen's MatrixFunctions),
/// or, for a large matrix that is mostly zero (expm_takes_sparse), by sparse_expm.
/// @param M  square
Eigen::MatrixXd expm(const Eigen::MatrixXd& M);
/// Matrices of at least this order with at most 5 % of their entries non-zero take sparse_expm.
inline constexpr Eigen::Index kSparseExpmMinSize = 256;
bool expm_takes_sparse(const Eigen::MatrixXd& M);
/// e^M by scaling and squaring with a Taylor polynomial in sparse arithmetic, entries at or
/// below 1e-3 eps × the largest dropped after each product (lti/sparse_expm.cpp): the loop of a
/// large grid, whose exponential over one interval is itself mostly zero.
Eigen::MatrixXd sparse_expm(const Eigen::MatrixXd& M);
/// The same for a complex matrix (the primary design's complex-step derivatives).
Eigen::MatrixXcd expm(const Eigen::MatrixXcd& M);
/// The same for a matrix expression (evaluated first).
template <class Derived>
typename Derived::PlainObject expm(const Eigen::MatrixBase<Derived>& M) {
  return expm(typename Derived::PlainObject(M));
}

/// The Fréchet derivative L(A, E) = d/dt e^{A + t E} at t = 0, in real arithmetic: scaling and
/// squaring with a Padé approximant and its derivative carried through every product (Al-Mohy
/// and Higham 2009, "Computing the Fréchet derivative of the matrix exponential", Algorithm 6.4;
/// degree 3-13 chosen on ‖A‖₁). About three real exponentials' work, against one complex
/// exponential of A + i ε E (the complex step, four times the flops and slower kernels).
/// @param A  square
/// @param E  the direction, A's size
Eigen::MatrixXd expm_frechet(const Eigen::MatrixXd& A, const Eigen::MatrixXd& E);

/// Sets to zero the entries at or below m's round-off, eps × its largest magnitude (an
/// exponential is computed to that accuracy, so they carry nothing; a product m x changes by at
/// most eps max|m| ‖x‖₁); returns the non-zeros left. The entries of a large grid's zero-order
/// hold decay with the distance between regions, so what remains grows linearly with N.
Eigen::Index drop_roundoff(Eigen::Ref<Eigen::MatrixXd> m);
/// At least 4096 entries and at most a third of them non-zero: worth a sparse product.
bool mostly_zero(const Eigen::MatrixXd& m);
inline bool mostly_zero(Eigen::Index nonzeros, Eigen::Index size) {
  return size >= 4096 && 3 * nonzeros <= size;
}

/// The exact discretisation of x' = A x + B w with w held constant over tau:
///   x(t + tau) = Phi x(t) + Gamma w,   Phi = e^{A tau},   Gamma = ∫_0^tau e^{A s} ds B,
/// both read off one exponential of the augmented matrix [[A tau, B tau], [0, 0]] (Van Loan
/// 1978), which needs no inverse of A (A is singular on meshed grids).
struct ZeroOrderHold {
  Eigen::MatrixXd Phi;    ///< num_states x num_states
  Eigen::MatrixXd Gamma;  ///< num_states x num_inputs
};
/// @param A  num_states x num_states
/// @param B  num_states x num_inputs
/// @param tau  the hold interval (s), > 0
ZeroOrderHold zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double tau);

/// The singular values of M, decreasing (two-sided Jacobi SVD, Eigen's JacobiSVD).
Eigen::VectorXd singular_values(const Eigen::MatrixXd& M);
Eigen::VectorXd singular_values(const Eigen::MatrixXcd& M);
/// The same with the right singular vectors (columns of V, in the singular values' order).
struct ComplexSvd {
  Eigen::VectorXd values;
  Eigen::MatrixXcd V;
};
ComplexSvd svd_with_right_vectors(const Eigen::MatrixXcd& M);

/// The eigenvalues of a square real matrix (Hessenberg reduction and shifted QR; no eigenvectors).
Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& A);

}  // namespace ffr::lti
