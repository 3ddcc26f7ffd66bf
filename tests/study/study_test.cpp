// lib/study against independent references: the sweep's cartesian expansion written out by
// hand, the Monte Carlo draws replayed from each case's own stream in the documented order
// (docs/study.md), determinism and prefix stability of the case list, shards that cover every
// case exactly once, the summary statistics against nearest-rank quantiles counted by brute
// force, a shard run alone against the full run's slice, and the messages for bad studies.
// Runs use a 3 s copy of the open-loop scenario fig2-ksa-2030 (CVODE, no artifacts needed).
#include <catch2/catch.hpp>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "closedloop/closed_loop.hpp"
#include "closedloop/run_output.hpp"
#include "io/errors.hpp"
#include "io/json_reader.hpp"
#include "io/random.hpp"
#include "sim/scenario.hpp"
#include "study/backend.hpp"
#include "study/study.hpp"
#include "test_support.hpp"

using namespace ffr;
using io::Json;
using Catch::Contains;
using Catch::Matches;
using Catch::StartsWith;

namespace {

namespace fs = std::filesystem;

// This process's scratch folder, removed at exit.
struct StudyScratch {
  std::string path;
  StudyScratch() {
    path = (fs::temp_directory_path() / ("ffr-study-test-" + std::to_string(::getpid()))).string();
    fs::create_directories(path);
  }
  ~StudyScratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

const std::string& scratch() {
  static StudyScratch d;
  return d.path;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p = scratch() + "/" + name;
  fs::create_directories(fs::path(p).parent_path());
  std::ofstream(p, std::ios::binary) << text;
  return p;
}


const std::string kFig2 = test::source_path("configs/scenarios/fig2-ksa-2030.json");
// In the grid file's order.
const std::vector<std::string> kKsaRegions = {"Central", "Eastern", "Southern", "Western"};

// fig2-ksa-2030 shortened to 3 s (its nadir falls at 0.78 s after the event), grid by absolute
// path, so that a case runs in a few milliseconds.
std::string short_open_loop() {
  static const std::string p = [] {
    Json s = io::parse_json_file(kFig2);
    s["name"] = "fig2-short";
    s["duration_s"] = 3.0;
    s["grid"] = test::source_path("configs/ksa-2030.json");
    return write("fig2-short.json", s.dump(1));
  }();
  return p;
}

// A study file in the scratch folder from a JSON document.
std::string study_file(const std::string& name, const Json& doc) { return write(name, doc.dump(1)); }

Json sweep_study() {
  return Json{{"schema", "ffr.study/1"},
              {"name", "two-axes"},
              {"variants", {{{"name", "open"}, {"scenario", kFig2}}}},
              {"sweep",
               {{"axes",
                 {{{"name", "duration"}, {"scenario", {"/duration_s"}}, {"values", {5, 10, 20}}},
                  {{"name", "damping_pu"},
                   {"grid", {"/regions/0/damping_pu", "/regions/2/damping_pu"}},
                   {"values", {0.8, 1.0}}}}}}},
              {"seed", 11},
              {"shard_size", 4}};
}

Json monte_carlo_study(int count, const std::string& scenario, std::uint64_t seed = 2030) {
  return Json{{"schema", "ffr.study/1"},
              {"name", "mc"},
              {"variants", {{{"name", "open"}, {"scenario", scenario}}}},
              {"monte_carlo",
               {{"count", count},
                {"magnitude_pu", {0.01, 0.03}},
                {"time_s", {0.0, 4.0}},
                {"second_event", {{"probability", 0.3}, {"delay_s", {2.0, 10.0}}}}}},
              {"seed", seed},
              {"shard_size", 25}};
}

bool same_case(const study::Case& a, const study::Case& b) {
  if (a.index != b.index || a.seed != b.seed || a.labels != b.labels || a.values != b.values ||
      a.scenario_edits.size() != b.scenario_edits.size())
    return false;
  for (std::size_t k = 0; k < a.scenario_edits.size(); ++k)
    if (a.scenario_edits[k].first != b.scenario_edits[k].first ||
        a.scenario_edits[k].second != b.scenario_edits[k].second)
      return false;
  return true;
}

// a is b written with 10 significant digits and read back: |a - b| <= 5e-10 |b|.
bool close10(double a, double b) { return std::abs(a - b) <= 5.000001e-10 * std::abs(b); }

// The reference SplitMix64 (Steele, Lea, Flood 2014; Vigna's splitmix64.c), written out here.
std::uint64_t splitmix_next(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Sweeps

TEST_CASE("a sweep expands into the cartesian product with the last axis fastest", "[study]") {
  const study::Study st = study::load_study(study_file("sweep.json", sweep_study()));
  REQUIRE(st.kind == study::Study::Kind::kSweep);
  REQUIRE(st.region_names == kKsaRegions);
  const std::vector<study::Case> cases = study::plan(st);
  REQUIRE(cases.size() == 6);
  // Written out by hand: (duration, damping) for case 0..5.
  const std::vector<std::pair<double, double>> want = {{5, 0.8},  {5, 1.0},  {10, 0.8},
                                                       {10, 1.0}, {20, 0.8}, {20, 1.0}};
  const std::vector<std::string> want_text = {"5", "0.8", "5", "1", "10", "0.8",
                                              "10", "1", "20", "0.8", "20", "1"};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    INFO("case " << i);
    const study::Case& c = cases[i];
    CHECK(c.index == static_cast<int>(i));
    CHECK(c.seed == io::derive_seed(11, i));
    CHECK(c.labels == std::vector<std::string>{"duration", "damping_pu"});
    CHECK(c.values == std::vector<std::string>{want_text[2 * i], want_text[2 * i + 1]});
    // The scenario target first, then one grid_set entry per grid target, in the file's order.
    REQUIRE(c.scenario_edits.size() == 2);
    CHECK(c.scenario_edits[0].first == "/duration_s");
    CHECK(c.scenario_edits[0].second.get<double>() == want[i].first);
    CHECK(c.scenario_edits[1].first == "/grid_set");
    const Json expect_set = Json::array({{{"pointer", "/regions/0/damping_pu"}, {"value", want[i].second}},
                                         {{"pointer", "/regions/2/damping_pu"}, {"value", want[i].second}}});
    CHECK(c.scenario_edits[1].second == expect_set);
  }
  CHECK(study::num_shards(st, cases.size()) == 2);  // shard_size 4
}

TEST_CASE("a sweep case applied to the scenario sets the value at each pointer", "[study]") {
  const study::Study st = study::load_study(study_file("sweep.json", sweep_study()));
  const std::vector<study::Case> cases = study::plan(st);
  // Case 3 = (10 s, D = 1.0): the edited document parses to a scenario with those values.
  Json doc = st.variants[0].scenario;
  for (const auto& [ptr, value] : cases[3].scenario_edits) doc[Json::json_pointer(ptr)] = value;
  CHECK(doc[Json::json_pointer("/duration_s")].get<double>() == 10.0);
  CHECK(doc[Json::json_pointer("/grid_set/1/pointer")] == "/regions/2/damping_pu");
  CHECK(doc[Json::json_pointer("/grid_set/1/value")].get<double>() == 1.0);
  const sim::Scenario sc = sim::load_scenario_document(doc, st.variants[0].scenario_path);
  CHECK(sc.duration_s == 10.0);
  CHECK(sc.events.size() == 1);  // the rest of the base scenario is untouched
}

TEST_CASE("string and array sweep values are written as text without commas", "[study]") {
  Json doc = sweep_study();
  doc["sweep"]["axes"] = Json::array(
      {{{"name", "name"}, {"scenario", {"/name"}}, {"values", {"alpha", "beta"}}},
       {{"name", "events"}, {"scenario", {"/events/0/magnitude_pu"}}, {"values", {Json::array({1, 2})}}}});
  const study::Study st = study::load_study(study_file("sweep-text.json", doc));
  const auto cases = study::plan(st);
  REQUIRE(cases.size() == 2);
  CHECK(cases[0].values == std::vector<std::string>{"alpha", "[1;2]"});  // ',' would split the CSV
  CHECK(cases[1].values == std::vector<std::string>{"beta", "[1;2]"});
}

// ---------------------------------------------------------------------------------------------
// Monte Carlo

TEST_CASE("the seeded generator matches the reference SplitMix64 and derive_seed its formula", "[study]") {
  // Published first outputs of splitmix64.c from state 0.
  io::SplitMix64 g(0);
  CHECK(g.next() == 0xe220a8397b1dcdafULL);
  CHECK(g.next() == 0x6e789e6aa1b965f4ULL);
  CHECK(g.next() == 0x06c45d188009454fULL);
  for (std::uint64_t seed : {0ULL, 1ULL, 2030ULL, 9007199254740991ULL}) {
    for (std::uint64_t i : {0ULL, 1ULL, 7ULL, 123456ULL}) {
      std::uint64_t x = seed ^ (0xD1B54A32D192ED03ULL * (i + 1));  // docs: derive_seed(seed, i)
      CHECK(io::derive_seed(seed, i) == splitmix_next(x));
    }
  }
  // Independent streams: 10000 case seeds of one study are distinct, and differ between studies.
  std::set<std::uint64_t> seen;
  for (std::uint64_t i = 0; i < 10000; ++i) seen.insert(io::derive_seed(2030, i));
  CHECK(seen.size() == 10000);
  CHECK(io::derive_seed(2030, 5) != io::derive_seed(2031, 5));
}

TEST_CASE("each Monte Carlo case replays from its own seed in the documented draw order", "[study]") {
  const study::Study st = study::load_study(study_file("mc.json", monte_carlo_study(400, kFig2)));
  REQUIRE(st.kind == study::Study::Kind::kMonteCarlo);
  const auto cases = study::plan(st);
  REQUIRE(cases.size() == 400);
  const std::vector<std::string> labels = {"event1_region", "event1_time_s", "event1_pu",
                                           "event2_region", "event2_time_s", "event2_pu"};
  int seconds = 0;
  std::set<std::string> regions_seen;
  for (const auto& c : cases) {
    INFO("case " << c.index);
    REQUIRE(c.seed == io::derive_seed(2030, static_cast<std::uint64_t>(c.index)));
    CHECK(c.labels == labels);
    // Region (uniform over the 4), time in [0, 4], magnitude in [0.01, 0.03], then the
    // second-event coin, then the second event at a delay in [2, 10] s.
    io::SplitMix64 r(c.seed);
    const std::size_t region = std::min<std::size_t>(3, static_cast<std::size_t>(r.uniform() * 4.0));
    const double t1 = 0.0 + 4.0 * r.uniform();
    const double m1 = 0.01 + (0.03 - 0.01) * r.uniform();
    const bool second = r.uniform() < 0.3;
    CHECK(c.values[0] == kKsaRegions[region]);
    // The columns are the 10-significant-digit text of the values (io::append_number); the
    // events the case runs carry the exact doubles.
    CHECK(close10(std::stod(c.values[1]), t1));
    CHECK(close10(std::stod(c.values[2]), -m1));
    REQUIRE(c.scenario_edits.size() >= 2);
    CHECK(c.scenario_edits[0].first == "/events");
    const Json& events = c.scenario_edits[0].second;
    REQUIRE(events.size() == (second ? 2u : 1u));
    CHECK(events[0] == Json{{"region", kKsaRegions[region]}, {"time_s", t1}, {"magnitude_pu", -m1}});
    if (second) {
      ++seconds;
      const std::size_t region2 = std::min<std::size_t>(3, static_cast<std::size_t>(r.uniform() * 4.0));
      const double lo = t1 + 2.0, hi = t1 + 10.0;
      const double t2 = lo + (hi - lo) * r.uniform();
      const double m2 = 0.01 + (0.03 - 0.01) * r.uniform();
      CHECK(events[1] == Json{{"region", kKsaRegions[region2]}, {"time_s", t2}, {"magnitude_pu", -m2}});
      CHECK(c.values[3] == kKsaRegions[region2]);
      CHECK(close10(std::stod(c.values[4]), t2));
      CHECK(close10(std::stod(c.values[5]), -m2));
      CHECK(t2 - t1 >= 2.0);
      CHECK(t2 - t1 <= 10.0);
    } else {
      CHECK(c.values[3].empty());
      CHECK(c.values[4].empty());
      CHECK(c.values[5].empty());
    }
    CHECK(t1 >= 0.0);
    CHECK(t1 <= 4.0);
    CHECK(m1 >= 0.01);
    CHECK(m1 <= 0.03);
    regions_seen.insert(c.values[0]);
    // The estimate starts at 0; the oracle re-initialises it, seeded from the case (default on).
    CHECK(c.scenario_edits[1].first == "/control/initial_disturbance_pu");
    CHECK(c.scenario_edits[1].second == Json::object());
    REQUIRE(c.scenario_edits.size() == 3);
    CHECK(c.scenario_edits[2].first == "/control/reinitialize_on_event");
    CHECK(c.scenario_edits[2].second ==
          Json{{"detector", "oracle"}, {"seed", static_cast<std::int64_t>(c.seed >> 11)}});
  }
  CHECK(regions_seen.size() == 4);
  // 400 Bernoulli(0.3) draws: mean 120, sd 9.2; +-4 sd.
  CHECK(seconds >= 83);
  CHECK(seconds <= 157);
}

TEST_CASE("Monte Carlo options: regions, no second event, no re-initialisation", "[study]") {
  Json doc = monte_carlo_study(50, kFig2, 3);
  doc["monte_carlo"]["regions"] = {"Western", "Southern"};
  doc["monte_carlo"]["second_event"] = {{"probability", 0.0}};
  doc["monte_carlo"]["reinitialize"] = false;
  doc["monte_carlo"]["magnitude_pu"] = {0.02, 0.02};
  const auto cases = study::plan(study::load_study(study_file("mc-options.json", doc)));
  REQUIRE(cases.size() == 50);
  for (const auto& c : cases) {
    INFO("case " << c.index);
    CHECK((c.values[0] == "Western" || c.values[0] == "Southern"));
    CHECK(c.values[2] == "-0.02");
    CHECK(c.values[3].empty());
    CHECK(c.scenario_edits.size() == 2);  // no /control/reinitialize_on_event
  }
}

TEST_CASE("the Monte Carlo case list is deterministic and a longer study extends it", "[study]") {
  const std::string path = study_file("mc-det.json", monte_carlo_study(60, kFig2));
  const auto a = study::plan(study::load_study(path));
  const auto b = study::plan(study::load_study(path));
  REQUIRE(a.size() == 60);
  REQUIRE(b.size() == 60);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(same_case(a[i], b[i]));
  // A study of 2N cases starts with the N cases of the N-case study (docs/study.md).
  const auto longer = study::plan(study::load_study(study_file("mc-det-120.json", monte_carlo_study(120, kFig2))));
  REQUIRE(longer.size() == 120);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(same_case(a[i], longer[i]));
  // Another seed gives another list.
  const auto other = study::plan(study::load_study(study_file("mc-det-seed.json", monte_carlo_study(60, kFig2, 2031))));
  int same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += a[i].values == other[i].values;
  CHECK(same == 0);
}

TEST_CASE("the case list of a study folder is the plan, and each shard is its slice", "[study]") {
  Json doc = monte_carlo_study(23, short_open_loop());
  doc["shard_size"] = 5;
  const std::string path = study_file("folder/mc-folder.json", doc);
  const auto full = study::plan(study::load_study(path));
  study::SubmitOptions o;
  o.dry_run = true;
  o.quiet = true;
  o.shard_size = 4;  // --shard-size overrides the study's
  study::submit(path, scratch() + "/folder/out", o, false);
  const study::StudyFolder f = study::open_study_folder(scratch() + "/folder/out");
  CHECK(f.study.shard_size == 4);
  REQUIRE(f.shards == 6);  // ceil(23 / 4)
  REQUIRE(f.num_cases == full.size());
  for (int k = 0; k < f.shards; ++k) {
    INFO("shard " << k);
    CHECK(f.first_case(k) == static_cast<std::size_t>(4 * k));
    CHECK(f.end_case(k) == std::min<std::size_t>(23, static_cast<std::size_t>(4 * k + 4)));
    const auto slice = f.shard_cases(k);
    REQUIRE(slice.size() == f.end_case(k) - f.first_case(k));
    for (std::size_t i = f.first_case(k); i < f.end_case(k); ++i)
      CHECK(same_case(slice[i - f.first_case(k)], full[i]));
  }
}

// ---------------------------------------------------------------------------------------------
// Shards

TEST_CASE("shards cover every case exactly once, in order, none empty or oversized", "[study]") {
  for (int size : {1, 3, 10, 25, 1000}) {
    for (std::size_t n : {1u, 2u, 9u, 10u, 11u, 25u, 26u, 99u, 100u, 1001u}) {
      INFO("n = " << n << ", shard size = " << size);
      study::StudyFolder f;
      f.study.shard_size = size;
      f.num_cases = n;
      f.shards = study::num_shards(f.study, n);
      CHECK(f.shards == static_cast<int>((n + static_cast<std::size_t>(size) - 1) / static_cast<std::size_t>(size)));
      std::vector<int> hits(n, 0);
      std::size_t expect_first = 0;
      for (int k = 0; k < f.shards; ++k) {
        const std::size_t a = f.first_case(k), b = f.end_case(k);
        CHECK(a == expect_first);  // contiguous
        CHECK(b > a);              // not empty
        CHECK(b - a <= static_cast<std::size_t>(size));
        for (std::size_t i = a; i < b && i < n; ++i) ++hits[i];
        expect_first = b;
      }
      CHECK(expect_first == n);
      CHECK(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }));
    }
  }
}

TEST_CASE("a shard run alone gives the rows of the full run's slice, byte for byte", "[study]") {
  Json doc = monte_carlo_study(5, short_open_loop(), 17);
  doc["monte_carlo"]["time_s"] = {0.0, 1.0};
  doc["monte_carlo"]["second_event"] = {{"probability", 0.0}};
  doc["shard_size"] = 2;
  const std::string path = study_file("alone/mc-alone.json", doc);
  const study::Study st = study::load_study(path);
  const auto cases = study::plan(st);
  const auto all = study::run_cases(st, cases, 0, cases.size(), 2);
  REQUIRE(all.size() == 5);
  for (std::size_t i = 0; i < all.size(); ++i) {
    CHECK(all[i].case_index == static_cast<int>(i));
    CHECK(all[i].variant == "open");
    CHECK(all[i].values == cases[i].values);
    CHECK(all[i].worst_min_deviation_hz < 0.0);
    CHECK(all[i].worst_max_deviation_hz >= all[i].worst_min_deviation_hz);
    CHECK(all[i].failed_qp_solves == 0);
  }
  study::SubmitOptions o;
  o.dry_run = true;
  o.quiet = true;
  study::submit(path, scratch() + "/alone/out", o, false);
  const study::StudyFolder f = study::open_study_folder(scratch() + "/alone/out");
  REQUIRE(f.shards == 3);
  study::run_shard(f, 1, 1);
  const std::vector<study::CaseRow> slice(all.begin() + 2, all.begin() + 4);
  CHECK(test::read_file(f.shard_file(1)) == study::shard_text(st, 1, 2, 4, slice));
  CHECK_THAT(test::read_file(f.shard_file(1)),
             StartsWith(study::rows_csv_header(st, cases) + "\n" + study::rows_csv(slice) + "#ffr-shard study=" + st.hash +
                        " shard=1 cases=2-3 rows=2 sha256="));
  CHECK_FALSE(fs::exists(f.shard_file(0)));
  // collect names the shards still missing and writes no summary.
  REQUIRE_THROWS_WITH(study::collect(f.study, f.dir),
                      Contains(f.dir + ": the study is incomplete: 2 of 3 shards missing: shard 0 "
                                       "(cases 0-1), shard 2 (cases 4-4)") &&
                          Contains("no summary written"));
  CHECK_FALSE(fs::exists(f.dir + "/summary.json"));
  // Out of range.
  REQUIRE_THROWS_WITH(study::run_shard(f, 3, 1),
                      Contains("--shard: got 3; expected a shard in [0, 2] of " + f.dir));
}

TEST_CASE("a Monte Carlo case's row is the run of the events its columns name", "[study]") {
  Json doc = monte_carlo_study(3, short_open_loop(), 5);
  doc["monte_carlo"]["time_s"] = {0.0, 1.0};
  doc["monte_carlo"]["second_event"] = {{"probability", 0.0}};
  const study::Study st = study::load_study(study_file("direct/mc-direct.json", doc));
  const auto cases = study::plan(st);
  const auto rows = study::run_cases(st, cases, 0, cases.size(), 1);
  REQUIRE(rows.size() == 3);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    INFO("case " << i);
    // The base scenario with the event drawn again from the case's seed (region, time,
    // magnitude: docs/study.md), run directly.
    io::SplitMix64 g(cases[i].seed);
    const std::size_t region = std::min<std::size_t>(3, static_cast<std::size_t>(g.uniform() * 4.0));
    const double t = 0.0 + (1.0 - 0.0) * g.uniform();
    const double m = 0.01 + (0.03 - 0.01) * g.uniform();
    CHECK(cases[i].values[0] == kKsaRegions[region]);
    Json sc = io::parse_json_file(short_open_loop());
    sc["events"] = Json::array({{{"region", kKsaRegions[region]}, {"time_s", t}, {"magnitude_pu", -m}}});
    const closedloop::RunInputs in = closedloop::load_run(sim::load_scenario_document(sc, short_open_loop()), nullptr);
    const closedloop::RunSummary s = closedloop::summarise(in, closedloop::run(in));
    double worst = 0.0, highest = -1.0, rocof = 0.0;
    std::string where;
    for (const auto& r : s.metrics.regions) {
      if (r.min_deviation_hz < worst) worst = r.min_deviation_hz, where = r.name;
      highest = std::max(highest, r.max_deviation_hz);
      rocof = std::max(rocof, r.max_rocof_hz_per_s);
    }
    CHECK(rows[i].worst_min_deviation_hz == worst);
    CHECK(rows[i].worst_max_deviation_hz == highest);
    CHECK(rows[i].worst_region == where);
    CHECK(rows[i].max_rocof_hz_per_s == rocof);
    CHECK(rows[i].max_rocof_hz_per_s > 0.0);
  }
}

TEST_CASE("a case that fails at run time is named with its variant, scenario and pointer", "[study]") {
  // A second event 2-10 s after the first does not fit in the 3 s run: the plan accepts it (it
  // does not know the run length), the run refuses it.
  Json doc = monte_carlo_study(3, short_open_loop(), 17);
  doc["monte_carlo"]["second_event"] = {{"probability", 1.0}};
  const std::string path = study_file("late/mc-late.json", doc);
  const study::Study st = study::load_study(path);
  const auto cases = study::plan(st);
  REQUIRE(cases[0].scenario_edits[0].second.size() == 2);
  REQUIRE_THROWS_AS(study::run_cases(st, cases, 0, cases.size(), 1), InputError);
  REQUIRE_THROWS_WITH(study::run_cases(st, cases, 0, cases.size(), 1),
                      Matches("^" + path + ": case 0, variant open: " + short_open_loop() +
                              R"(: /events/1/time_s: got [0-9.]+; expected a number in \[0, 3\] \(s, within the run\))" +
                              // the value came from the study's draw (docs/hardening.md §9)
                              R"( \(set by )" + path + R"(: /monte_carlo \(case 0\)\)$)"));
}

// ---------------------------------------------------------------------------------------------
// Summaries

namespace {

// The nearest-rank quantile by its definition: the smallest x in v with at least q of the
// values <= x, q = num/100 in integers (no floating-point rank).
double nearest_rank(const std::vector<double>& v, int num) {
  double best = std::nan("");
  for (double x : v) {
    std::size_t below = 0;
    for (double y : v) below += y <= x;
    if (100 * below >= static_cast<std::size_t>(num) * v.size() && !(x >= best)) best = x;
  }
  return best;
}

study::Study summary_study(study::Study::Kind kind) {
  study::Study st;
  st.name = "hand";
  st.file = "hand.json";
  st.hash = "0123456789abcdef";
  st.kind = kind;
  st.seed = 9;
  st.variants.resize(2);
  st.variants[0].name = "a";
  st.variants[1].name = "b";
  if (kind == study::Study::Kind::kSweep) {
    study::Axis ax;
    ax.name = "k";
    st.axes.push_back(ax);
  }
  return st;
}

study::CaseRow row(int i, const std::string& variant, double min_dev, double settling, double effort) {
  study::CaseRow r;
  r.case_index = i;
  r.variant = variant;
  r.values = {std::to_string(i)};
  r.worst_region = "Central";
  r.worst_min_deviation_hz = min_dev;
  r.worst_max_deviation_hz = -0.5 * min_dev;
  r.settling_time_s = settling;
  r.effort = effort;
  r.effort_squared = effort * effort;
  r.max_rocof_hz_per_s = 0.5;
  return r;
}

}  // namespace

TEST_CASE("summary statistics of known numbers", "[study]") {
  const study::Study st = summary_study(study::Study::Kind::kMonteCarlo);
  std::vector<study::CaseRow> rows;
  // Variant a: 21 cases, nadir -0.01 k for k = 1..21 (shuffled), settling 10 + k for odd k only
  // (11 settled), effort k / 100; cases 1..3 below UFLS, case 4 over the slew limit, 2 failed
  // QP solves in case 5 and 1 in case 6.
  const int order[21] = {7, 1, 19, 4, 13, 21, 2, 10, 16, 5, 8, 20, 3, 11, 14, 6, 17, 9, 12, 18, 15};
  for (int j = 0; j < 21; ++j) {
    const int k = order[j];
    study::CaseRow r = row(j, "a", -0.01 * k, k % 2 ? 10.0 + k : -1.0, k / 100.0);
    r.above_ufls = k > 3;
    r.slew = k == 4;
    r.failed_qp_solves = k == 5 ? 2 : k == 6 ? 1 : 0;
    rows.push_back(r);
  }
  // Variant b: 4 cases, none settled, every one violating the headroom and the tie-line.
  for (int j = 0; j < 4; ++j) {
    study::CaseRow r = row(j, "b", -0.1 - 0.1 * j, -1.0, 1.0);
    r.headroom = r.tie = true;
    rows.push_back(r);
  }
  const Json s = study::summary_json(st, rows);
  CHECK(s["schema"] == "ffr.study-summary/1");
  CHECK(s["kind"] == "monte_carlo");
  CHECK(s["seed"] == 9);
  CHECK(s["study"] == Json{{"name", "hand"}, {"file", "hand.json"}, {"hash_sha256", "0123456789abcdef"}});
  REQUIRE(s["variants"].size() == 2);
  const Json& a = s["variants"][0];
  CHECK(a["name"] == "a");
  CHECK(a["cases"] == 21);
  CHECK(a["share_above_ufls"].get<double>() == Approx(18.0 / 21.0).epsilon(1e-15));
  // Sorted nadirs: -0.21, -0.20, ..., -0.01. Nearest rank: p5 = 2nd (ceil 1.05), median = 11th,
  // p95 = 20th (ceil 19.95).
  CHECK(a["worst_min_deviation_hz"]["p5"].get<double>() == -0.01 * 20);
  CHECK(a["worst_min_deviation_hz"]["median"].get<double>() == -0.01 * 11);
  CHECK(a["worst_min_deviation_hz"]["p95"].get<double>() == -0.01 * 2);
  // Settled: k = 1, 3, ..., 21 -> 11, 13, ..., 31 s; median the 6th = 21 s, p95 the 11th = 31 s.
  CHECK(a["settling_time_s"]["settled"] == 11);
  CHECK(a["settling_time_s"]["median"].get<double>() == 21.0);
  CHECK(a["settling_time_s"]["p95"].get<double>() == 31.0);
  CHECK(a["effort"]["median"].get<double>() == 11 / 100.0);
  CHECK(a["effort"]["p95"].get<double>() == 20 / 100.0);
  CHECK(a["violations"] == Json{{"scheduled_power", 0}, {"headroom", 0}, {"slew", 1}, {"tie_line", 0}});
  CHECK(a["failed_qp_solves"] == 3);
  const Json& b = s["variants"][1];
  CHECK(b["cases"] == 4);
  CHECK(b["share_above_ufls"].get<double>() == 1.0);
  // Four nadirs -0.1, -0.2, -0.3, -0.4: p5 = 1st, median = 2nd (the lower middle: nearest rank,
  // not the mean of the two middle values), p95 = 4th.
  CHECK(b["worst_min_deviation_hz"]["p5"].get<double>() == Approx(-0.4).margin(1e-15));
  CHECK(b["worst_min_deviation_hz"]["median"].get<double>() == Approx(-0.3).margin(1e-15));
  CHECK(b["worst_min_deviation_hz"]["p95"].get<double>() == Approx(-0.1).margin(1e-15));
  // Nothing settled: the quantiles are null, not NaN.
  CHECK(b["settling_time_s"] == Json{{"settled", 0}, {"median", nullptr}, {"p95", nullptr}});
  CHECK(b["violations"] == Json{{"scheduled_power", 0}, {"headroom", 4}, {"slew", 0}, {"tie_line", 4}});

  const std::string md = study::summary_markdown(st, rows);
  CHECK_THAT(md, Contains("### Study hand (Monte Carlo, 21 cases x 2 variants)"));
  CHECK_THAT(md, Contains("| a | 21 | 85.7 % | -0.2000 / -0.1100 / -0.0200 | 21.00 / 31.00 (11) | 0.1100 | 0 | 0 | 1 | 0 | 3 |"));
  CHECK_THAT(md, Contains("| b | 4 | 100.0 % | -0.4000 / -0.3000 / -0.1000 | nan / nan (0) | 1.0000 | 0 | 4 | 0 | 4 | 0 |"));
}

TEST_CASE("summary quantiles are the nearest-rank quantiles for every count", "[study]") {
  const study::Study st = summary_study(study::Study::Kind::kMonteCarlo);
  io::SplitMix64 g(42);
  for (std::size_t n = 1; n <= 120; ++n) {
    std::vector<study::CaseRow> rows;
    std::vector<double> nadirs;
    for (std::size_t i = 0; i < n; ++i) {
      // Ties on purpose: nadirs on a coarse grid.
      const double x = -0.001 * std::floor(g.uniform() * 50.0);
      nadirs.push_back(x);
      rows.push_back(row(static_cast<int>(i), "a", x, 5.0, 1.0));
    }
    INFO("n = " << n);
    const Json q = study::summary_json(st, rows)["variants"][0]["worst_min_deviation_hz"];
    CHECK(q["p5"].get<double>() == nearest_rank(nadirs, 5));
    CHECK(q["median"].get<double>() == nearest_rank(nadirs, 50));
    CHECK(q["p95"].get<double>() == nearest_rank(nadirs, 95));
  }
}

TEST_CASE("a sweep summary lists every case and the nadir spread", "[study]") {
  const study::Study st = summary_study(study::Study::Kind::kSweep);
  std::vector<study::CaseRow> rows = {row(0, "a", -0.25, 12.5, 0.5), row(0, "b", -0.3, -1.0, 0.25),
                                      row(1, "a", -0.2, 10.0, 0.5), row(1, "b", -0.3, -1.0, 0.25)};
  const std::string md = study::summary_markdown(st, rows);
  CHECK_THAT(md, Contains("### Study hand (sweep, 2 cases x 2 variants)"));
  CHECK_THAT(md, Contains("| case | k | variant | worst region | min Δf [Hz] | settling [s] | effort |"));
  CHECK_THAT(md, Contains("| 0 | 0 | a | Central | -0.2500 | 12.5 | 0.5000 |"));
  CHECK_THAT(md, Contains("| 0 | 0 | b | Central | -0.3000 | NA | 0.2500 |"));
  // (hi - lo) / |lo| = 0.05 / 0.25 = 20 %; b has no spread.
  CHECK_THAT(md, Contains("a: worst min Δf from -0.2500 to -0.2000 Hz over the sweep, a spread of 20.00 % of the deepest."));
  CHECK_THAT(md, Contains("b: worst min Δf from -0.3000 to -0.3000 Hz over the sweep, a spread of 0.00 % of the deepest."));
  CHECK(study::summary_json(st, rows)["kind"] == "sweep");
}

TEST_CASE("result rows survive the shard file round trip exactly", "[study]") {
  study::Study st = summary_study(study::Study::Kind::kSweep);
  st.axes[0].name = "k";
  std::vector<study::CaseRow> rows = {row(0, "a", -0.1 / 3.0, 12.345678901234567, 1e-300),
                                      row(1, "b", -1.0 / 7.0, -1.0, 0.0)};
  rows[1].above_ufls = false;
  rows[1].scheduled = rows[1].slew = true;
  rows[1].failed_qp_solves = 4;
  const std::string header = study::rows_csv_header(st, {});
  CHECK(header ==
        "case,variant,k,worst_region,worst_min_deviation_hz,worst_max_deviation_hz,"
        "max_rocof_hz_per_s,settling_time_s,effort,"
        "effort_squared,above_ufls,scheduled_power,headroom,slew,tie_line,failed_qp_solves");
  const std::string text = header + "\n" + study::rows_csv(rows);
  std::string got_header;
  const auto back = study::parse_rows_csv(text, "shard.csv", &got_header);
  CHECK(got_header == header);
  REQUIRE(back.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK(back[i].case_index == rows[i].case_index);
    CHECK(back[i].variant == rows[i].variant);
    CHECK(back[i].values == rows[i].values);
    // Numbers are written with 10 significant digits: equal to 5e-10 relative, not bit for bit.
    CHECK(close10(back[i].worst_min_deviation_hz, rows[i].worst_min_deviation_hz));
    CHECK(close10(back[i].worst_max_deviation_hz, rows[i].worst_max_deviation_hz));
    CHECK(close10(back[i].settling_time_s, rows[i].settling_time_s));
    CHECK(close10(back[i].effort, rows[i].effort));
    CHECK(close10(back[i].effort_squared, rows[i].effort_squared));
    CHECK(back[i].above_ufls == rows[i].above_ufls);
    CHECK(back[i].scheduled == rows[i].scheduled);
    CHECK(back[i].slew == rows[i].slew);
    CHECK(back[i].headroom == rows[i].headroom);
    CHECK(back[i].failed_qp_solves == rows[i].failed_qp_solves);
  }
  CHECK(back[0].worst_min_deviation_hz == -0.03333333333);
  CHECK(back[0].worst_max_deviation_hz == 0.01666666667);  // the text written: -0.03333333333
  CHECK(back[0].settling_time_s == 12.34567890);
  // Written again, the rows give the same text: the shard file is a fixed point.
  CHECK(study::rows_csv(back) == study::rows_csv(rows));
  REQUIRE_THROWS_WITH(study::parse_rows_csv(header + "\n0,a,0,Central,-0.1\n", "shard.csv", nullptr),
                      Contains("shard.csv: line 2: 5 fields; expected 16"));
  REQUIRE_THROWS_WITH(study::parse_rows_csv(header + "\n0,a,0,Central,deep,0.1,1,,1,1,1,0,0,0,0,0\n",
                                            "shard.csv", nullptr),
                      Contains("shard.csv: line 2: not a result row"));
  REQUIRE_THROWS_WITH(study::parse_rows_csv("", "shard.csv", nullptr),
                      Contains("shard.csv: empty; expected a header line"));
}

// ---------------------------------------------------------------------------------------------
// Bad input: every message names the file and the JSON pointer.

namespace {

// Writes doc as NAME and returns the path; the check wants the path and the pointer.
std::string bad(const std::string& name, const Json& doc) { return study_file("bad/" + name, doc); }

}  // namespace

TEST_CASE("bad sweeps are refused naming the file and the pointer", "[study]") {
  SECTION("a scenario pointer that is not a field") {
    Json d = sweep_study();
    d["sweep"]["axes"][1]["scenario"] = {"/duration_s", "/integrator/rtol"};
    const std::string p = bad("not-a-field.json", d);
    REQUIRE_THROWS_AS(study::load_study(p), InputError);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /sweep/axes/1/scenario/1: got \"/integrator/rtol\"; expected a field of " + kFig2));
  }
  SECTION("a pointer with a bad escape") {
    Json d = sweep_study();
    d["sweep"]["axes"][0]["scenario"] = {"/duration~2s"};
    const std::string p = bad("escape.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /sweep/axes/0/scenario/0: got \"/duration~2s\"; expected a valid JSON pointer"));
  }
  SECTION("a grid pointer without the leading slash") {
    Json d = sweep_study();
    d["sweep"]["axes"][1]["grid"] = {"/regions/0/damping_pu", "regions/1/damping_pu"};
    const std::string p = bad("slash.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /sweep/axes/1/grid/1: got \"regions/1/damping_pu\"; expected a JSON pointer starting with /"));
  }
  SECTION("an axis without targets") {
    Json d = sweep_study();
    d["sweep"]["axes"][0].erase("scenario");
    const std::string p = bad("no-targets.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /sweep/axes/0: needs \"grid\" or \"scenario\" targets"));
  }
  SECTION("an empty value list") {
    Json d = sweep_study();
    d["sweep"]["axes"][1]["values"] = Json::array();
    const std::string p = bad("no-values.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Matches("^" + p + R"(: /sweep/axes/1/values: got \[\]; expected a non-empty array of values.*)"));
  }
  SECTION("an axis key misspelt") {
    Json d = sweep_study();
    d["sweep"]["axes"][0]["value"] = {1};
    const std::string p = bad("misspelt.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /sweep/axes/0/value: unknown key"));
  }
  SECTION("both a sweep and a Monte Carlo block") {
    Json d = sweep_study();
    d["monte_carlo"] = {{"count", 3}};
    const std::string p = bad("both.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /: needs exactly one of \"sweep\" and \"monte_carlo\""));
  }
}

TEST_CASE("bad Monte Carlo studies and variants are refused naming the file and the pointer", "[study]") {
  SECTION("a region the grid does not have") {
    Json d = monte_carlo_study(4, kFig2);
    d["monte_carlo"]["regions"] = {"Central", "Northern"};
    const std::string p = bad("region.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /monte_carlo/regions/1: got \"Northern\"; expected a region of the grid"));
  }
  SECTION("a magnitude range with min > max") {
    Json d = monte_carlo_study(4, kFig2);
    d["monte_carlo"]["magnitude_pu"] = {0.03, 0.01};
    const std::string p = bad("range.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /monte_carlo/magnitude_pu: got ") &&
                            Contains("; expected [min, max] with min <= max"));
  }
  SECTION("a magnitude in MW") {
    Json d = monte_carlo_study(4, kFig2);
    d["monte_carlo"]["magnitude_pu"] = {0.01, 300};
    const std::string p = bad("mw.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /monte_carlo/magnitude_pu/1: got 300; expected a number in [0, 1] (pu)"));
  }
  SECTION("a probability above 1") {
    Json d = monte_carlo_study(4, kFig2);
    d["monte_carlo"]["second_event"]["probability"] = 1.5;
    const std::string p = bad("probability.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /monte_carlo/second_event/probability: got 1.5; expected"));
  }
  SECTION("no count") {
    Json d = monte_carlo_study(4, kFig2);
    d["monte_carlo"].erase("count");
    const std::string p = bad("count.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /monte_carlo: missing required key \"count\""));
  }
  SECTION("a count of zero") {
    const std::string p = bad("count0.json", monte_carlo_study(0, kFig2));
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /monte_carlo/count: got 0"));
  }
  SECTION("two variants with one name") {
    Json d = monte_carlo_study(4, kFig2);
    d["variants"].push_back({{"name", "open"}, {"scenario", kFig2}});
    const std::string p = bad("dup.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /variants/1/name: got \"open\"; expected a name not used by another variant"));
  }
  SECTION("a variant scenario that does not exist, with the path it was resolved to") {
    Json d = monte_carlo_study(4, kFig2);
    d["variants"][0]["scenario"] = "../no-such.json";
    const std::string p = bad("missing.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p),
                        Contains(p + ": /variants/0/scenario: got \"../no-such.json\"; expected an ffr.scenario/1 file (resolved to " +
                                 scratch() + "/no-such.json, which does not exist)"));
  }
  SECTION("a wrong schema") {
    Json d = monte_carlo_study(4, kFig2);
    d["schema"] = "ffr.study/2";
    const std::string p = bad("schema.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /schema: got \"ffr.study/2\"; expected \"ffr.study/1\""));
  }
  SECTION("a negative seed") {
    Json d = monte_carlo_study(4, kFig2);
    d["seed"] = -1;
    const std::string p = bad("seed.json", d);
    REQUIRE_THROWS_WITH(study::load_study(p), Contains(p + ": /seed: got -1"));
  }
}

TEST_CASE("study folders and backends refuse what does not belong", "[study]") {
  REQUIRE_THROWS_WITH(study::make_backend("pbs", 1), Contains("--backend: got 'pbs'; expected local or slurm"));
  const std::string empty = scratch() + "/empty-folder";
  fs::create_directories(empty);
  REQUIRE_THROWS_WITH(study::open_study_folder(empty), Contains(empty + ": no plan.json: not a study folder"));
  // A study file edited after submission.
  const std::string path = study_file("edited/mc.json", monte_carlo_study(4, short_open_loop()));
  study::SubmitOptions o;
  o.dry_run = true;
  o.quiet = true;
  study::submit(path, scratch() + "/edited/out", o, false);
  REQUIRE_THROWS_WITH(study::submit(path, scratch() + "/edited/out", o, false),
                      Contains(scratch() + "/edited/out: already holds a submitted study (plan.json)"));
  study_file("edited/mc.json", monte_carlo_study(5, short_open_loop()));
  REQUIRE_THROWS_WITH(study::open_study_folder(scratch() + "/edited/out"),
                      Contains(scratch() + "/edited/out/plan.json: /study_hash_sha256: " + path +
                               " changed since the study was submitted"));
}

// ---------------------------------------------------------------------------------------------
// Shard files are checked (footer, hash, cases): a bad one is a failed shard, never merged.

namespace {

// The text of shard 1 of the study with one value of its first row changed by one digit.
std::string edit_one_value(const std::string& text) {
  std::string out = text;
  const auto row = out.find('\n') + 1;                // the first row
  std::size_t comma = row;
  for (int k = 0; k < 9; ++k) comma = out.find(',', comma) + 1;  // worst_min_deviation_hz is field 9
  const std::size_t digit = out.find(',', comma) - 1;             // its last digit
  out[digit] = out[digit] == '9' ? '8' : static_cast<char>(out[digit] + 1);
  return out;
}

}  // namespace

TEST_CASE("a truncated, empty, garbage, edited or foreign shard file is a failed shard that resubmit reruns",
          "[study]") {
  Json doc = monte_carlo_study(4, short_open_loop(), 23);
  doc["monte_carlo"]["time_s"] = {0.0, 1.0};
  doc["monte_carlo"]["second_event"] = {{"probability", 0.0}};
  doc["shard_size"] = 2;
  const std::string path = study_file("badshard/mc.json", doc);
  study::SubmitOptions o;
  o.quiet = true;
  o.threads = 2;
  const study::StudyFolder f = study::submit(path, scratch() + "/badshard/out", o, false);
  const std::string good0 = test::read_file(f.shard_file(0)), good1 = test::read_file(f.shard_file(1));
  const std::string cases_csv = test::read_file(f.dir + "/cases.csv");
  REQUIRE(study::status(f)[1].state == study::ShardState::kDone);
  // Another study (another seed: another hash and other values), its shard 1.
  Json other = doc;
  other["seed"] = 24;
  const std::string other_path = study_file("badshard/other.json", other);
  o.dry_run = true;
  study::submit(other_path, scratch() + "/badshard/other", o, false);
  const study::StudyFolder g = study::open_study_folder(scratch() + "/badshard/other");
  study::run_shard(g, 1, 1);
  const std::string foreign = test::read_file(g.shard_file(1));

  const std::string body = good1.substr(0, good1.rfind("#ffr-shard"));
  const std::vector<std::pair<std::string, std::pair<std::string, std::string>>> bad = {
      {"empty", {"", "shards/shard-00001.csv: empty; expected a shard file with its footer"}},
      {"cut in a row", {good1.substr(0, good1.size() / 2), "shards/shard-00001.csv: no footer line (#ffr-shard ...) at the end"}},
      {"cut before the footer (or written without one)", {body, "shards/shard-00001.csv: no footer line (#ffr-shard ...) at the end"}},
      {"garbage", {std::string("\x7f" "ELF\x01\x02\n\x00\x03", 9), "shards/shard-00001.csv: no footer line"}},
      {"a value edited by hand", {edit_one_value(good1), "but the rows hash to"}},
      {"shard 0's file", {good0, "shards/shard-00001.csv: footer shard=0; expected 1"}},
      {"another study's shard 1", {foreign, "shards/shard-00001.csv: footer study=" + g.study.hash + "; expected " + f.study.hash}},
  };
  for (const auto& [what, text_and_message] : bad) {
    INFO(what);
    const auto& [text, message] = text_and_message;
    REQUIRE(text != good1);
    io::write_file_atomic(f.shard_file(1), text);
    const auto st = study::status(f);
    CHECK(st[0].state == study::ShardState::kDone);
    CHECK(st[1].state == study::ShardState::kFailed);
    CHECK_THAT(st[1].detail, StartsWith("invalid shard file: ") && Contains(message));
    REQUIRE_THROWS_AS(study::collect(f.study, f.dir), InputError);
    REQUIRE_THROWS_WITH(study::collect(f.study, f.dir),
                        Contains(f.dir + ": the study is incomplete: 1 of 2 shards missing or invalid: shard 1 (cases 2-3) invalid: ") &&
                            Contains(message) && Contains("no summary written"));
    CHECK(study::resubmit(f, 1, true) == std::vector<int>{1});
    CHECK(test::read_file(f.shard_file(1)) == good1);
    CHECK(test::read_file(f.shard_file(1) + ".rejected") == text);  // kept for inspection
    CHECK(study::status(f)[1].state == study::ShardState::kDone);
    CHECK(test::read_file(f.dir + "/cases.csv") == cases_csv);
  }
}

TEST_CASE("read_shard accepts what shard_text writes and checks the footer's every field", "[study]") {
  const std::string path = study_file("footer/mc.json", monte_carlo_study(3, short_open_loop(), 5));
  study::Study st = study::load_study(path);
  st.shard_size = 2;
  std::vector<study::CaseRow> rows = {row(2, "open", -0.25, 10.0, 0.5)};
  rows[0].values = {"Central", "0.5", "-0.02", "", "", ""};
  const std::string file = write("footer/shard.csv", study::shard_text(st, 1, 2, 3, rows));
  const auto back = study::read_shard(st, 1, 2, 3, file);
  REQUIRE(back.size() == 1);
  CHECK(back[0].values == rows[0].values);
  CHECK(study::rows_csv(back) == study::rows_csv(rows));
  // Read as another shard or range, or with a row of another case or variant.
  REQUIRE_THROWS_WITH(study::read_shard(st, 0, 0, 2, file), Contains(file + ": footer shard=1; expected 0"));
  REQUIRE_THROWS_WITH(study::read_shard(st, 1, 2, 4, file), Contains(file + ": footer cases=2-2; expected 2-3"));
  rows[0].case_index = 1;
  write("footer/shard.csv", study::shard_text(st, 1, 2, 3, rows));
  REQUIRE_THROWS_WITH(study::read_shard(st, 1, 2, 3, file),
                      Contains(file + ": line 2: case 1, variant open; expected case 2, variant open"));
  rows[0].case_index = 2;
  rows[0].variant = "full";
  write("footer/shard.csv", study::shard_text(st, 1, 2, 3, rows));
  REQUIRE_THROWS_WITH(study::read_shard(st, 1, 2, 3, file),
                      Contains(file + ": line 2: case 2, variant full; expected case 2, variant open"));
  REQUIRE_THROWS_WITH(study::read_shard(st, 1, 2, 3, scratch() + "/footer/none.csv"), Contains("none.csv: cannot be read"));
}

// ---------------------------------------------------------------------------------------------
// Slurm's MaxArraySize: an array above it is refused before anything is written or queued.

TEST_CASE("MaxArraySize is read from scontrol show config, and a larger array is refused before submission",
          "[study]") {
  CHECK(study::parse_max_array_size("Configuration data as of 2026-01-01T00:00:00\nMaxArraySize            = 1001\n"
                                    "MaxJobCount             = 10000\n") == 1001);
  CHECK(study::parse_max_array_size("MaxArraySize = 5\n") == 5);
  CHECK(study::parse_max_array_size("MaxJobCount = 10000\n") == 0);
  CHECK(study::parse_max_array_size("") == 0);
  CHECK(study::parse_max_array_size("MaxArraySize = x\n") == 0);

  Json doc = monte_carlo_study(40, short_open_loop());
  doc["shard_size"] = 10;
  const std::string path = study_file("maxarray/mc.json", doc);
  const study::Study st = study::load_study(path);
  CHECK_NOTHROW(study::check_array_size(st, 40, 3, 4, ""));  // indices 0-3 fit in 4
  CHECK_NOTHROW(study::check_array_size(st, 40, 3, 0, ""));  // unknown: not checked
  REQUIRE_THROWS_WITH(study::check_array_size(st, 40, 3, 3, ""),
                      "study mc: 4 shards of 10 cases need Slurm array indices up to 3; the cluster's MaxArraySize "
                      "is 3 (indices 0-2, scontrol show config): use --shard-size 14 or more (at most 3 shards "
                      "for 40 cases), or ask for a larger MaxArraySize; nothing was submitted");
  // resubmit of a folder planned elsewhere (or by an ffr without the check): the same limit.
  REQUIRE_THROWS_WITH(study::check_array_size(st, 40, 3, 3, "/scratch/mc"),
                      Contains("the cluster's MaxArraySize is 3 (indices 0-2, scontrol show config): /scratch/mc "
                               "cannot be run on this cluster as planned: submit the study again into a new folder "
                               "with --shard-size 14 or more; nothing was submitted"));
  study::SubmitOptions o;
  o.backend = "slurm";
  o.quiet = true;
  o.max_array_size = 3;
  o.slurm.ffr_executable = "/bin/false";  // never reached
  const std::string dir = scratch() + "/maxarray/out";
  REQUIRE_THROWS_AS(study::submit(path, dir, o, false), InputError);
  CHECK_FALSE(fs::exists(dir));  // nothing written
  o.shard_size = 14;             // the fix the message names
  o.dry_run = true;
  CHECK(study::submit(path, dir, o, false).shards == 3);
}

TEST_CASE("a study's size is known without planning its cases, and case i is planned alone", "[study]") {
  const std::string path = study_file("lazy/mc.json", monte_carlo_study(10000000, kFig2));
  const study::Study st = study::load_study(path);
  CHECK(study::num_cases(st) == 10000000u);
  CHECK(study::num_shards(st, study::num_cases(st)) == 400000);
  const auto head = study::plan(st, 0, 3);
  REQUIRE(head.size() == 3);
  const auto last = study::plan(st, 9999998, 20000000);  // clamped
  REQUIRE(last.size() == 2);
  CHECK(last[1].index == 9999999);
  // The same case as in a short study of the same seed (a prefix), planned alone.
  const auto small = study::plan(study::load_study(study_file("lazy/mc3.json", monte_carlo_study(3, kFig2))));
  for (std::size_t i = 0; i < 3; ++i) CHECK(same_case(head[i], small[i]));
  CHECK(same_case(study::plan_case(st, 2), small[2]));
  const study::Study sw = study::load_study(study_file("lazy/sweep.json", sweep_study()));
  const auto all = study::plan(sw);
  REQUIRE(study::num_cases(sw) == all.size());
  for (std::size_t i = 0; i < all.size(); ++i) CHECK(same_case(study::plan_case(sw, i), all[i]));
}
