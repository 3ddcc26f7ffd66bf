// In-process benchmark of the foundation stages: loading and building the model of a grid, and
// a 30 s open-loop run (CVODE) of a scenario. Reports min / median / max wall time over
// repetitions, and the CVODE statistics. Usage:
//   ffr_bench GRID SCENARIO [--repeat N] [--report FILE.md]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"
#include "primary/primary_design.hpp"
#include "reduce/reduction.hpp"
#include "sim/open_loop.hpp"
#include "sim/scenario.hpp"
#include "sim/sim_output.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Summary {
  double min_ms, median_ms, max_ms;
};

Summary summarise(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v.front(), v[v.size() / 2], v.back()};
}

template <class F>
Summary time_it(int repeat, F&& f) {
  std::vector<double> ms;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return summarise(ms);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: ffr_bench GRID SCENARIO [--repeat N] [--report FILE.md]\n");
    return 2;
  }
  const std::string grid_path = argv[1], scenario_path = argv[2];
  int repeat = 20;
  std::string report;
  for (int i = 3; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--report") && i + 1 < argc)
      report = argv[++i];
    else {
      std::fprintf(stderr, "error: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  try {
    ffr::model::Model model;
    const Summary build =
        time_it(repeat, [&] { model = ffr::model::build_model(ffr::model::load_grid(grid_path)); });
    ffr::sim::Scenario scenario = ffr::sim::load_scenario(scenario_path);
    std::vector<std::string> names;
    for (const auto& r : model.regions) names.push_back(r.name);
    ffr::sim::resolve_events(scenario, names);
    ffr::sim::OpenLoopResult result;
    const Summary run =
        time_it(repeat, [&] { result = ffr::sim::simulate_open_loop(model, scenario); });
    const ffr::model::Grid grid = ffr::model::load_grid(grid_path);
    int reduced_states = 0;
    const Summary reduce = time_it(repeat, [&] {
      reduced_states = static_cast<int>(ffr::reduce::reduce_model(grid, {}).A.rows());
    });
    int best_starts = 0, starts = 0;
    const Summary design = time_it(std::min(repeat, 5), [&] {
      const ffr::primary::PrimaryDesign d = ffr::primary::design_primary(grid, {});
      best_starts = starts = 0;
      for (const auto& r : d.regions) {
        best_starts += r.starts_at_best;
        starts += static_cast<int>(r.starts.size());
      }
    });
    std::string csv;
    const Summary out = time_it(repeat, [&] {
      auto metrics = ffr::sim::compute_run_metrics(model, scenario, result.series);
      csv = ffr::sim::timeseries_csv(model, result.series);
    });
    char buf[2048];
    std::snprintf(
        buf, sizeof(buf),
        "## ffr_bench: %s, %s (%d repetitions, in process)\n\n"
        "| stage | min [ms] | median [ms] | max [ms] |\n|---|---|---|---|\n"
        "| load grid + build model (%d states) | %.3f | %.3f | %.3f |\n"
        "| open-loop run, %.0f s, %zu samples | %.3f | %.3f | %.3f |\n"
        "| metrics + CSV text | %.3f | %.3f | %.3f |\n"
        "| reduce model (minimal realisation, balanced truncation, H-inf errors, RMSE) -> %d "
        "states | %.3f | %.3f | %.3f |\n"
        "| design-primary, 20 starts x 4 regions, NLopt, 2 threads (%d of %d starts at the best; "
        "min(N, 5) repetitions) | %.3f | %.3f | %.3f |\n\n"
        "CVODE: %ld steps, %ld rhs evaluations, %ld Jacobian evaluations, %ld error-test "
        "failures, %ld re-initialisations per run.\n",
        grid_path.c_str(), scenario_path.c_str(), repeat, model.num_states(), build.min_ms,
        build.median_ms, build.max_ms, scenario.duration_s, result.series.t_s.size(), run.min_ms,
        run.median_ms, run.max_ms, out.min_ms, out.median_ms, out.max_ms, reduced_states,
        reduce.min_ms, reduce.median_ms, reduce.max_ms, best_starts, starts, design.min_ms,
        design.median_ms, design.max_ms, result.stats.steps, result.stats.rhs_evaluations,
        result.stats.jacobian_evaluations, result.stats.error_test_failures,
        result.stats.reinitialisations);
    std::fputs(buf, stdout);
    if (!report.empty()) ffr::io::write_file_atomic(report, buf);
  } catch (const ffr::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
