// Fuzz target: primary::load_design_settings (ffr.primary-design/1).
#include "fuzz_support.hpp"
#include "primary/primary_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    ffr::primary::DesignSettings s;
    ffr::primary::load_design_settings(path, s);
    using ffr::fuzz::check_number;
    check_number(s.converter.t_d_s, "converter.t_d_s");
    check_number(s.converter.t_c_s, "converter.t_c_s");
    check_number(s.converter.r_d_pu, "converter.r_d_pu");
    for (double v : {s.cost.horizon_s, s.cost.disturbance_pu, s.cost.mu_frequency,
                     s.cost.mu_rocof, s.cost.mu_effort, s.cost.nadir_dt_s})
      check_number(v, "cost");
    ffr::fuzz::check_numbers(s.bounds.lower, "bounds");
    ffr::fuzz::check_numbers(s.bounds.upper, "bounds");
    check_number(s.local.relative_tolerance, "local.relative_tolerance");
    check_number(s.local.constraint_tolerance, "local.constraint_tolerance");
    check_number(s.nadir_margin_hz, "nadir_margin_hz");
    for (const auto& [region, t] : s.reference) {
      for (double v : {t.h_c, t.d_c, t.kbar_d, t.gamma}) check_number(v, "reference");
    }
  });
}
