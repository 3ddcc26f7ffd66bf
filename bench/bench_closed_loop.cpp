// In-process benchmark of the closed loop: for each scenario, the wall time of loading its
// artifacts, the run, the metrics and the output text; then the QPs those runs solved, re-solved
// in sequence by each backend (the active-set solver warm-started as in the runner, and cold;
// Ipopt on the lifted form), with median and p95 solve times. Usage:
//   ffr_bench_closed_loop SCENARIO... [--repeat N] [--ipopt-max K] [--report FILE.md]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "closedloop/closed_loop.hpp"
#include "qp/ipopt_qp.hpp"
#include "closedloop/run_output.hpp"
#include "io/atomic_write.hpp"
#include "io/errors.hpp"
#include "mpc/lifted_qp.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Stats {
  double min = 0, median = 0, p95 = 0, max = 0;
  std::size_t n = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.n = v.size();
  s.min = v.front();
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(v.size())))];
  s.max = v.back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> scenarios;
  int repeat = 10, ipopt_max = 40;
  std::string report;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--ipopt-max") && i + 1 < argc)
      ipopt_max = std::max(0, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--report") && i + 1 < argc)
      report = argv[++i];
    else if (argv[i][0] == '-') {
      std::fprintf(stderr, "error: unknown argument %s\n", argv[i]);
      return 2;
    } else {
      scenarios.push_back(argv[i]);
    }
  }
  if (scenarios.empty()) {
    std::fprintf(stderr,
                 "usage: ffr_bench_closed_loop SCENARIO... [--repeat N] [--ipopt-max K] "
                 "[--report FILE.md]\n");
    return 2;
  }
  try {
    std::string out = "## Closed-loop benchmark (" + std::to_string(repeat) +
                      " repetitions, in process, median [min-max] ms)\n\n"
                      "| scenario | mode | samples | QPs | load artifacts | run | metrics | output "
                      "text | total |\n|---|---|---|---|---|---|---|---|---|\n";
    struct Qp {
      const ffr::closedloop::RunInputs* in;
      Eigen::VectorXd p;
      bool first;
    };
    std::vector<ffr::closedloop::RunInputs> inputs;
    inputs.reserve(scenarios.size());
    std::vector<Qp> sequence;
    double total_median = 0;
    for (const auto& path : scenarios) {
      std::vector<double> t_load, t_run, t_sum, t_out, t_all;
      ffr::closedloop::RunResult r;
      for (int k = 0; k < repeat; ++k) {
        auto t0 = Clock::now();
        ffr::closedloop::RunInputs in = ffr::closedloop::load_run(path);
        t_load.push_back(ms_since(t0));
        auto t1 = Clock::now();
        r = ffr::closedloop::run(in);
        t_run.push_back(ms_since(t1));
        auto t2 = Clock::now();
        const auto s = ffr::closedloop::summarise(in, r);
        t_sum.push_back(ms_since(t2));
        auto t3 = Clock::now();
        const std::string csv = ffr::closedloop::closed_loop_csv(in, r);
        const std::string log = ffr::closedloop::mpc_log_csv(in, r);
        const std::string js = ffr::closedloop::closed_loop_metrics_json(in, r, s).dump(1);
        t_out.push_back(ms_since(t3));
        t_all.push_back(ms_since(t0));
        if (k + 1 == repeat) inputs.push_back(std::move(in));
      }
      const auto& in = inputs.back();
      for (std::size_t j = 0; j < r.solves.size(); ++j)
        sequence.push_back({&in, r.solves[j].parameter, j == 0});
      const Stats a = stats(t_load), b = stats(t_run), c = stats(t_sum), d = stats(t_out),
                  e = stats(t_all);
      total_median += e.median;
      char line[512];
      std::snprintf(line, sizeof line,
                    "| %s | %s | %zu | %zu | %.2f [%.2f-%.2f] | %.2f [%.2f-%.2f] | %.2f | %.2f | "
                    "%.2f [%.2f-%.2f] |\n",
                    in.scenario.name.c_str(),
                    ffr::closedloop::closed_loop_metrics_json(in, r, ffr::closedloop::summarise(in, r))["mode"]
                        .get<std::string>()
                        .c_str(),
                    r.t_s.size(), r.solves.size(), a.median, a.min, a.max, b.median, b.min, b.max,
                    c.median, d.median, e.median, e.min, e.max);
      out += line;
    }
    char line[512];
    std::snprintf(line, sizeof line, "\nSum of the medians over the %zu scenarios: %.1f ms.\n",
                  scenarios.size(), total_median);
    out += line;

    // The QP sequence, re-solved.
    std::vector<double> warm, cold, ipopt, warm_iter, cold_iter;
    double worst_gap = 0.0;
    int ipopt_count = 0;
    auto gi_warm = ffr::qp::make_goldfarb_idnani_solver();
    auto gi_cold = ffr::qp::make_goldfarb_idnani_solver();
    auto ip = ffr::qp::make_ipopt_qp_solver();
    ffr::qp::ActiveSet active;
    bool have = false;
    const ffr::closedloop::RunInputs* current = nullptr;
    ffr::qp::QpProblem problem;
    for (const Qp& q : sequence) {
      const ffr::mpc::Controller& c = *q.in->controller;
      if (q.in != current) {
        current = q.in;
        problem = c.qp.instantiate(q.p);
        active = c.qp.slack_bounds();  // as the runner's first solve
        have = true;
      }
      c.qp.update(q.p, problem);
      const ffr::qp::QpResult rw = gi_warm->solve(problem, c.qp_settings, have ? &active : nullptr);
      active = rw.active;
      have = rw.status == ffr::qp::QpStatus::kSolved;
      warm.push_back(1e3 * rw.solve_time_s);
      warm_iter.push_back(rw.iterations);
      const ffr::qp::QpResult rc = gi_cold->solve(problem, c.qp_settings, nullptr);
      cold.push_back(1e3 * rc.solve_time_s);
      cold_iter.push_back(rc.iterations);
      if (ipopt_count < ipopt_max) {
        const ffr::mpc::LiftedQp l =
            ffr::mpc::lift(c.prediction, c.settings, c.ibr_share, c.f0_hz, q.p);
        const ffr::qp::QpResult ri = ip->solve(l.problem, c.qp_settings);
        ipopt.push_back(1e3 * ri.solve_time_s);
        const double full = rw.objective + l.free_response_cost;
        worst_gap = std::max(worst_gap, std::abs(full - ri.objective) / std::max(0.1, std::abs(full)));
        ++ipopt_count;
      }
    }
    const Stats w = stats(warm), c = stats(cold), ipo = stats(ipopt), wi = stats(warm_iter),
                ci = stats(cold_iter);
    std::snprintf(line, sizeof line,
                  "\n## MPC QPs of these runs (%zu solves), re-solved in sequence\n\n"
                  "| backend | solves | median [ms] | p95 [ms] | max [ms] | median iterations |\n"
                  "|---|---|---|---|---|---|\n",
                  sequence.size());
    out += line;
    std::snprintf(line, sizeof line,
                  "| goldfarb-idnani, warm-started | %zu | %.3f | %.3f | %.3f | %.0f |\n"
                  "| goldfarb-idnani, cold | %zu | %.3f | %.3f | %.3f | %.0f |\n"
                  "| ipopt (lifted QP) | %zu | %.1f | %.1f | %.1f | - |\n\n"
                  "Largest objective gap, active-set vs Ipopt: %.1e (relative, floor 0.1).\n",
                  w.n, w.median, w.p95, w.max, wi.median, c.n, c.median, c.p95, c.max, ci.median,
                  ipo.n, ipo.median, ipo.p95, ipo.max, worst_gap);
    out += line;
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
