// Fuzz target: mpc::load_mpc_config (ffr.mpc/1) for the KSA regions (the seeds' grid).
#include "fuzz_support.hpp"
#include "mpc/mpc_settings.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> regions{"Central", "Eastern", "Southern", "Western"};
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    const ffr::mpc::MpcConfig c = ffr::mpc::load_mpc_config(path, regions);
    using ffr::fuzz::check_number;
    const auto& m = c.mpc;
    if (m.q_diag.size() != regions.size() || m.r_diag.size() != regions.size()) {
      std::fprintf(stderr, "fuzz: q/r weights not one per region\n");
      std::abort();
    }
    ffr::fuzz::check_numbers(m.q_diag, "q");
    ffr::fuzz::check_numbers(m.r_diag, "r");
    for (double v : {m.dt_s, m.eta_frequency, m.eta_rocof, m.eta_tie, m.eta_scheduled,
                     m.slack_quadratic_weight, m.frequency_band_hz, m.rocof_limit_hz_per_s,
                     m.tie_limit_pu, m.slew_pu_per_step, m.p_star, m.scheduled_band_pu})
      check_number(v, "mpc settings");
    ffr::fuzz::check_matrix(c.observer.Q, "observer.Q");
    ffr::fuzz::check_matrix(c.observer.R, "observer.R");
    check_number(c.observer.q_scale, "observer.q_scale");
    check_number(c.observer.r_scale, "observer.r_scale");
    check_number(c.observer.hautus_tolerance, "observer.hautus_tolerance");
    check_number(c.qp.feasibility_tolerance, "qp.feasibility_tolerance");
  });
}
