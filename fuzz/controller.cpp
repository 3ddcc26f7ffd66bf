// Fuzz target: mpc::read_controller (controller.json, ffr.controller/1).
#include "fuzz_support.hpp"
#include "mpc/controller.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    const ffr::mpc::Controller c = ffr::mpc::read_controller(path);
    using ffr::fuzz::check_matrix;
    using ffr::fuzz::check_number;
    check_number(c.f0_hz, "f0_hz");
    ffr::fuzz::check_numbers(c.ibr_share, "ibr_share");
    check_matrix(c.observer_A, "observer.A");
    check_matrix(c.observer_B_ibr, "observer.B_ibr");
    check_matrix(c.observer_C, "observer.C");
    check_matrix(c.observer_gain, "observer.gain");
    if (c.observer_error_eigenvalues.hasNaN()) ffr::fuzz::nan_found("observer eigenvalues");
    for (const auto& t : c.theta) {
      for (double v : {t.h_c, t.d_c, t.kbar_d, t.gamma}) check_number(v, "theta");
    }
    const auto& p = c.prediction;
    check_number(p.dt_s, "prediction.dt_s");
    for (const Eigen::MatrixXd* m : {&p.Phi, &p.Gamma_u, &p.Gamma_d, &p.C_f, &p.C_t, &p.C_nu})
      check_matrix(*m, "prediction matrix");
    const auto& q = c.qp;
    for (const Eigen::MatrixXd* m : {&q.H, &q.G, &q.A, &q.E}) check_matrix(*m, "qp matrix");
    check_matrix(q.c, "qp.c");
    check_matrix(q.lower, "qp.lower");
    check_matrix(q.upper, "qp.upper");
    if (q.G.rows() != q.H.rows() || q.H.rows() != q.H.cols() || q.A.cols() != q.H.rows() ||
        q.E.rows() != q.A.rows() || q.E.cols() != q.G.cols() || q.c.size() != q.H.rows() ||
        q.lower.size() != q.A.rows() || q.upper.size() != q.A.rows()) {
      std::fprintf(stderr, "fuzz: controller QP accepted with inconsistent sizes\n");
      std::abort();
    }
    for (double v : {c.settings.dt_s, c.settings.p_star, c.settings.tie_limit_pu,
                     c.prediction_error_exact_hz, c.prediction_error_tustin_hz})
      check_number(v, "controller settings");
  });
}
