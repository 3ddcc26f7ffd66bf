// Fuzz target: reduce::load_reduction_settings (ffr.reduction/1).
#include "fuzz_support.hpp"
#include "reduce/reduction_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    ffr::reduce::ReductionOptions o;
    ffr::reduce::load_reduction_settings(path, o);
    for (double v : {o.energy, o.hinf_bound, o.minimal.tolerance, o.step_magnitude_pu,
                     o.step_horizon_s, o.step_dt_s, o.hinf_relative_tolerance})
      ffr::fuzz::check_number(v, "reduction options");
  });
}
