#include "primary/primary_controller.hpp"

#include "io/errors.hpp"

namespace ffr::primary {

std::complex<double> primary_transfer_function(const PrimaryParameters& p,
                                               const ConverterSettings& c, std::complex<double> s) {
  return (1.0 - p.gamma) * p.kbar_d / (1.0 + c.t_d_s * s) +
         p.gamma * (2.0 * p.h_c * s + p.d_c) / (1.0 + c.t_c_s * s);
}

ClosedLoop close_primary_loop(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B_disturbance,
                              const Eigen::MatrixXd& B_ibr, const Eigen::MatrixXd& C_frequency,
                              const Eigen::MatrixXd& C_outputs,
                              const std::vector<PrimaryParameters>& params,
                              const ConverterSettings& converter) {
  const Eigen::Index n = A.rows(), nr = B_ibr.cols(), ny = C_outputs.rows();
  if (static_cast<Eigen::Index>(params.size()) != nr || C_frequency.rows() != nr ||
      C_frequency.cols() != n || B_disturbance.rows() != n || B_ibr.rows() != n ||
      C_outputs.cols() != n) {
    throw InputError("close_primary_loop: " + std::to_string(params.size()) +
                     " primary parameter sets for " + std::to_string(nr) +
                     " regions, or inconsistent model sizes");
  }
  const Eigen::Index N = n + 2 * nr;
  ClosedLoop cl;
  cl.A = Eigen::MatrixXd::Zero(N, N);
  cl.A.topLeftCorner(n, n) = A;
  cl.B_disturbance = Eigen::MatrixXd::Zero(N, B_disturbance.cols());
  cl.B_disturbance.topRows(n) = B_disturbance;
  cl.B_ibr = Eigen::MatrixXd::Zero(N, nr);
  cl.B_ibr.topRows(n) = B_ibr;
  cl.C = Eigen::MatrixXd::Zero(ny + nr, N);
  cl.C.topLeftCorner(ny, n) = C_outputs;
  for (Eigen::Index i = 0; i < nr; ++i) {
    const PrimaryParameters& p = params[static_cast<std::size_t>(i)];
    const PrimaryBlock<double> b = primary_block(p.h_c, p.d_c, p.kbar_d, p.gamma, converter);
    const Eigen::Index z = n + 2 * i;
    const Eigen::RowVectorXd cf = C_frequency.row(i);  // Δf_i = c_f x
    // e = -Δf; u = C z + D e.
    Eigen::RowVectorXd u_row = Eigen::RowVectorXd::Zero(N);
    u_row.head(n) = -b.D * cf;
    u_row.segment(z, 2) = b.C;
    cl.A.block(z, z, 2, 2) = b.A;
    cl.A.block(z, 0, 2, n) = -b.B * cf;
    cl.C.row(ny + i) = u_row;
  }
  cl.A.topRows(n) += B_ibr * cl.C.bottomRows(nr);
  return cl;
}

ClosedLoop close_primary_loop(const model::Model& m, const std::vector<PrimaryParameters>& params,
                              const ConverterSettings& converter) {
  return close_primary_loop(m.A, m.B_disturbance, m.B_ibr, m.C.topRows(m.num_regions()), m.C,
                            params, converter);
}

}  // namespace ffr::primary
