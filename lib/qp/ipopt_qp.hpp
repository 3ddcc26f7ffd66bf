#pragma once
/// @file ipopt_qp.hpp
/// The Ipopt QP backend (design libraries: it links Ipopt): the general reference solver of the
/// QP interface in qp.hpp. The runtime libraries never name it.
#include <memory>

#include "qp/qp.hpp"

namespace ffr::qp {

/// Ipopt (qp/ipopt_qp.cpp): the general reference backend; handles a semidefinite H.
std::unique_ptr<QpSolver> make_ipopt_qp_solver();

/// Makes "ipopt" available to make_solver in this program (ffr calls it at start).
void register_ipopt_qp_solver();

}  // namespace ffr::qp
