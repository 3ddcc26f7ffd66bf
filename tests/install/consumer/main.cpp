// ffr_consumer SCENARIO: a program outside the tree that uses an installed ffr
// (tests/install/consumer_test.sh, docs/install.md). It loads an open-loop scenario and its grid,
// builds the full-order model and runs the scenario with CVODE (ffr::runtime), then computes the
// model's Hankel singular values from ΔP to the outputs with SLICOT (ffr::design). It prints
// `name value` lines: the outputs at the end of the run and the Hankel singular values.
#include <cstdio>
#include <exception>
#include <ffr/io/errors.hpp>
#include <ffr/lti/gramians.hpp>
#include <ffr/model/grid.hpp>
#include <ffr/model/model_builder.hpp>
#include <ffr/sim/open_loop.hpp>
#include <ffr/sim/scenario.hpp>
#include <ffr/version.hpp>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: ffr_consumer SCENARIO\n");
    return 2;
  }
  try {
    ffr::sim::Scenario scenario = ffr::sim::load_scenario(argv[1]);
    const ffr::model::Model model =
        ffr::model::build_model(ffr::model::load_grid(scenario.grid_path));
    std::vector<std::string> regions;
    for (const auto& region : model.regions) regions.push_back(region.name);
    ffr::sim::resolve_events(scenario, regions);
    const ffr::sim::OpenLoopResult run = ffr::sim::simulate_open_loop(model, scenario);
    const auto& series = run.series;
    const Eigen::Index last = series.outputs.rows() - 1;
    std::printf("version %s\n", ffr::kVersion);
    std::printf("states %d\n", model.num_states());
    std::printf("t_end_s %.17g\n", series.t_s.back());
    for (Eigen::Index k = 0; k < series.outputs.cols(); ++k)
      std::printf("y.%s %.17g\n", model.output_names[k].c_str(), series.outputs(last, k));
    const ffr::lti::StateSpace sys{model.A, model.B_disturbance, model.C};
    const Eigen::VectorXd hsv = ffr::lti::hankel_singular_values(sys);
    for (Eigen::Index k = 0; k < hsv.size(); ++k) std::printf("hsv.%ld %.17g\n", long(k), hsv(k));
  } catch (const ffr::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
