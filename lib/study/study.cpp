#include <cctype>
#include "study/study.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "closedloop/run_output.hpp"
#include "io/atomic_write.hpp"
#include "io/json_writer.hpp"
#include "io/csv.hpp"
#include "io/interrupt.hpp"
#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/random.hpp"
#include "model/grid.hpp"

namespace ffr::study {
namespace {

using io::Json;
using io::JsonView;
using io::Range;
namespace fs = std::filesystem;

std::string resolve(const JsonView& v, const std::string& study_path, const std::string& what) {
  fs::path p(v.as_string(what));
  if (p.is_relative()) p = fs::path(study_path).parent_path() / p;
  const std::string out = p.lexically_normal().string();
  std::error_code ec;
  if (!fs::is_regular_file(out, ec)) v.fail(what + " (resolved to " + out + ", which does not exist)");
  return out;
}

std::pair<double, double> range_pair(const JsonView& v, Range r, const std::string& unit) {
  if (!v.json().is_array() || v.size() != 2) v.fail("[min, max] (" + unit + ")");
  const double lo = v.element(0).as_number(r, unit), hi = v.element(1).as_number(r, unit);
  if (lo > hi) v.fail("[min, max] with min <= max");
  return {lo, hi};
}

std::string number_text(double v) {
  std::string s;
  io::append_number(s, v);
  return s;
}

std::string value_text(const Json& v) {
  if (v.is_number()) return number_text(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  std::string s = v.dump();
  std::replace(s.begin(), s.end(), ',', ';');
  return s;
}

}  // namespace

Study load_study(const std::string& path) {
  Study st;
  const Json doc = io::parse_json_file(path, st.hash);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.study/1\"";
  if (root.string("schema", schema) != "ffr.study/1") root.at("schema", schema).fail(schema);
  root.expect_object({"schema", "name", "description", "variants", "sweep", "monte_carlo", "seed",
                      "shard_size"});
  st.file = path;
  st.name = root.name("name");
  root.string_or("description", "", "a string");
  const JsonView vars = root.at("variants", "an array of {name, scenario}");
  vars.expect_array(1, "a non-empty array of {name, scenario}");
  for (std::size_t i = 0; i < vars.size(); ++i) {
    const JsonView v = vars.element(i);
    v.expect_object({"name", "scenario"});
    Variant var;
    var.name = v.name("name");
    if (var.name.empty() || var.name.find_first_of(",\n\"") != std::string::npos)
      v.at("name", "").fail("a name without commas, quotes or newlines");
    for (const auto& other : st.variants)
      if (other.name == var.name) v.at("name", "").fail("a name not used by another variant");
    var.scenario_path = resolve(v.at("scenario", "a scenario file"), path, "an ffr.scenario/1 file");
    var.scenario = io::parse_json_file(var.scenario_path);
    st.variants.push_back(std::move(var));
  }
  st.seed = static_cast<std::uint64_t>(root.integer_or("seed", 1, 0, 9007199254740991LL));
  st.shard_size = static_cast<int>(root.integer_or("shard_size", 10, 1, 1000000));
  const bool has_sweep = root.has("sweep"), has_mc = root.has("monte_carlo");
  if (has_sweep == has_mc) root.fail_message("needs exactly one of \"sweep\" and \"monte_carlo\"");
  // The grid of the first variant, for the region names (and its document for grid targets).
  std::string base_grid_path;
  Json base_grid;
  {
    const sim::Scenario base = sim::load_scenario(st.variants[0].scenario_path);
    const model::Grid g = model::load_grid(base.grid_path);
    for (const auto& r : g.regions) st.region_names.push_back(r.name);
    base_grid_path = base.grid_path;
    base_grid = io::parse_json_file(base.grid_path);
  }
  if (has_sweep) {
    st.kind = Study::Kind::kSweep;
    const JsonView sw = root.at("sweep", "an object");
    sw.expect_object({"axes"});
    const JsonView axes = sw.at("axes", "an array of axes");
    axes.expect_array(1, "a non-empty array of axes");
    std::size_t product = 1;
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const JsonView a = axes.element(i);
      a.expect_object({"name", "grid", "scenario", "values"});
      Axis ax;
      ax.name = a.name("name");
      // The axis is a column of cases.csv: a MATLAB identifier and numpy field name.
      if (io::column_name_part(ax.name) != ax.name || !std::isalpha(static_cast<unsigned char>(ax.name[0])) ||
          ax.name.size() > io::kMaxColumnNameLength)
        a.at("name", "").fail("a column name: a letter, then letters, digits and '_', at most " +
                              std::to_string(io::kMaxColumnNameLength) + " characters");
      for (const char* where : {"grid", "scenario"}) {
        if (auto t = a.find(where)) {
          t->expect_array(1, "an array of JSON pointers");
          for (std::size_t k = 0; k < t->size(); ++k) {
            const std::string ptr = t->element(k).as_string("a JSON pointer");
            if (ptr.empty() || ptr[0] != '/') t->element(k).fail("a JSON pointer starting with /");
            Json::json_pointer jp;
            try {
              jp = Json::json_pointer(ptr);
            } catch (const Json::exception&) {
              t->element(k).fail("a valid JSON pointer (RFC 6901: '~' only as ~0 or ~1)");
            }
            // io::find_pointer: json_pointer's contains throws on an index beyond size_t.
            if (std::string(where) == "scenario" && !io::find_pointer(st.variants[0].scenario, ptr))
              t->element(k).fail("a field of " + st.variants[0].scenario_path);
            if (std::string(where) == "grid" && !io::find_pointer(base_grid, ptr))
              t->element(k).fail("a field of " + base_grid_path);
            ax.targets.emplace_back(where, ptr);
          }
        }
      }
      if (ax.targets.empty()) a.fail_message("needs \"grid\" or \"scenario\" targets");
      const JsonView vals = a.at("values", "an array of values");
      vals.expect_array(1, "a non-empty array of values");
      for (std::size_t k = 0; k < vals.size(); ++k) ax.values.push_back(vals.element(k).json());
      product *= ax.values.size();
      if (product > 1000000) vals.fail("axes whose product has at most 1e6 cases");
      st.axes.push_back(std::move(ax));
    }
  } else {
    st.kind = Study::Kind::kMonteCarlo;
    const JsonView mc = root.at("monte_carlo", "an object");
    mc.expect_object({"count", "regions", "magnitude_pu", "time_s", "second_event", "reinitialize"});
    st.count = static_cast<int>(mc.integer_or("count", 0, 1, 10000000));
    if (!mc.has("count")) mc.at("count", "an integer").fail("an integer in [1, 1e7]");
    if (auto r = mc.find("regions")) {
      r->expect_array(1, "a non-empty array of region names");
      for (std::size_t k = 0; k < r->size(); ++k) {
        const std::string name = r->element(k).as_name();
        if (std::find(st.region_names.begin(), st.region_names.end(), name) == st.region_names.end())
          r->element(k).fail("a region of the grid");
        st.monte_carlo.regions.push_back(name);
      }
    }
    MonteCarlo& m = st.monte_carlo;
    if (auto v = mc.find("magnitude_pu"))
      std::tie(m.magnitude_min_pu, m.magnitude_max_pu) = range_pair(*v, Range::closed(0.0, 1.0), "pu");
    if (auto v = mc.find("time_s"))
      std::tie(m.time_min_s, m.time_max_s) = range_pair(*v, Range::closed(0.0, 1e6), "s");
    if (auto se = mc.find("second_event")) {
      se->expect_object({"probability", "delay_s"});
      m.second_event_probability =
          se->number_or("probability", 0.0, Range::closed(0.0, 1.0), "");
      if (auto d = se->find("delay_s"))
        std::tie(m.second_delay_min_s, m.second_delay_max_s) =
            range_pair(*d, Range::closed(0.0, 1e6), "s");
    }
    m.reinitialize = mc.boolean_or("reinitialize", true);
  }
  return st;
}

std::size_t num_cases(const Study& st) {
  if (st.kind == Study::Kind::kMonteCarlo) return static_cast<std::size_t>(std::max(0, st.count));
  std::size_t n = 1;
  for (const auto& a : st.axes) n *= a.values.size();
  return n;
}

Case plan_case(const Study& st, std::size_t i) {
  Case c;
  c.index = static_cast<int>(i);
  c.seed = io::derive_seed(st.seed, static_cast<std::uint64_t>(i));
  if (st.kind == Study::Kind::kSweep) {
    std::size_t rest = i;
    Json grid_set = Json::array();
    // The last axis varies fastest.
    std::vector<std::size_t> pick(st.axes.size());
    for (std::size_t k = st.axes.size(); k-- > 0;) {
      pick[k] = rest % st.axes[k].values.size();
      rest /= st.axes[k].values.size();
    }
    for (std::size_t k = 0; k < st.axes.size(); ++k) {
      const Axis& a = st.axes[k];
      const Json& v = a.values[pick[k]];
      c.labels.push_back(a.name);
      c.values.push_back(value_text(v));
      for (const auto& [where, ptr] : a.targets) {
        if (where == "grid")
          grid_set.push_back({{"pointer", ptr}, {"value", v}});
        else
          c.scenario_edits.emplace_back(ptr, v);
      }
    }
    if (!grid_set.empty()) c.scenario_edits.emplace_back("/grid_set", grid_set);
    return c;
  }
  const MonteCarlo& m = st.monte_carlo;
  const std::vector<std::string>& regions = m.regions.empty() ? st.region_names : m.regions;
  io::SplitMix64 rng(c.seed);
  auto draw_event = [&](double t_lo, double t_hi) {
    const std::size_t r = std::min(regions.size() - 1,
                                   static_cast<std::size_t>(rng.uniform() * static_cast<double>(regions.size())));
    const double t = rng.uniform(t_lo, t_hi);
    const double mag = rng.uniform(m.magnitude_min_pu, m.magnitude_max_pu);
    return Json{{"region", regions[r]}, {"time_s", t}, {"magnitude_pu", -mag}};
  };
  Json events = Json::array();
  events.push_back(draw_event(m.time_min_s, m.time_max_s));
  const bool second = rng.uniform() < m.second_event_probability;
  const double t1 = events[0]["time_s"].get<double>();
  if (second) events.push_back(draw_event(t1 + m.second_delay_min_s, t1 + m.second_delay_max_s));
  for (int k = 0; k < 2; ++k) {
    const std::string p = "event" + std::to_string(k + 1) + "_";
    c.labels.insert(c.labels.end(), {p + "region", p + "time_s", p + "pu"});
    if (k < static_cast<int>(events.size())) {
      c.values.push_back(events[static_cast<std::size_t>(k)]["region"].get<std::string>());
      c.values.push_back(number_text(events[static_cast<std::size_t>(k)]["time_s"].get<double>()));
      c.values.push_back(number_text(events[static_cast<std::size_t>(k)]["magnitude_pu"].get<double>()));
    } else {
      c.values.insert(c.values.end(), {"", "", ""});
    }
  }
  c.scenario_edits.emplace_back("/events", events);
  c.scenario_edits.emplace_back("/control/initial_disturbance_pu", Json::object());
  if (m.reinitialize) {
    c.scenario_edits.emplace_back(
        "/control/reinitialize_on_event",
        Json{{"detector", "oracle"}, {"seed", static_cast<std::int64_t>(c.seed >> 11)}});
  }
  return c;
}

std::vector<Case> plan(const Study& st, std::size_t first, std::size_t last) {
  last = std::min(last, num_cases(st));
  std::vector<Case> cases;
  if (first >= last) return cases;
  cases.reserve(last - first);
  for (std::size_t i = first; i < last; ++i) cases.push_back(plan_case(st, i));
  return cases;
}

std::vector<Case> plan(const Study& st) { return plan(st, 0, num_cases(st)); }

std::pair<std::size_t, std::size_t> shard_range(const Study& st, std::size_t n, int shard) {
  const std::size_t size = static_cast<std::size_t>(st.shard_size);
  const std::size_t a = std::min(n, static_cast<std::size_t>(std::max(0, shard)) * size);
  return {a, std::min(n, a + size)};
}

int num_shards(const Study& st, std::size_t n) {
  return static_cast<int>((n + static_cast<std::size_t>(st.shard_size) - 1) /
                          static_cast<std::size_t>(st.shard_size));
}

namespace {

CaseRow row_of(const closedloop::RunInputs& in, const closedloop::RunSummary& s) {
  CaseRow row;
  const auto& regions = s.metrics.regions;
  std::size_t w = 0;
  for (std::size_t i = 1; i < regions.size(); ++i)
    if (regions[i].min_deviation_hz < regions[w].min_deviation_hz) w = i;
  row.worst_region = regions[w].name;
  row.worst_min_deviation_hz = regions[w].min_deviation_hz;
  row.worst_max_deviation_hz = regions[0].max_deviation_hz;
  for (const auto& r : regions)
    row.worst_max_deviation_hz = std::max(row.worst_max_deviation_hz, r.max_deviation_hz);
  for (const auto& r : regions) row.max_rocof_hz_per_s = std::max(row.max_rocof_hz_per_s, r.max_rocof_hz_per_s);
  row.settling_time_s = regions[w].settling_time_s ? *regions[w].settling_time_s : -1.0;
  row.effort = s.control_effort;
  row.effort_squared = s.control_effort_squared;
  row.above_ufls = !s.ufls.has_value();
  row.scheduled = s.scheduled.has_value();
  row.headroom = s.headroom.has_value();
  row.slew = s.slew.has_value();
  row.tie = s.tie.has_value();
  row.failed_qp_solves = s.failed_qp_solves;
  (void)in;
  return row;
}

}  // namespace

namespace {

// Where a case's edit of a scenario came from (io::Origins, for messages): a sweep value
// ("study.json: /sweep/axes/0/values/2"; grid targets per /grid_set entry) or a Monte Carlo draw.
void add_edit_origins(const Study& st, const Case& c, const std::string& ptr, const Json& value,
                      io::Origins& out) {
  if (st.kind != Study::Kind::kSweep) {
    out.push_back({ptr, st.file + ": /monte_carlo (case " + std::to_string(c.index) + ")"});
    return;
  }
  std::vector<std::size_t> pick(st.axes.size());  // numbered as plan() does: last axis fastest
  std::size_t rest = static_cast<std::size_t>(c.index);
  for (std::size_t k = st.axes.size(); k-- > 0;) {
    pick[k] = rest % st.axes[k].values.size();
    rest /= st.axes[k].values.size();
  }
  for (std::size_t a = 0; a < st.axes.size(); ++a) {
    const std::string source = st.file + ": /sweep/axes/" + std::to_string(a) + "/values/" +
                               std::to_string(pick[a]);
    for (const auto& [where, target] : st.axes[a].targets) {
      if (where == "scenario" && target == ptr) out.push_back({ptr, source});
      if (where == "grid" && ptr == "/grid_set" && value.is_array()) {
        for (std::size_t j = 0; j < value.size(); ++j)
          if (value[j].value("pointer", "") == target)
            out.push_back({"/grid_set/" + std::to_string(j), source});
      }
    }
  }
}

}  // namespace

std::vector<CaseRow> run_cases(const Study& st, const std::vector<Case>& cases, std::size_t first,
                               std::size_t last, int threads) {
  last = std::min(last, cases.size());
  // Load every variant's artifacts once, before the workers share the cache.
  closedloop::ArtifactCache cache;
  for (const auto& v : st.variants)
    (void)closedloop::load_run(sim::load_scenario_document(v.scenario, v.scenario_path), &cache);
  const std::size_t nv = st.variants.size();
  std::vector<CaseRow> rows((last - first) * nv);
  std::atomic<std::size_t> next{first};
  std::mutex error_mutex;
  std::string error;
  bool input_error = false;
  auto worker = [&] {
    while (true) {
      const std::size_t i = next.fetch_add(1);
      if (i >= last) return;
      for (std::size_t v = 0; v < nv; ++v) {
        try {
          Json doc = st.variants[v].scenario;
          io::Origins origins;  // each edited value's source, named by the messages about it
          for (const auto& [ptr, value] : cases[i].scenario_edits) {
            const Json::json_pointer jp(ptr);
            if (ptr.rfind("/control/", 0) == 0 && !doc.contains("control")) continue;
            doc[jp] = value;
            add_edit_origins(st, cases[i], ptr, value, origins);
          }
          const closedloop::RunInputs in = closedloop::load_run(
              sim::load_scenario_document(doc, st.variants[v].scenario_path, &origins), &cache);
          const closedloop::RunResult r = closedloop::run(in);
          CaseRow row = row_of(in, closedloop::summarise(in, r));
          row.case_index = cases[i].index;
          row.variant = st.variants[v].name;
          row.values = cases[i].values;
          rows[(i - first) * nv + v] = std::move(row);
        } catch (const std::exception& e) {
          const std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty()) {
            error = "case " + std::to_string(cases[i].index) + ", variant " + st.variants[v].name +
                    ": " + e.what();
            input_error = dynamic_cast<const InputError*>(&e) != nullptr;
          }
          next = last;
          return;
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (!error.empty()) {
    if (input_error) throw InputError(st.file + ": " + error);
    throw NumericalError(st.file + ": " + error);
  }
  return rows;
}

std::string rows_csv_header(const Study& st) {
  std::string h = "case,variant";
  if (st.kind == Study::Kind::kSweep)
    for (const auto& a : st.axes) h += "," + a.name;
  else
    for (int k = 1; k <= 2; ++k)
      for (const char* l : {"region", "time_s", "pu"}) h += ",event" + std::to_string(k) + "_" + l;
  h += ",worst_region,worst_min_deviation_hz,worst_max_deviation_hz,max_rocof_hz_per_s,"
       "settling_time_s,effort,effort_squared,"
       "above_ufls,scheduled_power,headroom,slew,tie_line,failed_qp_solves";
  return h;
}

std::string rows_csv_header(const Study& st, const std::vector<Case>& cases) {
  if (cases.empty()) return rows_csv_header(st);
  std::string h = "case,variant";
  for (const auto& l : cases[0].labels) h += "," + l;
  h += ",worst_region,worst_min_deviation_hz,worst_max_deviation_hz,max_rocof_hz_per_s,"
       "settling_time_s,effort,effort_squared,"
       "above_ufls,scheduled_power,headroom,slew,tie_line,failed_qp_solves";
  return h;
}

std::string rows_csv(const std::vector<CaseRow>& rows) {
  std::string out;
  for (const auto& r : rows) {
    out += std::to_string(r.case_index) + "," + r.variant;
    for (const auto& v : r.values) out += "," + v;
    out += "," + r.worst_region + ",";
    io::append_number(out, r.worst_min_deviation_hz);
    out += ",";
    io::append_number(out, r.worst_max_deviation_hz);
    out += ",";
    io::append_number(out, r.max_rocof_hz_per_s);
    out += ",";
    if (r.settling_time_s >= 0) io::append_number(out, r.settling_time_s);
    out += ",";
    io::append_number(out, r.effort);
    out += ",";
    io::append_number(out, r.effort_squared);
    out += std::string(",") + (r.above_ufls ? "1" : "0") + "," + (r.scheduled ? "1" : "0") + "," +
           (r.headroom ? "1" : "0") + "," + (r.slew ? "1" : "0") + "," + (r.tie ? "1" : "0") + "," +
           std::to_string(r.failed_qp_solves) + "\n";
  }
  return out;
}

std::vector<CaseRow> parse_rows_csv(const std::string& text, const std::string& origin,
                                    std::string* header) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw InputError(origin + ": empty; expected a header line");
  if (header) *header = line;
  const std::size_t ncols = static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
  const std::size_t nvalues = ncols - 15;
  std::vector<CaseRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    std::vector<std::string> f;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.push_back("");
    if (f.size() != ncols) {
      throw InputError(origin + ": line " + std::to_string(line_no) + ": " +
                       std::to_string(f.size()) + " fields; expected " + std::to_string(ncols));
    }
    try {
      CaseRow r;
      std::size_t k = 0;
      r.case_index = std::stoi(f[k++]);
      r.variant = f[k++];
      for (std::size_t j = 0; j < nvalues; ++j) r.values.push_back(f[k++]);
      r.worst_region = f[k++];
      r.worst_min_deviation_hz = std::stod(f[k++]);
      r.worst_max_deviation_hz = std::stod(f[k++]);
      r.max_rocof_hz_per_s = std::stod(f[k++]);
      r.settling_time_s = f[k].empty() ? -1.0 : std::stod(f[k]);
      ++k;
      r.effort = std::stod(f[k++]);
      r.effort_squared = std::stod(f[k++]);
      r.above_ufls = f[k++] == "1";
      r.scheduled = f[k++] == "1";
      r.headroom = f[k++] == "1";
      r.slew = f[k++] == "1";
      r.tie = f[k++] == "1";
      r.failed_qp_solves = std::stoi(f[k++]);
      rows.push_back(std::move(r));
    } catch (const std::logic_error&) {
      throw InputError(origin + ": line " + std::to_string(line_no) + ": not a result row");
    }
  }
  return rows;
}

namespace {

std::string shard_footer(const Study& st, int shard, std::size_t first, std::size_t last,
                         std::size_t rows, const std::string& body_hash) {
  return "#ffr-shard study=" + st.hash + " shard=" + std::to_string(shard) + " cases=" +
         std::to_string(first) + "-" + std::to_string(last == 0 ? 0 : last - 1) +
         " rows=" + std::to_string(rows) + " sha256=" + body_hash;
}

std::string slurp_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The value of "key=" in a footer ("" if absent).
std::string footer_field(const std::string& footer, const std::string& key) {
  const std::string k = " " + key + "=";
  const auto at = footer.find(k);
  if (at == std::string::npos) return "";
  const auto from = at + k.size();
  return footer.substr(from, footer.find(' ', from) - from);
}

}  // namespace

std::string shard_text(const Study& st, int shard, std::size_t first, std::size_t last,
                       const std::vector<CaseRow>& rows) {
  const std::string body = rows_csv_header(st) + "\n" + rows_csv(rows);
  return body + shard_footer(st, shard, first, last, rows.size(), io::sha256_hex(body)) + "\n";
}

std::vector<CaseRow> read_shard(const Study& st, int shard, std::size_t first, std::size_t last,
                                const std::string& path) {
  const std::string text = slurp_file(path);
  const std::string fix = " (a truncated, edited or foreign shard file: ffr study resubmit runs the shard again)";
  if (text.empty()) throw InputError(path + ": empty; expected a shard file with its footer" + fix);
  // The footer: the last line, which ends the file.
  if (text.back() != '\n')
    throw InputError(path + ": no footer line (#ffr-shard ...) at the end: the file was cut short" + fix);
  const auto cut = text.rfind('\n', text.size() - 2);
  const std::string body = cut == std::string::npos ? "" : text.substr(0, cut + 1);
  const std::string footer = text.substr(cut == std::string::npos ? 0 : cut + 1);
  const std::string footer_line = footer.substr(0, footer.size() - 1);
  if (footer_line.rfind("#ffr-shard ", 0) != 0)
    throw InputError(path + ": no footer line (#ffr-shard ...) at the end: the file was cut short or is not a shard file" + fix);
  const std::size_t want_rows = (last - first) * st.variants.size();
  auto mismatch = [&](const std::string& key, const std::string& want) {
    const std::string got = footer_field(footer_line, key);
    if (got != want)
      throw InputError(path + ": footer " + key + "=" + (got.empty() ? "(none)" : got) + "; expected " +
                       want + fix);
  };
  mismatch("study", st.hash);
  mismatch("shard", std::to_string(shard));
  mismatch("cases", std::to_string(first) + "-" + std::to_string(last == 0 ? 0 : last - 1));
  mismatch("rows", std::to_string(want_rows));
  const std::string got_hash = io::sha256_hex(body);
  if (footer_field(footer_line, "sha256") != got_hash)
    throw InputError(path + ": footer sha256=" + footer_field(footer_line, "sha256") +
                     " but the rows hash to " + got_hash + ": the file was edited or damaged" + fix);
  std::string header;
  auto rows = parse_rows_csv(body, path, &header);
  if (header != rows_csv_header(st))
    throw InputError(path + ": header does not match the study's plan" + fix);
  if (rows.size() != want_rows)
    throw InputError(path + ": " + std::to_string(rows.size()) + " rows; expected " +
                     std::to_string(want_rows) + fix);
  const std::size_t nv = st.variants.size();
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t want_case = first + r / nv;
    const std::string& want_variant = st.variants[r % nv].name;
    if (rows[r].case_index != static_cast<int>(want_case) || rows[r].variant != want_variant)
      throw InputError(path + ": line " + std::to_string(r + 2) + ": case " +
                       std::to_string(rows[r].case_index) + ", variant " + rows[r].variant +
                       "; expected case " + std::to_string(want_case) + ", variant " + want_variant + fix);
  }
  return rows;
}

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

struct VariantSummary {
  std::string name;
  int n = 0, above = 0, settled = 0, scheduled = 0, headroom = 0, slew = 0, tie = 0, failed = 0;
  std::vector<double> min_dev, settling, effort;
};

std::vector<VariantSummary> by_variant(const Study& st, const std::vector<CaseRow>& rows) {
  std::vector<VariantSummary> out;
  for (const auto& v : st.variants) {
    VariantSummary s;
    s.name = v.name;
    for (const auto& r : rows) {
      if (r.variant != v.name) continue;
      ++s.n;
      s.above += r.above_ufls;
      s.scheduled += r.scheduled;
      s.headroom += r.headroom;
      s.slew += r.slew;
      s.tie += r.tie;
      s.failed += r.failed_qp_solves;
      s.min_dev.push_back(r.worst_min_deviation_hz);
      s.effort.push_back(r.effort);
      if (r.settling_time_s >= 0) {
        ++s.settled;
        s.settling.push_back(r.settling_time_s);
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

std::string summary_markdown(const Study& st, const std::vector<CaseRow>& rows) {
  const auto sums = by_variant(st, rows);
  std::string out = "### Study " + st.name + " (" +
                    (st.kind == Study::Kind::kSweep ? "sweep" : "Monte Carlo") + ", " +
                    std::to_string(sums.empty() ? 0 : sums[0].n) + " cases x " +
                    std::to_string(st.variants.size()) + " variants)\n\n";
  out += "| variant | cases | above UFLS | worst min Δf p5 / median / p95 [Hz] | settling median / "
         "p95 [s] (settled) | effort median | scheduled | headroom | slew | tie | failed QPs |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|\n";
  char line[512];
  for (const auto& s : sums) {
    std::snprintf(line, sizeof line,
                  "| %s | %d | %.1f %% | %.4f / %.4f / %.4f | %.2f / %.2f (%d) | %.4f | %d | %d | "
                  "%d | %d | %d |\n",
                  s.name.c_str(), s.n, s.n ? 100.0 * s.above / s.n : 0.0, quantile(s.min_dev, 0.05),
                  quantile(s.min_dev, 0.5), quantile(s.min_dev, 0.95), quantile(s.settling, 0.5),
                  quantile(s.settling, 0.95), s.settled, quantile(s.effort, 0.5), s.scheduled,
                  s.headroom, s.slew, s.tie, s.failed);
    out += line;
  }
  if (st.kind == Study::Kind::kSweep) {
    out += "\nPer case (worst region):\n\n| case |";
    for (const auto& a : st.axes) out += " " + a.name + " |";
    out += " variant | worst region | min Δf [Hz] | settling [s] | effort |\n|---|";
    for (std::size_t k = 0; k < st.axes.size(); ++k) out += "---|";
    out += "---|---|---|---|---|\n";
    for (const auto& r : rows) {
      out += "| " + std::to_string(r.case_index) + " |";
      for (const auto& v : r.values) out += " " + v + " |";
      std::snprintf(line, sizeof line, " %s | %s | %.4f | %s | %.4f |\n", r.variant.c_str(),
                    r.worst_region.c_str(), r.worst_min_deviation_hz,
                    r.settling_time_s >= 0 ? number_text(r.settling_time_s).c_str() : "NA",
                    r.effort);
      out += line;
    }
    for (const auto& s : sums) {
      if (s.min_dev.empty()) continue;
      const double lo = *std::min_element(s.min_dev.begin(), s.min_dev.end());
      const double hi = *std::max_element(s.min_dev.begin(), s.min_dev.end());
      std::snprintf(line, sizeof line,
                    "\n%s: worst min Δf from %.4f to %.4f Hz over the sweep, a spread of %.2f %% "
                    "of the deepest.\n",
                    s.name.c_str(), lo, hi, 100.0 * (hi - lo) / std::abs(lo));
      out += line;
    }
  }
  return out;
}

Json summary_json(const Study& st, const std::vector<CaseRow>& rows) {
  Json vars = Json::array();
  auto q = [](const std::vector<double>& v, double p) {
    const double x = quantile(v, p);
    return std::isfinite(x) ? Json(x) : Json(nullptr);
  };
  for (const auto& s : by_variant(st, rows)) {
    vars.push_back({{"name", s.name},
                    {"cases", s.n},
                    {"share_above_ufls", s.n ? static_cast<double>(s.above) / s.n : 0.0},
                    {"worst_min_deviation_hz", {{"p5", q(s.min_dev, 0.05)}, {"median", q(s.min_dev, 0.5)}, {"p95", q(s.min_dev, 0.95)}}},
                    {"settling_time_s", {{"settled", s.settled}, {"median", q(s.settling, 0.5)}, {"p95", q(s.settling, 0.95)}}},
                    {"effort", {{"median", q(s.effort, 0.5)}, {"p95", q(s.effort, 0.95)}}},
                    {"violations", {{"scheduled_power", s.scheduled}, {"headroom", s.headroom}, {"slew", s.slew}, {"tie_line", s.tie}}},
                    {"failed_qp_solves", s.failed}});
  }
  return Json{{"schema", "ffr.study-summary/1"},
              {"study", {{"name", st.name}, {"file", st.file}, {"hash_sha256", st.hash}}},
              {"kind", st.kind == Study::Kind::kSweep ? "sweep" : "monte_carlo"},
              {"seed", st.seed},
              {"variants", vars}};
}

namespace {

std::string shard_path(const std::string& dir, int k) {
  char name[64];
  std::snprintf(name, sizeof name, "/shards/shard-%05d.csv", k);
  return dir + name;
}

}  // namespace

void collect(const Study& st, const std::string& dir) {
  const std::size_t n = num_cases(st);
  const int shards = num_shards(st, n);
  const std::string header = rows_csv_header(st);
  std::vector<CaseRow> rows;
  std::vector<std::string> missing;
  std::size_t invalid = 0;
  for (int k = 0; k < shards; ++k) {
    const std::string path = shard_path(dir, k);
    const auto [a, b] = shard_range(st, n, k);
    const std::string name = "shard " + std::to_string(k) + " (cases " + std::to_string(a) + "-" +
                             std::to_string(b - 1) + ")";
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
      missing.push_back(name);
      continue;
    }
    try {
      auto part = read_shard(st, k, a, b, path);
      rows.insert(rows.end(), std::make_move_iterator(part.begin()), std::make_move_iterator(part.end()));
    } catch (const InputError& e) {
      ++invalid;
      std::string why = e.what();
      const auto paren = why.find(" (a truncated, edited or foreign shard file");
      if (paren != std::string::npos) why = why.substr(0, paren);
      missing.push_back(name + " invalid: " + why);
    }
  }
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw InputError(dir + ": the study is incomplete: " + std::to_string(missing.size()) + " of " +
                     std::to_string(shards) + " shards " + (invalid ? "missing or invalid" : "missing") +
                     ": " + list + "; no summary written (run or resubmit them, then collect)");
  }
  const std::string cases_text =
      header + "\n" + io::checked_table_text(dir + "/cases.csv", [&] { return rows_csv(rows); });
  const std::string md = summary_markdown(st, rows);
  const std::string js = io::checked_json_text(dir + "/summary.json", summary_json(st, rows), 1);
  // One group: summary.json out first and back last (a folder with summary.json holds one
  // complete summary), SIGINT/SIGTERM held until all three are in place.
  const io::InterruptDeferral hold;
  io::remove_file_if_exists(dir + "/summary.json");
  io::write_file_atomic(dir + "/cases.csv", cases_text);
  io::write_file_atomic(dir + "/summary.md", md);
  io::write_file_atomic(dir + "/summary.json", js);
}

}  // namespace ffr::study
