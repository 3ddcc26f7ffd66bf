// In-process benchmark of design-primary: where the time of a design goes (one cost evaluation,
// its gradient by reverse mode and by the complex step, the sampled nadir and its two gradients,
// the identifiability post-processing) and the whole multistart design per case, with the
// number of starts and of cost evaluations. Usage:
//   ffr_bench_primary CASE... [--repeat N] [--threads K] [--report FILE.md]
// CASE = LABEL=GRID=SETTINGS (a grid file and a ffr.primary-design/1 settings file).
#include <sys/resource.h>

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
#include "primary/primary_io.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using namespace ffr::primary;

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

template <class F>
double median_ms(int repeat, F&& f) {
  std::vector<double> ms;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

struct Case {
  std::string label, grid, settings;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<Case> cases;
  int repeat = 3, threads = 0;
  std::string report;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--report") && i + 1 < argc) {
      report = argv[++i];
    } else {
      const std::string a = argv[i];
      const auto p1 = a.find('='), p2 = a.find('=', p1 == std::string::npos ? 0 : p1 + 1);
      if (p1 == std::string::npos || p2 == std::string::npos) {
        std::fprintf(stderr, "error: %s: expected LABEL=GRID=SETTINGS\n", argv[i]);
        return 2;
      }
      cases.push_back({a.substr(0, p1), a.substr(p1 + 1, p2 - p1 - 1), a.substr(p2 + 1)});
    }
  }
  if (cases.empty()) {
    std::fprintf(stderr,
                 "usage: ffr_bench_primary LABEL=GRID=SETTINGS... [--repeat N] [--threads K] "
                 "[--report FILE.md]\n");
    return 2;
  }
  try {
    std::string out = "## ffr_bench_primary: design-primary (median of " +
                      std::to_string(repeat) + " in-process runs)\n\n";
    out +=
        "| case | regions | states/region | starts | constraint | cost evals | wall [s] | CPU "
        "[s] |\n|---|---|---|---|---|---|---|---|\n";
    std::string parts =
        "\n### One evaluation (region 0 of each case, at the centre of the bounds; median of 50)\n\n"
        "| case | cost [ms] | cost+grad reverse [ms] | cost+grad complex step [ms] | nadir [ms] | "
        "nadir+grad reverse [ms] | nadir+grad complex step [ms] | representative [ms] |\n"
        "|---|---|---|---|---|---|---|---|\n";
    char buf[1024];
    for (const Case& c : cases) {
      const ffr::model::Grid grid = ffr::model::load_grid(c.grid);
      DesignSettings s;
      load_design_settings(c.settings, s);
      if (threads > 0) s.threads = threads;
      PrimaryDesign d;
      double cpu = 0.0;
      std::string refused;
      const double wall = median_ms(repeat, [&] {
        const double c0 = cpu_seconds();
        try {
          d = design_primary(grid, s);
        } catch (const ffr::InputError& e) {  // an infeasible constraint: timed all the same
          refused = e.what();
        }
        cpu = cpu_seconds() - c0;
      });
      long evals = 0;
      for (const auto& r : d.regions)
        for (const auto& st : r.starts) evals += st.evaluations;
      const RegionProblem p = make_region_problem(ffr::model::build_isolated_region_model(grid, 0),
                                                  s.converter, s.cost);
      const char* what = !s.nadir_constraint ? "-"
                         : s.nadir_model == NadirModel::kInterconnected
                             ? "interconnected"
                             : s.nadir_event == NadirEvent::kDesignStep ? "isolated, design step"
                                                                        : "isolated, incident";
      std::snprintf(buf, sizeof(buf), "| %s | %zu | %ld | %d | %s | %s | %.3f | %.3f |\n",
                    c.label.c_str(), grid.regions.size(), static_cast<long>(p.A.rows()), s.starts,
                    what, refused.empty() ? std::to_string(evals).c_str() : "refused (infeasible)",
                    1e-3 * wall, cpu);
      out += buf;
      if (!refused.empty()) std::fprintf(stderr, "%s: %s\n", c.label.c_str(), refused.c_str());
      PrimaryParameters th;
      th.h_c = 0.5 * (s.bounds.lower[0] + s.bounds.upper[0]);
      th.d_c = 0.5 * (s.bounds.lower[1] + s.bounds.upper[1]);
      th.kbar_d = 0.5 * (s.bounds.lower[2] + s.bounds.upper[2]);
      th.gamma = 0.5 * (s.bounds.lower[3] + s.bounds.upper[3]);
      std::array<double, 4> g{};
      volatile double sink = 0.0;
      const int n = 50;
      const double t_cost = median_ms(n, [&] { sink = design_cost(p, th); });
      const double t_grad = median_ms(n, [&] { sink = design_cost_gradient(p, th, g); });
      const double t_grad_cs =
          median_ms(n, [&] { sink = design_cost_gradient_complex_step(p, th, g); });
      const double t_nadir = median_ms(n, [&] { sink = isolated_nadir_hz(p, th); });
      const double t_ngrad = median_ms(n, [&] { sink = isolated_nadir_gradient(p, th, g); });
      const double t_ngrad_cs =
          median_ms(n, [&] { sink = isolated_nadir_gradient_complex_step(p, th, g); });
      const double k = (1 - th.gamma) * th.kbar_d + th.gamma * th.d_c, m = 2 * th.gamma * th.h_c;
      const double t_rep = median_ms(n, [&] {
        const auto r = representative(k, m, s.bounds);
        sink = r ? r->h_c : 0.0;
      });
      (void)sink;
      std::snprintf(buf, sizeof(buf),
                    "| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n", c.label.c_str(),
                    t_cost, t_grad, t_grad_cs, t_nadir, t_ngrad, t_ngrad_cs, t_rep);
      parts += buf;
    }
    out += parts;
    std::fputs(out.c_str(), stdout);
    if (!report.empty()) ffr::io::write_file_atomic(report, out);
  } catch (const ffr::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
