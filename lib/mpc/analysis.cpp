#include "mpc/analysis.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "io/errors.hpp"
#include "io/json_reader.hpp"
#include "lti/dense.hpp"
#include "model/model_builder.hpp"
#include "primary/primary_controller.hpp"

namespace ffr::mpc {
namespace {

constexpr double kInfinite = std::numeric_limits<double>::infinity();
constexpr double kNotANumber = std::numeric_limits<double>::quiet_NaN();

// The angle a − b wrapped into (−π, π].
double wrapped_difference(double a, double b) {
  double d = std::remainder(a - b, 2.0 * M_PI);
  if (d <= -M_PI) d += 2.0 * M_PI;
  return d;
}

// Bisection on log ω for a sign change of f between a and b (f(a) f(b) <= 0), to 1e-12 relative.
double bisect_log(const std::function<double(double)>& f, double a, double b) {
  double fa = f(a);
  if (fa == 0.0) return a;
  for (int it = 0; it < 200 && b - a > 1e-12 * b; ++it) {
    const double m = std::sqrt(a * b);
    const double fm = f(m);
    if (fm == 0.0) return m;
    if ((fm < 0.0) == (fa < 0.0)) {
      a = m;
      fa = fm;
    } else {
      b = m;
    }
  }
  return std::sqrt(a * b);
}

io::Json finite_or_null(double v) { return std::isfinite(v) ? io::Json(v) : io::Json(nullptr); }

io::Json complex_json(std::complex<double> z) { return io::Json::array({z.real(), z.imag()}); }

io::Json mode_json(const Mode& m) {
  return io::Json{{"eigenvalue", complex_json(m.s)},
                  {"damping", m.damping},
                  {"time_constant_s", finite_or_null(m.time_constant_s)},
                  {"frequency_hz", m.frequency_hz}};
}

io::Json margins_json(const LoopMargins& m) {
  return io::Json{
      {"phase_margin_deg", finite_or_null(m.phase_margin_deg)},
      {"gain_crossover_rad_s", finite_or_null(m.gain_crossover_rad_s)},
      {"gain_margin", finite_or_null(m.gain_margin)},
      {"gain_margin_db", finite_or_null(20.0 * std::log10(m.gain_margin))},
      {"phase_crossover_rad_s", finite_or_null(m.phase_crossover_rad_s)},
      {"delay_margin_s", finite_or_null(m.delay_margin_s)},
      {"gain_crossovers_rad_s", m.gain_crossovers_rad_s},
      {"phase_margins_deg", m.phase_margins_deg},
      {"phase_crossovers_rad_s", m.phase_crossovers_rad_s},
      {"gain_margins", m.gain_margins}};
}

std::vector<double> to_vector(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

io::Json response_json(const Eigen::VectorXcd& g) {
  std::vector<double> mag(static_cast<std::size_t>(g.size())), ph(mag.size());
  double prev = 0.0;
  for (Eigen::Index k = 0; k < g.size(); ++k) {
    const double a = std::arg(g(k));
    prev = k == 0 ? a : prev + wrapped_difference(a, std::arg(g(k - 1)));
    mag[static_cast<std::size_t>(k)] = std::abs(g(k));
    ph[static_cast<std::size_t>(k)] = prev * 180.0 / M_PI;
  }
  return io::Json{{"magnitude", mag}, {"phase_deg", ph}};
}

io::Json certificate_summary_json(const ClosedLoopCertificate& c) {
  return io::Json{{"spectral_radius", c.spectral_radius},
                  {"stable", c.spectral_radius < 1.0},
                  {"slowest_mode",
                   {{"eigenvalue", complex_json(c.slowest)},
                    {"time_constant_s", c.slowest_time_constant_s},
                    {"damping", c.slowest_damping},
                    {"frequency_hz", c.slowest_frequency_hz}}},
                  {"least_damped_mode",
                   {{"eigenvalue", complex_json(c.least_damped)},
                    {"damping", c.least_damping},
                    {"time_constant_s", c.least_damped_time_constant_s}}},
                  {"equilibria_left_out", c.zero_modes + c.redistribution_modes}};
}

void check_analysis_regions(const std::vector<std::string>& names, const model::Grid& grid,
                   const std::string& file) {
  std::vector<std::string> g;
  for (const auto& r : grid.regions) g.push_back(r.name);
  if (names != g) {
    std::string got, want;
    for (const auto& n : names) got += (got.empty() ? "" : ",") + n;
    for (const auto& n : g) want += (want.empty() ? "" : ",") + n;
    throw InputError(file + ": /regions: got " + got + "; expected the regions of " +
                     grid.source_file + " (" + want + ") in that order");
  }
}

}  // namespace

SisoResponse::SisoResponse(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                           const Eigen::RowVectorXd& c, double d)
    : d_(d) {
  if (A.rows() == 0) return;
  const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(A);
  H_ = hd.matrixH();
  const Eigen::MatrixXd Q = hd.matrixQ();
  qb_ = (Q.transpose() * b).cast<std::complex<double>>();
  cq_ = (c * Q).cast<std::complex<double>>();
  scale_ = std::max(H_.cwiseAbs().maxCoeff(), 1e-300);
}

std::complex<double> SisoResponse::at(double w) const {
  const Eigen::Index n = H_.rows();
  if (n == 0) return {d_, 0.0};
  Eigen::MatrixXcd M = -H_.cast<std::complex<double>>();
  M.diagonal().array() += std::complex<double>(0.0, w);
  Eigen::VectorXcd y = qb_;
  // Gaussian elimination of the one subdiagonal, rows j and j + 1 swapped for the pivot.
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    if (std::abs(M(j + 1, j)) > std::abs(M(j, j))) {
      M.row(j).tail(n - j).swap(M.row(j + 1).tail(n - j));
      std::swap(y(j), y(j + 1));
    }
    if (M(j + 1, j) == 0.0) continue;
    const std::complex<double> l = M(j + 1, j) / M(j, j);
    M.row(j + 1).tail(n - j) -= l * M.row(j).tail(n - j);
    y(j + 1) -= l * y(j);
  }
  for (Eigen::Index j = n - 1; j >= 0; --j) {
    if (std::abs(M(j, j)) <= 1e-14 * scale_)
      throw NumericalError("frequency response: jωI − A is singular at ω = " + std::to_string(w) +
                           " rad/s (jω is an eigenvalue of A)");
    const Eigen::Index m = n - j - 1;
    y(j) = (y(j) - M.row(j).tail(m).transpose().cwiseProduct(y.tail(m)).sum()) / M(j, j);
  }
  return (cq_ * y)(0) + std::complex<double>(d_, 0.0);
}

Eigen::VectorXcd SisoResponse::on(const Eigen::VectorXd& w) const {
  Eigen::VectorXcd out(w.size());
  for (Eigen::Index k = 0; k < w.size(); ++k) out(k) = at(w(k));
  return out;
}

Eigen::VectorXcd frequency_response(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                    const Eigen::RowVectorXd& c, double d,
                                    const Eigen::VectorXd& w) {
  return SisoResponse(A, b, c, d).on(w);
}

Eigen::VectorXd log_frequency_grid(double w_min, double w_max, int per_decade) {
  const double decades = std::log10(w_max / w_min);
  const int n = std::max(2, static_cast<int>(std::lround(decades * per_decade)) + 1);
  Eigen::VectorXd w(n);
  for (int k = 0; k < n; ++k) w(k) = w_min * std::pow(10.0, decades * k / (n - 1));
  w(n - 1) = w_max;
  return w;
}

LoopMargins loop_margins(const std::function<std::complex<double>(double)>& L,
                         const Eigen::VectorXd& w) {
  LoopMargins m;
  const Eigen::Index n = w.size();
  Eigen::VectorXcd v(n);
  for (Eigen::Index k = 0; k < n; ++k) v(k) = L(w(k));
  if (!v.allFinite()) throw NumericalError("loop margins: the loop's response is not finite");
  m.magnitude = v.cwiseAbs();
  m.phase_deg.resize(n);
  Eigen::VectorXd phase(n);  // unwrapped, rad
  for (Eigen::Index k = 0; k < n; ++k)
    phase(k) = k == 0 ? std::arg(v(0)) : phase(k - 1) + wrapped_difference(std::arg(v(k)), std::arg(v(k - 1)));
  m.phase_deg = phase * (180.0 / M_PI);
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    const double g0 = std::log(m.magnitude(k)), g1 = std::log(m.magnitude(k + 1));
    if ((g0 < 0.0) != (g1 < 0.0) || g0 == 0.0) {
      const double wc = bisect_log([&](double x) { return std::log(std::abs(L(x))); }, w(k), w(k + 1));
      const double angle = std::arg(L(wc)) * 180.0 / M_PI;  // (−180°, 180°]
      // The smallest rotation, lag or lead, that puts L(jω_c) on −1; and the lag alone (what a
      // delay adds), in [0°, 360°).
      const double pm = 180.0 - std::abs(angle);
      const double lag = std::fmod(angle + 540.0, 360.0);
      m.gain_crossovers_rad_s.push_back(wc);
      m.phase_margins_deg.push_back(pm);
      if (pm < m.phase_margin_deg) {
        m.phase_margin_deg = pm;
        m.gain_crossover_rad_s = wc;
      }
      m.delay_margin_s = std::min(m.delay_margin_s, lag * M_PI / 180.0 / wc);
    }
    // L crosses the negative real axis: Im L changes sign where Re L < 0.
    const double i0 = v(k).imag(), i1 = v(k + 1).imag();
    if (((i0 < 0.0) != (i1 < 0.0) || i0 == 0.0) && (v(k).real() < 0.0 || v(k + 1).real() < 0.0)) {
      const double wp = bisect_log([&](double x) { return L(x).imag(); }, w(k), w(k + 1));
      const std::complex<double> lp = L(wp);
      if (lp.real() < 0.0) {
        const double gm = 1.0 / std::abs(lp);
        m.phase_crossovers_rad_s.push_back(wp);
        m.gain_margins.push_back(gm);
        if (std::abs(std::log(gm)) < std::abs(std::log(m.gain_margin))) {
          m.gain_margin = gm;
          m.phase_crossover_rad_s = wp;
        }
      }
    }
  }
  return m;
}

Mode continuous_mode(std::complex<double> s) {
  Mode m;
  m.s = s;
  m.damping = std::abs(s) > 0.0 ? -s.real() / std::abs(s) : 1.0;
  m.time_constant_s = s.real() < 0.0 ? -1.0 / s.real() : kInfinite;
  m.frequency_hz = std::abs(s.imag()) / (2.0 * M_PI);
  return m;
}

model::Grid vary_grid(const model::Grid& grid, double damping_pu, double inertia_scale) {
  model::Grid g = grid;
  for (model::Region& r : g.regions) {
    if (!std::isnan(damping_pu)) r.damping_pu = damping_pu;
    for (model::Unit& u : r.units) u.inertia_h_s *= inertia_scale;
  }
  return g;
}

std::vector<VariationCase> certify_variations(const model::Grid& grid,
                                              const primary::PrimaryArtifact* primary,
                                              const Controller& controller,
                                              const VariationSettings& s, int& worst) {
  std::vector<double> damping = s.damping_pu, scale = s.inertia_scale;
  if (damping.empty()) damping.push_back(kNotANumber);
  if (scale.empty()) scale.push_back(1.0);
  std::vector<VariationCase> out;
  worst = -1;
  for (double d : damping) {
    for (double f : scale) {
      VariationCase c;
      c.damping_pu = d;
      c.inertia_scale = f;
      bool as_grid = f == 1.0;
      for (const model::Region& r : grid.regions)
        as_grid = as_grid && (std::isnan(d) || r.damping_pu == d);
      c.nominal = as_grid;
      c.certificate =
          certify_closed_loop(model::build_model(vary_grid(grid, d, f)), primary, controller);
      out.push_back(std::move(c));
      const int i = static_cast<int>(out.size()) - 1;
      if (worst < 0 || out.back().certificate.spectral_radius >
                           out[static_cast<std::size_t>(worst)].certificate.spectral_radius)
        worst = i;
    }
  }
  return out;
}

Analysis analyze(const model::Grid& grid, const primary::PrimaryArtifact& primary,
                 const reduce::ReducedArtifact& reduced, const Controller* controller,
                 const AnalysisSettings& s) {
  check_analysis_regions(primary.region_names, grid, primary.file);
  check_analysis_regions(reduced.region_names, grid, reduced.file);
  if (controller) check_analysis_regions(controller->region_names, grid, controller->file);
  Analysis a;
  a.w = log_frequency_grid(s.w_min_rad_s, s.w_max_rad_s, s.points_per_decade);
  const model::Model m = model::build_model(grid);
  const int N = m.num_regions();
  const std::vector<primary::PrimaryParameters>& theta = primary.theta;
  for (int i = 0; i < N; ++i) {
    RegionAnalysis r;
    r.name = m.regions[static_cast<std::size_t>(i)].name;
    r.theta = theta[static_cast<std::size_t>(i)];
    const auto F = [&](double x) {
      return primary::primary_transfer_function(r.theta, primary.converter, {0.0, x});
    };
    // Interconnected: every other F_j closed, F_i removed (θ_i = 0 makes u_prim,i = 0).
    std::vector<primary::PrimaryParameters> open = theta;
    open[static_cast<std::size_t>(i)] = primary::PrimaryParameters{};
    const primary::ClosedLoop cl = primary::close_primary_loop(m, open, primary.converter);
    const SisoResponse g(cl.A, cl.B_ibr.col(i), cl.C.row(i), 0.0);
    r.interconnected = loop_margins([&](double x) { return F(x) * g.at(x); }, a.w);
    const Eigen::VectorXcd ev = lti::eigenvalues(cl.A);
    const double tiny = 1e-9 * std::max(cl.A.norm(), 1e-300);
    for (Eigen::Index k = 0; k < ev.size(); ++k)
      if (ev(k).real() > tiny) ++r.open_loop_unstable_poles;
    // The isolated region (no tie-lines), the primary design's model.
    const model::Model iso = model::build_isolated_region_model(grid, static_cast<std::size_t>(i));
    const SisoResponse gi(iso.A, iso.B_ibr.col(0), iso.C.row(0), 0.0);
    r.isolated = loop_margins([&](double x) { return F(x) * gi.at(x); }, a.w);
    r.full = frequency_response(m.A, m.B_disturbance.col(i), m.C.row(i), 0.0, a.w);
    r.reduced = frequency_response(reduced.A, reduced.B_disturbance.col(i), reduced.C.row(i), 0.0, a.w);
    a.regions.push_back(std::move(r));
  }
  // The full plant with every primary loop closed.
  const primary::ClosedLoop all = primary::close_primary_loop(m, theta, primary.converter);
  const Eigen::VectorXcd ev = lti::eigenvalues(all.A);
  if (!ev.allFinite())
    throw NumericalError("analysis: the eigenvalues of the plant with primary control are not finite");
  const double tiny = 1e-9 * std::max(all.A.norm(), 1e-300);
  for (Eigen::Index k = 0; k < ev.size(); ++k) {
    if (std::abs(ev(k)) <= tiny)
      ++a.primary_zero_modes;
    else
      a.primary_modes.push_back(continuous_mode(ev(k)));
  }
  std::sort(a.primary_modes.begin(), a.primary_modes.end(), [](const Mode& x, const Mode& y) {
    return x.s.real() != y.s.real() ? x.s.real() > y.s.real() : x.s.imag() > y.s.imag();
  });
  if (controller) {
    const primary::PrimaryArtifact* p = controller->settings.primary_in_prediction ? &primary : nullptr;
    a.has_certificate = true;
    a.certificate = certify_closed_loop(m, p, *controller);
    if (s.variations)
      a.variations = certify_variations(grid, p, *controller, s.variation, a.worst_variation);
  }
  return a;
}

io::Json analysis_to_json(const Analysis& a, const AnalysisSettings& s) {
  io::Json doc;
  doc["frequency_grid"] = {{"w_min_rad_s", s.w_min_rad_s},
                           {"w_max_rad_s", s.w_max_rad_s},
                           {"points_per_decade", s.points_per_decade},
                           {"w_rad_s", to_vector(a.w)}};
  io::Json loops = io::Json::array(), responses = io::Json::array();
  for (const RegionAnalysis& r : a.regions) {
    io::Json inter = margins_json(r.interconnected);
    inter["open_loop_unstable_poles"] = r.open_loop_unstable_poles;
    loops.push_back({{"name", r.name},
                     {"theta", {{"h_c", r.theta.h_c}, {"d_c", r.theta.d_c},
                                {"kbar_d", r.theta.kbar_d}, {"gamma", r.theta.gamma}}},
                     {"interconnected", inter},
                     {"isolated", margins_json(r.isolated)}});
    const auto loop_json = [](const LoopMargins& m) {
      return io::Json{{"magnitude", to_vector(m.magnitude)}, {"phase_deg", to_vector(m.phase_deg)}};
    };
    responses.push_back({{"name", r.name},
                         {"full", response_json(r.full)},
                         {"reduced", response_json(r.reduced)},
                         {"loop", loop_json(r.interconnected)},
                         {"loop_isolated", loop_json(r.isolated)}});
  }
  doc["primary_loops"] = {
      {"definition",
       "L_i(s) = F_i(s) G_i(s), broken at the output of region i's primary controller; G_i: "
       "u_i (pu of the region's IBR rating) to Δf_i (pu) on the full interconnected plant with "
       "every other region's F_j closed (interconnected) or the region alone (isolated); negative "
       "feedback u_i = −F_i Δf_i"},
      {"regions", loops}};
  doc["frequency_responses"] = {
      {"input", "ΔP_i, pu of S_T(i) (the disturbance of region i)"},
      {"output", "Δf_i, pu"},
      {"models", "full: model A, B_disturbance, C; reduced: reduced.json A, B_disturbance, C; "
                 "both interconnected, no IBR control; loop: L_i of primary_loops"},
      {"regions", responses}};
  io::Json modes = io::Json::array();
  for (const Mode& m : a.primary_modes) modes.push_back(mode_json(m));
  io::Json pcl{{"states", static_cast<int>(a.primary_modes.size()) + a.primary_zero_modes},
               {"zero_modes", a.primary_zero_modes},
               {"modes", modes}};
  if (!a.primary_modes.empty()) {
    pcl["slowest"] = mode_json(a.primary_modes.front());
    const Mode* least = nullptr;
    for (const Mode& m : a.primary_modes)
      if (m.s.imag() != 0.0 && (!least || m.damping < least->damping)) least = &m;
    pcl["least_damped"] = least ? mode_json(*least) : io::Json(nullptr);
  }
  doc["primary_closed_loop"] = pcl;
  if (a.has_certificate) {
    io::Json cert = certificate_to_json(a.certificate, "");
    cert.erase("grid_file");
    io::Json cmodes = io::Json::array();
    for (Eigen::Index k = 0; k < a.certificate.eigenvalues.size(); ++k) {
      const std::complex<double> l = a.certificate.eigenvalues(k);
      io::Json e{{"eigenvalue", complex_json(l)}, {"modulus", std::abs(l)}};
      if (std::abs(l) > 0.0) {
        const Mode c = continuous_mode(std::log(l) / a.certificate.scada_period_s);
        e["damping"] = c.damping;
        e["time_constant_s"] = finite_or_null(c.time_constant_s);
        e["frequency_hz"] = c.frequency_hz;
      }
      cmodes.push_back(e);
    }
    cert.erase("eigenvalues");
    cert["modes"] = cmodes;
    doc["certificate"] = cert;
  } else {
    doc["certificate"] = nullptr;
  }
  if (!a.variations.empty()) {
    io::Json cases = io::Json::array();
    for (const VariationCase& v : a.variations) {
      io::Json c = certificate_summary_json(v.certificate);
      c["damping_pu"] = finite_or_null(v.damping_pu);
      c["inertia_scale"] = v.inertia_scale;
      c["nominal"] = v.nominal;
      cases.push_back(c);
    }
    const VariationCase& w = a.variations[static_cast<std::size_t>(a.worst_variation)];
    io::Json worst = certificate_summary_json(w.certificate);
    worst["damping_pu"] = finite_or_null(w.damping_pu);
    worst["inertia_scale"] = w.inertia_scale;
    worst["case"] = a.worst_variation;
    bool all_stable = true;
    for (const VariationCase& v : a.variations) all_stable = all_stable && v.certificate.spectral_radius < 1.0;
    doc["variations"] = {
        {"plant", "every region's damping_pu set to each value (null: the grid's), every unit's "
                  "inertia_h_s scaled by each factor; primary and controller as designed"},
        {"damping_pu", s.variation.damping_pu},
        {"inertia_scale", s.variation.inertia_scale},
        {"cases", cases},
        {"worst", worst},
        {"all_stable", all_stable}};
  } else {
    doc["variations"] = nullptr;
  }
  return doc;
}

std::string format_analysis(const Analysis& a) {
  std::string out;
  char line[512];
  const auto num = [](double v, const char* fmt) {
    char b[64];
    if (!std::isfinite(v)) return std::string("none");
    std::snprintf(b, sizeof b, fmt, v);
    return std::string(b);
  };
  out += "Primary loops L_i = F_i G_i, broken at F_i's output (the other regions' primary "
         "closed; [the region isolated]):\n";
  const auto margins = [&](const LoopMargins& m) {
    std::string t = "PM " + num(m.phase_margin_deg, "%.1f") +
                    (std::isfinite(m.phase_margin_deg) ? " deg at " + num(m.gain_crossover_rad_s, "%.3g") + " rad/s" : "") +
                    ", delay " + num(m.delay_margin_s, "%.3g") + (std::isfinite(m.delay_margin_s) ? " s" : "") +
                    ", GM ";
    t += std::isfinite(m.gain_margin)
             ? num(20.0 * std::log10(m.gain_margin), "%.1f") + " dB at " + num(m.phase_crossover_rad_s, "%.3g") + " rad/s"
             : std::string("none");
    return t;
  };
  for (const RegionAnalysis& r : a.regions) {
    std::snprintf(line, sizeof line, "  %-9s %s [%s]\n", r.name.c_str(),
                  margins(r.interconnected).c_str(), margins(r.isolated).c_str());
    out += line;
  }
  if (!a.primary_modes.empty()) {
    const Mode& s = a.primary_modes.front();
    const Mode* least = nullptr;
    for (const Mode& m : a.primary_modes)
      if (m.s.imag() != 0.0 && (!least || m.damping < least->damping)) least = &m;
    std::snprintf(line, sizeof line,
                  "Full plant with primary control: %zu modes (+%d at 0, tie-line loops); slowest "
                  "%.4g%+.4gi/s (time constant %.3g s)",
                  a.primary_modes.size(), a.primary_zero_modes, s.s.real(), s.s.imag(),
                  s.time_constant_s);
    out += line;
    if (least) {
      std::snprintf(line, sizeof line, "; least damped %.3g%+.3gi/s (damping %.3f, %.3g Hz)",
                    least->s.real(), least->s.imag(), least->damping, least->frequency_hz);
      out += line;
    }
    out += "\n";
  }
  if (a.has_certificate) out += format_certificate(a.certificate);
  if (!a.variations.empty()) {
    const VariationCase& w = a.variations[static_cast<std::size_t>(a.worst_variation)];
    double lo = 1e300;
    int unstable = 0;
    for (const VariationCase& v : a.variations) {
      lo = std::min(lo, v.certificate.spectral_radius);
      if (v.certificate.spectral_radius >= 1.0) ++unstable;
    }
    std::snprintf(line, sizeof line,
                  "Plant variations (%zu cases): spectral radius %.4f to %.4f, %d not stable; worst at "
                  "D_i = %s pu, inertia x %.2f: %.4f, slowest mode %.3g s (damping %.3f)\n",
                  a.variations.size(), lo, w.certificate.spectral_radius, unstable,
                  num(w.damping_pu, "%.2f").c_str(), w.inertia_scale,
                  w.certificate.spectral_radius, w.certificate.slowest_time_constant_s,
                  w.certificate.slowest_damping);
    out += line;
  }
  return out;
}

}  // namespace ffr::mpc
