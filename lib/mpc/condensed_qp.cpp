#include "mpc/condensed_qp.hpp"

#include <limits>

#include "io/errors.hpp"
#include "io/hash.hpp"

namespace ffr::mpc {
using qp::kInf;

qp::QpProblem CondensedQp::instantiate(const Eigen::VectorXd& p) const {
  qp::QpProblem q;
  q.H = H;
  q.A = A;
  q.structure_id = structure_id;
  update(p, q);
  return q;
}

void CondensedQp::update(const Eigen::VectorXd& p, qp::QpProblem& q) const {
  if (p.size() != G.cols()) {
    throw InputError("MPC QP: parameter vector has " + std::to_string(p.size()) +
                     " entries; expected " + std::to_string(G.cols()));
  }
  q.g.noalias() = G * p;
  q.g += c;
  q.lower.noalias() = -E * p;
  q.upper = q.lower;
  q.lower += lower;
  q.upper += upper;
}

qp::ActiveSet CondensedQp::slack_bounds() const {
  qp::ActiveSet a;
  for (std::size_t i = 0; i < row_kind.size(); ++i) {
    if (row_kind[i] == "slack") {
      a.rows.push_back(static_cast<int>(i));
      a.sides.push_back(1);
    }
  }
  return a;
}

void CondensedQp::compute_structure_id() {
  std::string bytes(reinterpret_cast<const char*>(H.data()), sizeof(double) * H.size());
  bytes.append(reinterpret_cast<const char*>(A.data()), sizeof(double) * A.size());
  structure_id = io::hash_prefix_u64(io::sha256_hex(bytes));
  if (structure_id == 0) structure_id = 1;
}

QpSize condensed_size(const MpcSettings& s, int N, int L) {
  const long long Om = s.horizon_steps, nr = s.rocof_window_steps;
  QpSize q;
  q.variables = N * Om + 3LL * N + L;
  q.constraints = 2 * Om * N + 2 * (Om - nr + 1) * N + 2 * Om * L + 4 * Om * N + 3LL * N + L;
  return q;
}

}  // namespace ffr::mpc
