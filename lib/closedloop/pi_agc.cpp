#include "closedloop/pi_agc.hpp"

#include <algorithm>

namespace ffr::closedloop {

void add_ace_integrators(const model::Model& m, Eigen::Index first_row, Eigen::MatrixXd& A) {
  const int N = m.num_regions(), L = m.num_tie_lines();
  for (int i = 0; i < N; ++i) {
    const auto& r = m.regions[static_cast<std::size_t>(i)];
    A(first_row + i, r.frequency_state) = r.beta_pu;
  }
  for (int l = 0; l < L; ++l) {
    const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
    const double sb = m.system_base_gw;
    A(first_row + t.from_region, t.state) +=
        sb / m.regions[static_cast<std::size_t>(t.from_region)].base_gw;
    A(first_row + t.to_region, t.state) -=
        sb / m.regions[static_cast<std::size_t>(t.to_region)].base_gw;
  }
}

PiAgc::PiAgc(double integral_gain, double p_star, std::vector<double> ibr_share)
    : gain_(integral_gain), p_star_(p_star), ibr_share_(std::move(ibr_share)) {}

void PiAgc::dispatch(const Eigen::VectorXd& integral_ace, const Eigen::VectorXd& u_primary,
                     Eigen::VectorXd& u) const {
  for (Eigen::Index j = 0; j < u.size(); ++j) {
    const double cmd =
        -gain_ * integral_ace(j) / std::max(ibr_share_[static_cast<std::size_t>(j)], 1e-9);
    u(j) = std::clamp(cmd, -p_star_ - u_primary(j), 1.0 - p_star_ - u_primary(j));
  }
}

}  // namespace ffr::closedloop
