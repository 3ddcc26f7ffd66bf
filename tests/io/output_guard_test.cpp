// What ffr refuses to write onto, and the one-step run folder (io/output_guard.hpp). The oracle is
// POSIX: the file types, device/inode identity and folder listings the kernel reports.
#include "io/output_guard.hpp"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/atomic_write.hpp"
#include "io/errors.hpp"

namespace fs = std::filesystem;
using namespace ffr;

namespace {

struct GuardFolder {
  std::string path;
  GuardFolder() {
    std::string t = (fs::temp_directory_path() / "ffr-guard-XXXXXX").string();
    REQUIRE(::mkdtemp(t.data()) != nullptr);
    path = t;
  }
  ~GuardFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string guard_slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> listing(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

const std::vector<std::string> kRunNames = {"timeseries.csv", "mpc_log.csv", "metrics.json"};

}  // namespace

TEST_CASE("an output onto anything but a new path or a regular file is refused", "[io][output]") {
  GuardFolder d;
  const std::string fifo = d.path + "/fifo", dir = d.path + "/dir", link = d.path + "/link",
                    file = d.path + "/file.json", sock = d.path + "/sock";
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  fs::create_directory(dir);
  io::write_file_atomic(file, "{}\n");
  fs::create_symlink(file, link);
  const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  REQUIRE(s >= 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  REQUIRE(sock.size() < sizeof addr.sun_path);
  std::strcpy(addr.sun_path, sock.c_str());
  REQUIRE(::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);

  CHECK_THROWS_WITH(io::check_output_file("-o", "", {}),
                    "-o: got an empty path; expected the name of a file to write");
  CHECK_THROWS_WITH(io::check_output_file("-o", fifo, {}),
                    "-o " + fifo + ": is a FIFO; expected a new path or a regular file to replace");
  CHECK_THROWS_WITH(io::check_output_file("-o", dir, {}),
                    "-o " + dir + ": is a folder; expected a new path or a regular file to replace");
  CHECK_THROWS_WITH(io::check_output_file("-o", sock, {}),
                    "-o " + sock + ": is a socket; expected a new path or a regular file to replace");
  CHECK_THROWS_WITH(io::check_output_file("-o", link, {}), Catch::Contains("is a symbolic link"));
  CHECK_NOTHROW(io::check_output_file("-o", file, {}));
  CHECK_NOTHROW(io::check_output_file("-o", d.path + "/new.json", {file}));
  // The last guard, in the writer itself: the FIFO and the folder are still what they were.
  CHECK_THROWS_AS(io::write_file_atomic(fifo, "x"), InputError);
  CHECK_THROWS_AS(io::write_file_atomic(dir, "x"), InputError);
  CHECK_THROWS_AS(io::write_file_atomic(link, "x"), InputError);
  CHECK_THROWS_AS(io::write_file_atomic("", "x"), InputError);
  struct stat st;
  REQUIRE(::lstat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  REQUIRE(::lstat(link.c_str(), &st) == 0);
  CHECK(S_ISLNK(st.st_mode));
  ::close(s);
}

TEST_CASE("an output that is one of the inputs, however it is spelt, is refused", "[io][output]") {
  GuardFolder d;
  const std::string grid = d.path + "/grid.json", hard = d.path + "/hard.json";
  io::write_file_atomic(grid, "{}\n");
  REQUIRE(::link(grid.c_str(), hard.c_str()) == 0);
  const std::string other_spelling = d.path + "/./sub/../grid.json";
  fs::create_directory(d.path + "/sub");
  const std::string expected = ": is the input " + grid +
                               " (the same file); expected an output that is none of the inputs, "
                               "which ffr never overwrites";
  CHECK_THROWS_WITH(io::check_output_file("-o", grid, {grid}), "-o " + grid + expected);
  CHECK_THROWS_WITH(io::check_output_file("-o", other_spelling, {grid}),
                    "-o " + other_spelling + expected);
  CHECK_THROWS_WITH(io::check_output_file("-o", hard, {"", d.path + "/missing.json", grid}),
                    "-o " + hard + expected);
  CHECK(io::same_file(grid, hard));
  CHECK_FALSE(io::same_file(grid, d.path + "/missing.json"));
}

TEST_CASE("a run folder is replaced in one step and refuses what is not a run's", "[io][output]") {
  GuardFolder d;
  const std::string run = d.path + "/runs/s4";
  {
    io::RunFolder f("-o", run, kRunNames);
    f.commit({{"timeseries.csv", "t\n1\n"}, {"mpc_log.csv", "log\n"}, {"metrics.json", "{}\n"}});
  }
  CHECK(listing(run) == std::vector<std::string>{"metrics.json", "mpc_log.csv", "timeseries.csv"});
  CHECK(listing(d.path + "/runs") == std::vector<std::string>{"s4"});  // no lock, no staging
  {
    // A run without an MPC: no stale mpc_log.csv survives, since the folder is replaced.
    io::RunFolder f("-o", run + "/", kRunNames);
    f.commit({{"timeseries.csv", "t\n2\n"}, {"metrics.json", "{\"b\": 1}\n"}});
  }
  CHECK(listing(run) == std::vector<std::string>{"metrics.json", "timeseries.csv"});
  CHECK(guard_slurp(run + "/timeseries.csv") == "t\n2\n");

  io::write_file_atomic(run + "/notes.txt", "mine\n");
  CHECK_THROWS_WITH(io::RunFolder("-o", run, kRunNames),
                    "-o " + run + ": holds \"notes.txt\", which is not a file of a run; expected a "
                    "new, empty or run folder (a run replaces the whole folder: choose another "
                    "folder or move notes.txt away)");
  fs::remove(run + "/notes.txt");
  io::write_file_atomic(d.path + "/plain", "x");
  CHECK_THROWS_WITH(io::RunFolder("-o", d.path + "/plain", kRunNames),
                    "-o " + d.path + "/plain: is a regular file; expected a new path or a run folder");
  CHECK_THROWS_WITH(io::RunFolder("-o", "", kRunNames),
                    "-o: got an empty path; expected the name of a run folder");
  io::RunFolder f("-o", run, kRunNames);
  CHECK_THROWS_WITH(f.check_inputs({run + "/timeseries.csv"}),
                    Catch::StartsWith("-o " + run + ": holds the input " + run + "/timeseries.csv"));
  CHECK_NOTHROW(f.check_inputs({d.path + "/plain", ""}));
}

TEST_CASE("a second run into a folder that is being written fails at once", "[io][output]") {
  GuardFolder d;
  const std::string run = d.path + "/s4";
  io::RunFolder first("-o", run, kRunNames);
  // flock locks belong to an open file description, so a second RunFolder in this process
  // conflicts exactly as another process would.
  CHECK_THROWS_WITH(io::RunFolder("-o", run, kRunNames),
                    "-o " + run + ": another ffr run is writing this folder (its lock " + d.path +
                        "/.s4.lock is held); expected one run per folder at a time: wait for it "
                        "to finish or choose another folder");
  first.commit({{"metrics.json", "{}\n"}});
}

TEST_CASE("what killed writers left is removed by the next write of the same output",
          "[io][output]") {
  GuardFolder d;
  const std::string run = d.path + "/s4";
  // As a run killed in its commit and an older ffr killed in a write would leave them.
  fs::create_directories(d.path + "/.s4.run.AbC123");
  io::write_file_atomic(d.path + "/.s4.run.AbC123/timeseries.csv", std::string(100000, 'x'));
  fs::create_directories(d.path + "/.s4.old.XyZ789");
  io::write_file_atomic(d.path + "/.s4.lock", "");
  fs::create_directories(run);
  io::write_file_atomic(run + "/.timeseries.csv.tmp.Q1w2E3", "half");
  io::write_file_atomic(d.path + "/.model.json.tmp.R4t5Y6", "half a model");
  io::write_file_atomic(d.path + "/.other.json.tmp.R4t5Y6", "someone else's");
  {
    io::RunFolder f("-o", run, kRunNames);
    f.commit({{"metrics.json", "{}\n"}});
  }
  io::write_file_atomic(d.path + "/model.json", "{}\n");
  CHECK(listing(d.path) ==
        std::vector<std::string>{".other.json.tmp.R4t5Y6", "model.json", "s4"});
  CHECK(listing(run) == std::vector<std::string>{"metrics.json"});
}
