// The PI-AGC baseline on its own: the ACE integrator rows against the ACE formed from the
// model's outputs, and the dispatch law against values worked by hand.
#include <catch2/catch.hpp>
#include <random>

#include "closedloop/pi_agc.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;

TEST_CASE("PI-AGC: the integrator rows are the area control error of every region",
          "[closedloop][agc]") {
  for (const char* grid : {"ksa-2030.json", "chain3-hydro.json"}) {
    CAPTURE(grid);
    const model::Model m = model::build_model(test::load_config(grid));
    const int N = m.num_regions(), L = m.num_tie_lines(), n = m.num_states();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N + 3, n);
    closedloop::add_ace_integrators(m, 3, A);
    CHECK(A.topRows(3).isZero(0.0));  // nothing outside its rows
    std::mt19937_64 rng(7);
    std::normal_distribution<double> g;
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd x(n);
      for (int j = 0; j < n; ++j) x(j) = g(rng);
      // Oracle: the outputs y = C x (Δf in pu, then the tie flows in pu of S_base) and the
      // ACE's definition, with each line's flow leaving its "from" region.
      const Eigen::VectorXd y = m.C * x;
      Eigen::VectorXd ace(N);
      for (int i = 0; i < N; ++i) ace(i) = m.regions[static_cast<std::size_t>(i)].beta_pu * y(i);
      for (int l = 0; l < L; ++l) {
        const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
        const double p_gw = y(N + l) * m.system_base_gw;
        ace(t.from_region) += p_gw / m.regions[static_cast<std::size_t>(t.from_region)].base_gw;
        ace(t.to_region) -= p_gw / m.regions[static_cast<std::size_t>(t.to_region)].base_gw;
      }
      const Eigen::VectorXd rows = A.bottomRows(N) * x;
      // Tolerance 1e-12 relative: the same few products summed in another order.
      CHECK((rows - ace).norm() <= 1e-12 * std::max(1.0, ace.norm()));
      // Property: the tie terms cancel in the system-wide sum Σ S_T(i) (ACE_i − β_i Δf_i).
      double tie_power = 0.0;
      for (int i = 0; i < N; ++i) {
        const auto& r = m.regions[static_cast<std::size_t>(i)];
        tie_power += r.base_gw * (rows(i) - r.beta_pu * y(i));
      }
      CHECK(std::abs(tie_power) <= 1e-12 * m.system_base_gw * (1.0 + y.tail(L).cwiseAbs().sum()));
    }
  }
}

TEST_CASE("PI-AGC: the dispatch is -K_I integral(ACE) / lambda, clipped to the headroom",
          "[closedloop][agc]") {
  // K_I = 0.1 1/s, P* = 0.8 (headroom μ in [-0.8, 0.2]); λ = 0.5, 0.25 and 0 (no IBR).
  const closedloop::PiAgc agc(0.1, 0.8, {0.5, 0.25, 0.0});
  Eigen::VectorXd u(3);
  Eigen::VectorXd integral(3), u_prim(3);
  integral << 0.2, -0.04, 0.0;
  u_prim << 0.05, -0.1, 0.0;
  agc.dispatch(integral, u_prim, u);
  // By hand: -0.1 * 0.2 / 0.5 = -0.04 inside [-0.85, 0.15]; -0.1 * -0.04 / 0.25 = 0.016 inside
  // [-0.7, 0.3]; 0 for no error.
  CHECK(u(0) == Approx(-0.04).epsilon(1e-15));
  CHECK(u(1) == Approx(0.016).epsilon(1e-15));
  CHECK(u(2) == 0.0);
  // Clipped: the command would push μ = u_prim + u outside the headroom.
  integral << -2.0, 4.0, 1e-3;
  agc.dispatch(integral, u_prim, u);
  CHECK(u(0) == Approx(0.2 - 0.05).epsilon(1e-15));   // 0.4 clipped to 1 - P* - u_prim
  CHECK(u(1) == Approx(-0.8 + 0.1).epsilon(1e-15));   // -1.6 clipped to -P* - u_prim
  CHECK(u(2) == Approx(-0.8).epsilon(1e-15));          // λ = 0 taken as 1e-9: a huge command
}
