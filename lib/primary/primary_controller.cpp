#include "primary/primary_controller.hpp"

#include "io/errors.hpp"

namespace ffr::primary {

std::complex<double> primary_transfer_function(const PrimaryParameters& p,
                                               const ConverterSettings& c, std::complex<double> s) {
  return (1.0 - p.gamma) * p.kbar_d / (1.0 + c.t_d_s * s) +
         p.gamma * (2.0 * p.h_c * s + p.d_c) / (1.0 + c.t_c_s * s);
}

ClosedLoop close_primary_loop(const model::Model& m, const std::vector<PrimaryParameters>& params,
                              const ConverterSettings& converter) {
  const int n = m.num_states(), nr = m.num_regions(), ny = static_cast<int>(m.C.rows());
  if (static_cast<int>(params.size()) != nr) {
    throw InputError("close_primary_loop: " + std::to_string(params.size()) +
                     " primary parameter sets for " + std::to_string(nr) + " regions");
  }
  const int N = n + 2 * nr;
  ClosedLoop cl;
  cl.A = Eigen::MatrixXd::Zero(N, N);
  cl.A.topLeftCorner(n, n) = m.A;
  cl.B_disturbance = Eigen::MatrixXd::Zero(N, nr);
  cl.B_disturbance.topRows(n) = m.B_disturbance;
  cl.B_ibr = Eigen::MatrixXd::Zero(N, nr);
  cl.B_ibr.topRows(n) = m.B_ibr;
  cl.C = Eigen::MatrixXd::Zero(ny + nr, N);
  cl.C.topLeftCorner(ny, n) = m.C;
  for (int i = 0; i < nr; ++i) {
    const PrimaryParameters& p = params[static_cast<std::size_t>(i)];
    const PrimaryBlock<double> b = primary_block(p.h_c, p.d_c, p.kbar_d, p.gamma, converter);
    const int f = m.regions[static_cast<std::size_t>(i)].frequency_state;
    const int z = n + 2 * i;
    const Eigen::VectorXd bu = m.B_ibr.col(i);
    // e = -Δf; u = C z + D e.
    Eigen::RowVectorXd u_row = Eigen::RowVectorXd::Zero(N);
    u_row(f) = -b.D;
    u_row.segment(z, 2) = b.C;
    cl.A.topRows(n) += bu * u_row;
    cl.A.block(z, z, 2, 2) = b.A;
    cl.A.block(z, f, 2, 1) = -b.B;
    cl.C.row(ny + i) = u_row;
  }
  return cl;
}

}  // namespace ffr::primary
