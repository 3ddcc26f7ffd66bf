// Fuzz target: study::load_study (ffr.study/1). The input is written into the fixture folder's
// configs/studies/, so the seeds' variants (../scenarios/*.json) and their grids resolve to
// valid files and the fuzzer explores the study document.
#include "fuzz_support.hpp"
#include "study/study.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path =
      ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/configs/studies");
  return ffr::fuzz::run([&] {
    const ffr::study::Study st = ffr::study::load_study(path);
    const auto& m = st.monte_carlo;
    for (double v : {m.magnitude_min_pu, m.magnitude_max_pu, m.time_min_s, m.time_max_s,
                     m.second_event_probability, m.second_delay_min_s, m.second_delay_max_s})
      ffr::fuzz::check_number(v, "monte_carlo");
  });
}
