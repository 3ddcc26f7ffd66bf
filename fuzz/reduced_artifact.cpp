// Fuzz target: reduce::read_reduced (reduced.json, ffr.reduced/1).
#include "fuzz_support.hpp"
#include "reduce/reduced_artifact.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    const ffr::reduce::ReducedArtifact r = ffr::reduce::read_reduced(path);
    using ffr::fuzz::check_matrix;
    ffr::fuzz::check_number(r.f0_hz, "f0_hz");
    check_matrix(r.A, "A");
    check_matrix(r.B_disturbance, "B_disturbance");
    check_matrix(r.B_ibr, "B_ibr");
    check_matrix(r.C, "C");
    ffr::fuzz::check_numbers(r.ibr_share, "ibr_share");
    const auto n = static_cast<Eigen::Index>(r.region_names.size());
    // The sizes the docstring promises: r x r, r x N, r x N, (N + L) x r with L >= 0.
    if (r.A.rows() != r.A.cols() || r.B_disturbance.rows() != r.A.rows() ||
        r.B_disturbance.cols() != n || r.B_ibr.rows() != r.A.rows() || r.B_ibr.cols() != n ||
        r.C.cols() != r.A.rows() || r.C.rows() < n ||
        static_cast<Eigen::Index>(r.ibr_share.size()) != n) {
      std::fprintf(stderr, "fuzz: reduced artifact accepted with inconsistent sizes\n");
      std::abort();
    }
  });
}
