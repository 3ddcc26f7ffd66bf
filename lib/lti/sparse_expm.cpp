// e^M for a large, mostly zero M (lti/dense.hpp, expm): scaling and squaring with a Taylor
// polynomial in sparse arithmetic. A large grid's loop is sparse (its regions meet through few
// tie-lines) and over one interval its exponential decays fast with the distance between
// regions, so every product here has few non-zeros: at 100 regions (1361 loop states, one
// 0.01 s interval) this takes milliseconds where the dense Padé approximant took 3 s.
//
// X = M / 2^s with ‖X‖₁ <= 1/2; T = Σ_{k<=18} X^k / k!, whose truncation error is below
// 0.5^19 / 19! = 1.6e-23 (relative to ‖T‖ >= e^{-1/2}), far below round-off; then s squarings.
// After each product the entries at or below 1e-3 eps × the largest (in the Taylor sum: 1e-3 eps,
// at most 2e-3 eps of its largest entry, which is at least 1/2) are dropped: a small fraction of
// the round-off of the largest entry, so the result differs from the exact one by a few ulps of
// its largest entry, as the dense approximant's does (the tests compare them).
#include <Eigen/Sparse>
#include <cmath>
#include <limits>

#include "lti/dense.hpp"

namespace ffr::lti {
namespace {

using Sparse = Eigen::SparseMatrix<double>;

constexpr int kTaylorDegree = 18;
constexpr double kPruneRelative = 1e-3 * std::numeric_limits<double>::epsilon();

double max_abs(const Sparse& m) {
  double v = 0.0;
  for (int k = 0; k < m.outerSize(); ++k)
    for (Sparse::InnerIterator it(m, k); it; ++it) v = std::max(v, std::abs(it.value()));
  return v;
}

// m without its entries at or below `floor` (Eigen: |v| <= reference × epsilon is dropped).
Sparse pruned(Sparse m, double floor) {
  m.prune(floor, 1.0);
  return m;
}

}  // namespace

bool expm_takes_sparse(const Eigen::MatrixXd& M) {
  const Eigen::Index n = M.rows();
  return n >= kSparseExpmMinSize && M.allFinite() && 20 * (M.array() != 0.0).count() <= M.size();
}

Eigen::MatrixXd sparse_expm(const Eigen::MatrixXd& M) {
  const Eigen::Index n = M.rows();
  const double norm1 = n > 0 ? M.cwiseAbs().colwise().sum().maxCoeff() : 0.0;
  const int s = norm1 > 0.5 ? static_cast<int>(std::ceil(std::log2(norm1 / 0.5))) : 0;
  const Sparse X = (M * std::ldexp(1.0, -s)).sparseView(0.0, 0.0);
  Sparse I(n, n);
  I.setIdentity();
  Sparse T = I, P = I;
  // max|T| >= 1/2 (its diagonal): the floor is at most 2e-3 eps of T's largest entry.
  for (int k = 1; k <= kTaylorDegree; ++k) {
    P = pruned(Sparse(P * X) / static_cast<double>(k), kPruneRelative);
    if (P.nonZeros() == 0) break;
    T += P;
  }
  for (int i = 0; i < s; ++i) {
    Sparse T2 = T * T;
    T = pruned(T2, kPruneRelative * max_abs(T2));
  }
  return Eigen::MatrixXd(T);
}

}  // namespace ffr::lti
