// ffr plot RUN [RUN...] -o FILE: one run folder of ffr simulate, or several compared, as a figure
// in the main job's style (docs/plot.md). ffr checks the arguments, then runs
// results/plot/figures.py with python3 (matplotlib draws; ffr itself links no plotting library).
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "io/errors.hpp"
#include "io/output_guard.hpp"
#include "validators.hpp"

namespace ffr::tools {
namespace {

namespace fs = std::filesystem;

struct PlotOptions {
  std::vector<std::string> runs;
  std::string output;
  std::vector<std::string> labels;
  std::string regions;
  std::string width;
  std::string tmax;
};

// The files of a run folder that ffr plot reads (mpc_log.csv only when present).
const char* const kRunFiles[] = {"timeseries.csv", "metrics.json", "mpc_log.csv"};

bool is_executable(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(path.c_str(), X_OK) == 0;
}

// The interpreter: FFR_PYTHON if set, else Debian's /usr/bin/python3 (the one python3-matplotlib
// installs into, as results/Makefile uses), else python3 on PATH.
std::string find_python() {
  std::string name = "python3";
  if (const char* env = std::getenv("FFR_PYTHON"); env && *env) {
    name = env;
  } else if (is_executable("/usr/bin/python3")) {
    return "/usr/bin/python3";
  }
  if (name.find('/') != std::string::npos) {
    if (is_executable(name)) return name;
    throw RuntimeError("plot: FFR_PYTHON=" + name + " is not an executable file; expected a "
                       "python3 with matplotlib and numpy (Debian: python3-matplotlib)");
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string dir = dirs.substr(start, end - start);
    const std::string candidate = (dir.empty() ? std::string(".") : dir) + "/" + name;
    if (is_executable(candidate)) return candidate;
    start = end + 1;
  }
  throw RuntimeError("plot: " + name + " not found on PATH; ffr plot needs python3 with "
                     "matplotlib and numpy (Debian: python3-matplotlib python3-numpy, "
                     "scripts/setup.sh), or FFR_PYTHON naming one");
}

// figures.py: beside an installed ffr (PREFIX/bin/ffr -> PREFIX/share/ffr/plot), else in the
// source tree ffr was built from.
std::string find_script() {
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path().parent_path() / "share/ffr/plot/figures.py");
  candidates.push_back(fs::path(FFR_SOURCE_DIR) / "results/plot/figures.py");
  for (const auto& c : candidates)
    if (fs::is_regular_file(c, ec)) return c.string();
  std::string tried;
  for (const auto& c : candidates) tried += (tried.empty() ? "" : ", ") + c.string();
  throw RuntimeError("plot: the plotting script figures.py is in none of " + tried +
                     "; expected ffr's results/plot/ next to the binary or its source tree");
}

void check_runs(const PlotOptions& o, std::vector<std::string>& inputs) {
  for (const auto& run : o.runs) {
    std::error_code ec;
    if (!fs::is_directory(run, ec))
      throw InputError("plot: " + run + ": " +
                       (fs::exists(run, ec) ? "is not a folder" : "no such folder") +
                       "; expected a run folder of ffr simulate (timeseries.csv, metrics.json)");
    for (const char* f : {"timeseries.csv", "metrics.json"})
      if (!fs::is_regular_file(fs::path(run) / f, ec))
        throw InputError("plot: " + run + ": holds no " + f +
                         "; expected a run folder of ffr simulate (timeseries.csv, metrics.json)");
    for (const char* f : kRunFiles) inputs.push_back((fs::path(run) / f).string());
  }
}

void check_output(const PlotOptions& o, const std::vector<std::string>& inputs) {
  std::string ext = fs::path(o.output).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".pdf" && ext != ".png" && ext != ".svg")
    throw InputError("-o " + o.output + ": got the extension \"" + ext +
                     "\"; expected .pdf, .png or .svg (the format follows the extension)");
  io::check_output_file("-o", o.output, inputs);
  // A figure inside a run folder (at any depth) would make the folder one that ffr simulate
  // refuses to replace.
  const fs::path out = fs::absolute(o.output).lexically_normal();
  for (fs::path dir = out.parent_path(); !dir.empty(); dir = dir.parent_path()) {
    for (const auto& run : o.runs)
      if (io::same_file(dir.string(), run))
        throw InputError("-o " + o.output + ": is inside the run folder " + run +
                         "; expected a path outside every run folder (a run folder holds only "
                         "the files of its run)");
    if (dir == dir.root_path()) break;
  }
}

void run(const PlotOptions& o) {
  if (!o.labels.empty() && o.labels.size() != o.runs.size())
    throw InputError("--label: got " + std::to_string(o.labels.size()) + " labels for " +
                     std::to_string(o.runs.size()) + " runs; expected one per run, in order");
  std::vector<std::string> inputs;
  check_runs(o, inputs);
  check_output(o, inputs);
  const std::string python = find_python();
  const std::string script = find_script();

  std::vector<std::string> args = {python, script, "runs"};
  args.insert(args.end(), o.runs.begin(), o.runs.end());
  args.insert(args.end(), {"-o", o.output});
  for (const auto& l : o.labels) args.insert(args.end(), {"--label", l});
  if (!o.regions.empty()) args.insert(args.end(), {"--regions", o.regions});
  if (!o.tmax.empty()) args.insert(args.end(), {"--tmax", o.tmax});
  if (!o.width.empty()) args.insert(args.end(), {"--width", o.width});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // Replace this process: python's exit code, its signals and its one-line errors are ffr's.
  ::execv(python.c_str(), argv.data());
  throw RuntimeError("plot: cannot run " + python + ": " + std::strerror(errno));
}

}  // namespace

void register_plot(CLI::App& app) {
  auto opts = std::make_shared<PlotOptions>();
  CLI::App* sub = app.add_subcommand(
      "plot",
      "Plot one run folder of ffr simulate (frequencies, UFLS, MPC instants, load events, IBR "
      "injection), or compare several (one panel per region, one colour per run), in the style "
      "of the main job's figures (docs/plot.md). Needs python3 with matplotlib and numpy.");
  sub->add_option("RUN", opts->runs, "run folders of ffr simulate")->required();
  sub->add_option("-o,--output", opts->output, "figure to write: .pdf, .png (300 dpi) or .svg")
      ->required();
  sub->add_option("--label", opts->labels, "a legend label per run, in order (default: the "
                                           "folder names); repeat the option");
  sub->add_option("--regions", opts->regions, "comma-separated regions to draw (default: all)");
  sub->add_option("--tmax", opts->tmax, "end of the time axis, s (default: the run's end)")
      ->check(positive_finite());
  sub->add_option("--width", opts->width,
                  "column (3.5 in) or page (7.16 in); default column for one run, page for several")
      ->check(CLI::IsMember({"column", "page"}));
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
