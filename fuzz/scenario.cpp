// Fuzz target: sim::load_scenario (ffr.scenario/1) on the input document. The input is written
// into the fixture folder's configs/scenarios/, so the references of the seeds (../ksa-2030.json,
// ../../results/ksa/*.json, profile CSVs) resolve to valid files and the fuzzer explores the
// document, not the filesystem.
#include "fuzz_support.hpp"
#include "sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path =
      ffr::fuzz::write_input(data, size, ffr::fuzz::fixtures_dir() + "/configs/scenarios");
  return ffr::fuzz::run([&] {
    const ffr::sim::Scenario s = ffr::sim::load_scenario(path);
    using ffr::fuzz::check_number;
    using ffr::fuzz::check_numbers;
    check_number(s.duration_s, "duration_s");
    for (const auto& e : s.events) {
      check_number(e.time_s, "events[].time_s");
      check_number(e.magnitude_pu, "events[].magnitude_pu");
    }
    check_number(s.integrator.relative_tolerance, "integrator.relative_tolerance");
    check_number(s.integrator.absolute_tolerance, "integrator.absolute_tolerance");
    check_number(s.integrator.max_step_s, "integrator.max_step_s");
    check_number(s.output.step_s, "output.step_s");
    check_number(s.output.rocof_window_s, "output.rocof_window_s");
    check_number(s.output.settling_band_fraction, "output.settling_band_fraction");
    for (const auto& p : s.pseudorandom) {
      check_number(p.start_s, "pseudorandom[].start_s");
      check_number(p.end_s, "pseudorandom[].end_s");
      check_number(p.magnitude_min_pu, "pseudorandom[].magnitude");
      check_number(p.magnitude_max_pu, "pseudorandom[].magnitude");
      check_number(p.duration_min_s, "pseudorandom[].duration");
      check_number(p.duration_max_s, "pseudorandom[].duration");
    }
    for (const auto& n : s.noise) {
      check_number(n.variance_pu2, "noise[].variance_pu2");
      check_number(n.step_s, "noise[].step_s");
    }
    for (const auto& p : s.profiles) {
      check_numbers(p.t_s, "profiles[].t_s");
      check_numbers(p.dp_pu, "profiles[].dp_pu");
    }
    const auto& c = s.control;
    check_number(c.first_instant_s, "control.first_instant_s");
    check_number(c.agc_period_s, "control.agc_period_s");
    check_number(c.agc_integral_gain, "control.agc_integral_gain");
    for (const auto& [region, value] : c.initial_disturbance)
      check_number(value, "control.initial_disturbance_pu");
    check_number(c.detector_threshold_pu, "control.detector_threshold_pu");
    check_number(c.reinit_fraction_min, "control.reinit_fraction");
    check_number(c.reinit_fraction_max, "control.reinit_fraction");
    check_number(c.effort_window_s, "control.effort_window_s");
    check_number(c.deadband.band_hz, "control.deadband.band_hz");  // i21 hand-over
    check_number(c.deadband.hysteresis_hz, "control.deadband.hysteresis_hz");
    check_number(c.deadband.min_dwell_s, "control.deadband.min_dwell_s");
    check_number(c.handover.margin_hz, "control.handover.margin_hz");
  });
}
