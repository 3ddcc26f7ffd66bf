// Fuzz target: primary::read_primary (primary.json, ffr.primary/1).
#include "fuzz_support.hpp"
#include "primary/primary_artifact.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    const ffr::primary::PrimaryArtifact p = ffr::primary::read_primary(path);
    using ffr::fuzz::check_number;
    check_number(p.converter.t_d_s, "converter.t_d_s");
    check_number(p.converter.t_c_s, "converter.t_c_s");
    check_number(p.converter.r_d_pu, "converter.r_d_pu");
    if (p.theta.size() != p.region_names.size()) {
      std::fprintf(stderr, "fuzz: %zu theta for %zu regions\n", p.theta.size(),
                   p.region_names.size());
      std::abort();
    }
    for (const auto& t : p.theta) {
      for (double v : {t.h_c, t.d_c, t.kbar_d, t.gamma}) check_number(v, "theta");
    }
  });
}
