#include "primary/primary_io.hpp"

#include <cmath>
#include <cstdio>

#include "ffr/version.hpp"
#include "io/csv.hpp"
#include "model/model_builder.hpp"

namespace ffr::primary {
namespace {

using io::JsonView;
using io::Range;


void read_range(const JsonView& bounds, const char* key, int i, Bounds& b) {
  if (auto v = bounds.find(key)) {
    if (!v->json().is_array() || v->size() != 2) v->fail("[min, max]");
    b.lower[static_cast<std::size_t>(i)] = v->element(0).as_number(Range::any(), "");
    b.upper[static_cast<std::size_t>(i)] = v->element(1).as_number(Range::any(), "");
    if (b.lower[static_cast<std::size_t>(i)] > b.upper[static_cast<std::size_t>(i)]) {
      v->fail("[min, max] with min <= max");
    }
    if (b.lower[static_cast<std::size_t>(i)] < 0.0) v->fail("a range within [0, inf)");
    if (i == 3 && b.upper[3] > 1.0) v->fail("a range within [0, 1]");
  }
}

}  // namespace

void load_design_settings(const std::string& path, DesignSettings& s) {
  const io::Json doc = io::parse_json_file(path);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.primary-design/1\"";
  if (root.string("schema", schema) != "ffr.primary-design/1")
    root.at("schema", schema).fail(schema);
  root.expect_object({"schema", "converter", "bounds", "cost", "multistart", "solver",
                      "nadir_constraint", "reference"});
  s.settings_file = path;
  if (auto c = root.find("converter")) {
    c->expect_object({"t_d_s", "t_c_s", "r_d_pu"});
    s.converter.t_d_s = c->number_or("t_d_s", s.converter.t_d_s, Range::positive(), "s");
    s.converter.t_c_s = c->number_or("t_c_s", s.converter.t_c_s, Range::positive(), "s");
    s.converter.r_d_pu = c->number_or("r_d_pu", s.converter.r_d_pu, Range::positive(), "pu");
  }
  if (auto b = root.find("bounds")) {
    b->expect_object({"h_c_s", "d_c_pu", "kbar_d_pu", "gamma"});
    read_range(*b, "h_c_s", 0, s.bounds);
    read_range(*b, "d_c_pu", 1, s.bounds);
    read_range(*b, "kbar_d_pu", 2, s.bounds);
    read_range(*b, "gamma", 3, s.bounds);
  }
  if (auto c = root.find("cost")) {
    c->expect_object({"horizon_s", "disturbance_pu", "mu", "frequency_unit", "nadir_dt_s"});
    s.cost.horizon_s =
        c->number_or("horizon_s", s.cost.horizon_s, Range::open_closed(0.0, 1e4), "s");
    s.cost.disturbance_pu =
        c->number_or("disturbance_pu", s.cost.disturbance_pu, Range::closed(-1.0, 1.0), "pu");
    if (s.cost.disturbance_pu == 0.0) c->find("disturbance_pu")->fail("a non-zero step");
    if (auto mu = c->find("mu")) {
      if (!mu->json().is_array() || mu->size() != 3) mu->fail("[mu1, mu2, mu3], each >= 0");
      s.cost.mu_frequency = mu->element(0).as_number(Range::nonnegative(), "");
      s.cost.mu_rocof = mu->element(1).as_number(Range::nonnegative(), "");
      s.cost.mu_effort = mu->element(2).as_number(Range::nonnegative(), "");
    }
    s.cost.frequency_in_hz =
        c->choice_or("frequency_unit", s.cost.frequency_in_hz ? "hz" : "pu", {"pu", "hz"}) == "hz";
    s.cost.nadir_dt_s =
        c->number_or("nadir_dt_s", s.cost.nadir_dt_s, Range::open_closed(0.0, 1.0), "s");
    if (s.cost.horizon_s / s.cost.nadir_dt_s > 1e6) {
      c->fail("horizon_s / nadir_dt_s <= 1e6 samples");
    }
  }
  if (auto m = root.find("multistart")) {
    m->expect_object({"starts", "seed", "threads"});
    s.starts = static_cast<int>(m->integer_or("starts", s.starts, 1, 100000));
    s.seed = static_cast<std::uint64_t>(
        m->integer_or("seed", static_cast<long long>(s.seed), 0, (1LL << 62)));
    s.threads = static_cast<int>(m->integer_or("threads", s.threads, 1, 256));
  }
  if (auto v = root.find("solver")) {
    v->expect_object({"backend", "max_evaluations", "relative_tolerance"});
    s.backend = v->choice_or("backend", s.backend == Backend::kNlopt ? "nlopt" : "ipopt",
                             {"nlopt", "ipopt"}) == "nlopt"
                    ? Backend::kNlopt
                    : Backend::kIpopt;
    s.local.max_evaluations =
        static_cast<int>(v->integer_or("max_evaluations", s.local.max_evaluations, 1, 1000000));
    s.local.relative_tolerance =
        v->number_or("relative_tolerance", s.local.relative_tolerance, Range::open(0.0, 1.0), "");
  }
  if (auto n = root.find("nadir_constraint")) {
    n->expect_object({"enabled", "margin_hz", "event", "model"});
    s.nadir_model = n->choice_or("model",
                                 s.nadir_model == NadirModel::kIsolated ? "isolated"
                                                                        : "interconnected",
                                 {"isolated", "interconnected"}) == "isolated"
                        ? NadirModel::kIsolated
                        : NadirModel::kInterconnected;
    s.nadir_constraint = n->boolean_or("enabled", s.nadir_constraint);
    s.nadir_event =
        n->choice_or("event",
                     s.nadir_event == NadirEvent::kDesignStep ? "design_step"
                                                              : "dimensioning_incident",
                     {"design_step", "dimensioning_incident"}) == "design_step"
            ? NadirEvent::kDesignStep
            : NadirEvent::kDimensioningIncident;
    s.nadir_margin_hz = n->number_or("margin_hz", s.nadir_margin_hz, Range::nonnegative(), "Hz");
  }
  if (auto r = root.find("reference")) {
    r->expect_object({"source", "regions"});
    s.reference_source = r->string_or("source", "", "a string");
    if (auto regs = r->find("regions")) {
      if (!regs->json().is_object()) regs->fail("an object: region name -> parameters");
      for (auto it = regs->json().begin(); it != regs->json().end(); ++it) {
        if (it.key() == "note") continue;
        JsonView p = *regs->find(it.key());
        p.expect_object({"h_c", "d_c", "kbar_d", "gamma"});
        PrimaryParameters q;
        q.h_c = p.number("h_c", Range::nonnegative(), "s");
        q.d_c = p.number("d_c", Range::nonnegative(), "pu");
        q.kbar_d = p.number("kbar_d", Range::nonnegative(), "pu");
        q.gamma = p.number("gamma", Range::closed(0.0, 1.0), "");
        s.reference[it.key()] = q;
      }
    }
  }
}

PrimaryArtifact to_artifact(const PrimaryDesign& d) {
  const DesignSettings& s = d.settings;
  PrimaryArtifact a;
  a.grid_file = d.grid_file;
  a.grid_hash = d.grid_hash;
  a.grid_name = d.grid_name;
  a.converter = s.converter;
  for (const auto& r : d.regions) {
    a.region_names.push_back(r.name);
    a.theta.push_back(r.theta);
  }
  // The design record: everything in primary.json that θ and the converter do not say.
  io::Json j;
  j["ffr_version"] = kVersion;
  j["source"] = {{"settings_file", s.settings_file}};
  j["bounds"] = {{"h_c_s", {s.bounds.lower[0], s.bounds.upper[0]}},
                 {"d_c_pu", {s.bounds.lower[1], s.bounds.upper[1]}},
                 {"kbar_d_pu", {s.bounds.lower[2], s.bounds.upper[2]}},
                 {"gamma", {s.bounds.lower[3], s.bounds.upper[3]}}};
  j["cost"] = {
      {"horizon_s", s.cost.horizon_s},
      {"disturbance_pu", s.cost.disturbance_pu},
      {"mu", {s.cost.mu_frequency, s.cost.mu_rocof, s.cost.mu_effort}},
      {"frequency_unit", s.cost.frequency_in_hz ? "hz" : "pu"},
      {"nadir_dt_s", s.cost.nadir_dt_s},
      {"formula", "(1/T) int_0^T mu1 df^2 + mu2 (d df/dt)^2 + mu3 u_prim^2 dt, region isolated"}};
  j["multistart"] = {{"starts", s.starts}, {"seed", s.seed}};
  j["solver"] = {
      {"backend", s.backend == Backend::kNlopt ? "nlopt" : "ipopt"},
      {"algorithm", s.backend == Backend::kNlopt ? "SLSQP" : "interior point, L-BFGS Hessian"},
      {"max_evaluations", s.local.max_evaluations},
      {"relative_tolerance", s.local.relative_tolerance}};
  j["nadir_constraint"] = {{"enabled", s.nadir_constraint},
                           {"margin_hz", s.nadir_margin_hz},
                           {"event", s.nadir_event == NadirEvent::kDesignStep
                                         ? "design_step"
                                         : "dimensioning_incident"},
                           {"model", s.nadir_model == NadirModel::kIsolated ? "isolated"
                                                                            : "interconnected"},
                           {"ufls_deviation_hz", d.ufls_deviation_hz}};
  io::Json regions = io::Json::array();
  for (const auto& r : d.regions) {
    io::Json starts = io::Json::array();
    for (const auto& st : r.starts) {
      starts.push_back({{"index", st.index},
                        {"start", theta_to_json(st.start, s.converter.r_d_pu)},
                        {"end", theta_to_json(st.end, s.converter.r_d_pu)},
                        {"cost", st.cost},
                        {"nadir_hz", st.nadir_hz},
                        {"evaluations", st.evaluations},
                        {"iterations", st.iterations},
                        {"status", st.status},
                        {"converged", st.converged},
                        {"feasible", st.feasible},
                        {"time_s", st.time_s}});
    }
    io::Json rj = {{"cost", r.cost},
                   {"k_eff", r.k_eff},
                   {"m_eff", r.m_eff},
                   {"identifiable", r.identifiable},
                   {"representative_rule", r.representative_rule},
                   {"solver_point", theta_to_json(r.solver_point, s.converter.r_d_pu)},
                   {"nadir_with_ibr_hz", r.nadir_with_ibr_hz},
                   {"nadir_without_ibr_hz", r.nadir_without_ibr_hz},
                   {"nadir_event_pu", r.nadir_event_pu},
                   {"event_nadir_with_ibr_hz", r.event_nadir_with_ibr_hz},
                   {"event_nadir_without_ibr_hz", r.event_nadir_without_ibr_hz},
                   {"best_start", r.best_start},
                   {"starts_at_best", r.starts_at_best},
                   {"starts", starts}};
    if (r.reference) {
      rj["reference"] = theta_to_json(*r.reference, s.converter.r_d_pu);
      rj["reference"]["source"] = s.reference_source;
      rj["reference"]["cost"] = r.reference_cost;
      rj["reference"]["nadir_hz"] = r.reference_nadir_hz;
    }
    regions.push_back(std::move(rj));
  }
  j["regions"] = regions;
  if (d.interconnected) {
    const InterconnectedOutcome& ic = *d.interconnected;
    io::Json events = io::Json::array();
    for (std::size_t k = 0; k < ic.event_pu.size(); ++k) {
      io::Json nadirs = io::Json::array(), margins = io::Json::array(),
               binding = io::Json::array(), start = io::Json::array();
      for (std::size_t jr = 0; jr < d.regions.size(); ++jr) {
        const auto jj = static_cast<Eigen::Index>(jr), kk = static_cast<Eigen::Index>(k);
        nadirs.push_back(ic.nadir_hz(jj, kk));
        start.push_back(ic.start_nadir_hz(jj, kk));
        margins.push_back(ic.nadir_hz(jj, kk) - ic.floor_hz);
        if (ic.nadir_hz(jj, kk) - ic.floor_hz <= InterconnectedOutcome::kBindingTolerance)
          binding.push_back(d.regions[jr].name);
      }
      events.push_back({{"region", d.regions[k].name},
                        {"dp_pu", ic.event_pu[k]},
                        {"nadir_hz", nadirs},
                        {"margin_hz", margins},
                        {"binding_regions", binding},
                        {"nadir_at_per_region_optimum_hz", start}});
    }
    j["interconnected"] = {
        {"note",
         "full model, every region's primary control closed; each event applied alone; "
         "nadir_hz[j] and margin_hz[j] (nadir - floor) are region j's (regions[] order); "
         "binding: margin <= 1e-6 Hz"},
        {"floor_hz", ic.floor_hz},
        {"events", events},
        {"joint_solver", {{"algorithm", "SLSQP"},
                          {"status", ic.status},
                          {"converged", ic.converged},
                          {"evaluations", ic.evaluations}}}};
  }
  a.record = std::make_shared<const io::Json>(std::move(j));
  return a;
}

std::string format_primary_table(const PrimaryDesign& d) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof(line), "%-10s %6s %6s %7s %5s %6s %7s %7s %11s %5s | %-26s %11s %6s\n",
                "region", "H_c", "D_c", "Kbar_d", "K_d", "gamma", "K_eff", "M_eff", "cost", "best",
                "reference H_c D_c Kbar gam", "ref cost", "ratio");
  out += line;
  for (const auto& r : d.regions) {
    std::snprintf(line, sizeof(line),
                  "%-10s %6.3f %6.3f %7.3f %5.3f %6.3f %7.3f %7.3f %11.5e %2d/%-2d |",
                  r.name.c_str(), r.theta.h_c, r.theta.d_c, r.theta.kbar_d,
                  r.theta.kbar_d * d.settings.converter.r_d_pu, r.theta.gamma, r.k_eff, r.m_eff,
                  r.cost, r.starts_at_best, static_cast<int>(r.starts.size()));
    out += line;
    if (r.reference) {
      std::snprintf(line, sizeof(line), " %5.2f %4.2f %6.2f %4.2f %11.5e %6.3f\n", r.reference->h_c,
                    r.reference->d_c, r.reference->kbar_d, r.reference->gamma, r.reference_cost,
                    r.reference_cost / r.cost);
    } else {
      std::snprintf(line, sizeof(line), " %-26s\n", "-");
    }
    out += line;
  }
  std::snprintf(line, sizeof(line), "\nIsolated nadirs for the design step (Hz; UFLS %.4f Hz):\n",
                d.ufls_deviation_hz);
  out += line;
  std::snprintf(line, sizeof(line), "%-10s %12s %12s %14s\n", "region", "without IBR", "with IBR",
                "with reference");
  out += line;
  for (const auto& r : d.regions) {
    char ref[32] = "-";
    if (r.reference) std::snprintf(ref, sizeof(ref), "%.4f", r.reference_nadir_hz);
    std::snprintf(line, sizeof(line), "%-10s %12.4f %12.4f %14s%s\n", r.name.c_str(),
                  r.nadir_without_ibr_hz, r.nadir_with_ibr_hz, ref,
                  r.nadir_with_ibr_hz < d.ufls_deviation_hz ? "  (below UFLS with IBR)" : "");
    out += line;
  }
  if (d.settings.nadir_constraint && d.settings.nadir_event == NadirEvent::kDimensioningIncident) {
    std::snprintf(line, sizeof(line),
                  "\nIsolated nadirs for each region's dimensioning incident (the constraint: "
                  ">= %.4f Hz):\n",
                  d.ufls_deviation_hz + d.settings.nadir_margin_hz);
    out += line;
    std::snprintf(line, sizeof(line), "%-10s %12s %12s %12s %10s\n", "region", "incident pu",
                  "without IBR", "with IBR", "margin");
    out += line;
    for (const auto& r : d.regions) {
      double margin =
          r.event_nadir_with_ibr_hz - d.ufls_deviation_hz - d.settings.nadir_margin_hz;
      if (std::abs(margin) < 5e-5) margin = 0.0;  // no "-0.0000" for a binding constraint
      std::snprintf(line, sizeof(line), "%-10s %12.4f %12.4f %12.4f %+10.4f\n", r.name.c_str(),
                    -r.nadir_event_pu, r.event_nadir_without_ibr_hz, r.event_nadir_with_ibr_hz,
                    margin);
      out += line;
    }
  }
  if (d.interconnected) {
    const InterconnectedOutcome& ic = *d.interconnected;
    std::snprintf(line, sizeof(line),
                  "\nInterconnected nadir margins (Hz above UFLS + margin = %.4f Hz; full model, "
                  "each event alone; * binding):\n%-18s",
                  ic.floor_hz, "region \\ event in");
    out += line;
    for (const auto& r : d.regions) {
      std::snprintf(line, sizeof(line), " %11s", r.name.substr(0, 11).c_str());
      out += line;
    }
    out += "\n";
    for (std::size_t jr = 0; jr < d.regions.size(); ++jr) {
      std::snprintf(line, sizeof(line), "%-18s", d.regions[jr].name.c_str());
      out += line;
      for (std::size_t k = 0; k < d.regions.size(); ++k) {
        double m = ic.nadir_hz(static_cast<Eigen::Index>(jr), static_cast<Eigen::Index>(k)) -
                   ic.floor_hz;
        if (std::abs(m) < 5e-5) m = 0.0;  // no "-0.0000" for a binding entry
        std::snprintf(line, sizeof(line), " %+10.4f%s", m,
                      m <= InterconnectedOutcome::kBindingTolerance ? "*" : " ");
        out += line;
      }
      out += "\n";
    }
    std::snprintf(line, sizeof(line), "joint SLSQP: %s, %d evaluations\n", ic.status.c_str(),
                  ic.evaluations);
    out += line;
  }
  if (!d.regions.empty() && !d.regions[0].identifiable) {
    out +=
        "\nT_d = T_c: the controller depends only on K_eff = (1-gamma) Kbar_d + gamma D_c and "
        "M_eff = 2 gamma H_c;\nthe optimum is a set. Reported per region:\n";
    for (const auto& r : d.regions) {
      out += "  " + r.name + ": " +
             r.representative_rule.substr(r.representative_rule.find("; ") + 2) + "\n";
    }
  }
  return out;
}

std::string isolated_responses_csv(const model::Grid& grid, const PrimaryDesign& d) {
  std::vector<std::vector<double>> cols;
  std::string header = "t_s";
  for (std::size_t i = 0; i < d.regions.size(); ++i) {
    const RegionProblem p = make_region_problem(model::build_isolated_region_model(grid, i),
                                                d.settings.converter, d.settings.cost);
    cols.push_back(isolated_response_hz(p, PrimaryParameters{}));
    cols.push_back(isolated_response_hz(p, d.regions[i].theta));
    const std::string part = io::column_name_part(d.regions[i].name);  // docs/outputs.md §1
    header += ",df_" + part + "_without_ibr_hz,df_" + part + "_with_ibr_hz";
  }
  return io::uniform_columns_csv(header, d.settings.cost.nadir_dt_s, cols);
}

}  // namespace ffr::primary
