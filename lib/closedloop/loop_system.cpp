#include "closedloop/loop_system.hpp"

#include "closedloop/pi_agc.hpp"

#include <stdexcept>

namespace ffr::closedloop {

std::string LoopSystem::describe_state(Eigen::Index j) const {
  return "X[" + std::to_string(j) + "] \"" + state_names[static_cast<std::size_t>(j)] + "\"";
}

LoopSystem assemble_loop(const model::Model& m, const primary::PrimaryArtifact* primary,
                         const mpc::Controller* k, bool agc) {
  const int N = m.num_regions(), L = m.num_tie_lines(), n = m.num_states();
  LoopSystem s;
  if (primary) {
    const primary::ClosedLoop cl = primary::close_primary_loop(m, primary->theta, primary->converter);
    s.plant_A = cl.A;
    s.plant_B_disturbance = cl.B_disturbance;
    s.plant_B_ibr = cl.B_ibr;
    s.C_outputs = cl.C.topRows(N + L);
    s.C_primary = cl.C.bottomRows(N);
  } else {
    s.plant_A = m.A;
    s.plant_B_disturbance = m.B_disturbance;
    s.plant_B_ibr = m.B_ibr;
    s.C_outputs = m.C;
    s.C_primary = Eigen::MatrixXd::Zero(N, n);
  }
  StateLayout& lay = s.layout;
  const Eigen::Index np = s.plant_A.rows();
  const Eigen::Index nz = k ? k->observer_A.rows() : 0;
  lay.plant = {0, n};
  lay.primary = {n, np - n};
  lay.observer = {np, nz};
  lay.reduced_estimate = {np, k ? nz - N : 0};
  lay.disturbance_estimate = {np + nz - (k ? N : 0), k ? N : 0};
  lay.agc = {np + nz, agc ? N : 0};
  lay.size = np + nz + lay.agc.size;

  s.A = Eigen::MatrixXd::Zero(lay.size, lay.size);
  s.B_disturbance = Eigen::MatrixXd::Zero(lay.size, N);
  s.B_ibr = Eigen::MatrixXd::Zero(lay.size, N);
  s.A.topLeftCorner(np, np) = s.plant_A;
  s.B_disturbance.topRows(np) = s.plant_B_disturbance;
  s.B_ibr.topRows(np) = s.plant_B_ibr;
  if (k) {
    // ż = (A_o − M C_o) z + M y + B_o μ,  μ = C_ν x + u.
    const Eigen::MatrixXd& M = k->observer_gain;
    s.A.block(np, np, nz, nz) = k->observer_A - M * k->observer_C;
    s.A.block(np, 0, nz, np) = M * s.C_outputs + k->observer_B_ibr * s.C_primary;
    s.B_ibr.middleRows(np, nz) = k->observer_B_ibr;
  }
  if (agc) add_ace_integrators(m, lay.agc.first, s.A);

  s.state_names.reserve(static_cast<std::size_t>(lay.size));
  for (Eigen::Index j = 0; j < lay.size; ++j) {
    std::string name;
    if (j < n) {
      name = m.state_names[static_cast<std::size_t>(j)];
    } else if (j < np) {
      const Eigen::Index q = j - n;
      name = "primary." + m.regions[static_cast<std::size_t>(q / 2)].name +
             (q % 2 == 0 ? ".z_d" : ".z_c");
    } else if (j < np + nz) {
      name = "observer." + k->observer_state_names[static_cast<std::size_t>(j - np)];
    } else {
      name = "agc." + m.regions[static_cast<std::size_t>(j - np - nz)].name + ".integral_ace";
    }
    s.state_names.push_back(std::move(name));
  }
  return s;
}

// ---- Remark 3 hand-over (Remark 3) --------------------------------------------------------------
PrimaryInputs cut_primary_inputs(const LoopSystem& loop, const model::Model& m,
                                 const primary::PrimaryArtifact& primary,
                                 const mpc::Controller* k) {
  const int N = m.num_regions(), n = m.num_states();
  const StateLayout& lay = loop.layout;
  PrimaryInputs p;
  p.E = Eigen::MatrixXd::Zero(lay.size, N);
  p.D.resize(N);
  p.A_open = loop.A;
  p.C_primary_open = loop.C_primary;
  for (int i = 0; i < N; ++i) {
    const primary::PrimaryParameters& th = primary.theta[static_cast<std::size_t>(i)];
    const primary::PrimaryBlock<double> b =
        primary::primary_block(th.h_c, th.d_c, th.kbar_d, th.gamma, primary.converter);
    const int fs = m.regions[static_cast<std::size_t>(i)].frequency_state;
    Eigen::RowVectorXd unit = Eigen::RowVectorXd::Zero(n);
    unit(fs) = 1.0;
    if (m.C.row(i) != unit)
      throw std::logic_error("cut_primary_inputs: the frequency of region " + std::to_string(i) +
                             " is not one plant state");
    p.D(i) = b.D;
    p.E.col(i).head(lay.plant.size) = loop.plant_B_ibr.col(i).head(lay.plant.size) * b.D;
    p.E.col(i).segment(lay.primary.first + 2 * i, 2) = b.B;
    if (k && lay.observer.size > 0)
      p.E.col(i).segment(lay.observer.first, lay.observer.size) = k->observer_B_ibr.col(i) * b.D;
    p.A_open.col(fs) += p.E.col(i);
    p.C_primary_open(i, fs) += b.D;
  }
  return p;
}

}  // namespace ffr::closedloop
