// Fuzz target: model::load_grid (ffr.grid/1) on the input document.
#include "fuzz_support.hpp"
#include "model/grid.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/tmp");
  return ffr::fuzz::run([&] {
    const ffr::model::Grid g = ffr::model::load_grid(path);
    using ffr::fuzz::check_number;
    check_number(g.f0_hz, "f0_hz");
    check_number(g.system_base_gw, "system_base_gw");
    check_number(g.ufls_threshold_hz, "ufls_threshold_hz");
    check_number(g.synchronizing_angle_deg, "synchronizing_angle_deg");
    for (const auto& r : g.regions) {
      check_number(r.damping_pu, "regions[].damping_pu");
      check_number(r.ibr_capacity_gw, "regions[].ibr_capacity_gw");
      if (r.reference_inertia_h_s) check_number(*r.reference_inertia_h_s, "reference_inertia_h_s");
      check_number(r.base_gw(), "regions[].base_gw()");
      check_number(r.inertia_h_s(), "regions[].inertia_h_s()");
      check_number(r.ibr_share(), "regions[].ibr_share()");
      for (const auto& u : r.units) {
        check_number(u.capacity_gw, "units[].capacity_gw");
        check_number(u.inertia_h_s, "units[].inertia_h_s");
        for (const auto& [name, value] : u.parameters) check_number(value, "units[].parameters");
      }
    }
    for (const auto& t : g.tie_lines) {
      check_number(t.capacity_gw, "tie_lines[].capacity_gw");
      check_number(t.synchronizing_gw, "tie_lines[].synchronizing_gw");
      check_number(t.limit_pu, "tie_lines[].limit_pu");
    }
  });
}
