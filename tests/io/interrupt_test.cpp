// SIGINT/SIGTERM handling (io/interrupt.hpp): each case forks a child that installs the handlers
// and signals itself, so that the exit the handler makes is observed by the parent (waitpid)
// rather than ending the test runner. The oracle is POSIX: the child's exit status and the files
// it leaves in a fresh folder.
#include "io/interrupt.hpp"

#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <vector>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/atomic_write.hpp"
#include "io/output_guard.hpp"

namespace fs = std::filesystem;
using namespace ffr;

namespace {

// A fresh folder, removed at the end of the case.
struct Folder {
  std::string path;
  Folder() {
    std::string t = (fs::temp_directory_path() / "ffr-interrupt-XXXXXX").string();
    REQUIRE(::mkdtemp(t.data()) != nullptr);
    path = t;
  }
  ~Folder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `body` in a child process with the handlers installed; returns its exit code (or
// 1000 + the signal that killed it). The child's stderr goes to `err`.
template <class F>
int in_child(const std::string& err, F body) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::FILE* f = std::freopen(err.c_str(), "w", stderr);
    if (f == nullptr) ::_exit(90);
    io::install_interrupt_handlers();
    body();
    ::_exit(0);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 1000 + WTERMSIG(status);
}

}  // namespace

TEST_CASE("a signal outside any write ends the process at once with 128 + signal", "[io][interrupt]") {
  Folder d;
  const std::string err = d.path + "/err", target = d.path + "/out.json";
  io::write_file_atomic(target, "previous\n");
  const int sig = GENERATE(SIGINT, SIGTERM);
  CAPTURE(sig);
  const int code = in_child(err, [&] {
    io::set_interrupt_outputs(target.c_str());
    ::raise(sig);
    io::write_file_atomic(target, "new\n");  // never reached
  });
  CHECK(code == 128 + sig);
  CHECK(slurp(target) == "previous\n");
  CHECK(slurp(err) == std::string("error: interrupted by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                          "; " + target + " left as it was\n");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d.path)) files += e.is_regular_file();
  CHECK(files == 2);  // out.json and err: no temporary file
}

TEST_CASE("a signal inside a group of writes is held until the whole group is in place",
          "[io][interrupt]") {
  Folder d;
  const std::string err = d.path + "/err", a = d.path + "/a.csv", b = d.path + "/b.json";
  io::write_file_atomic(a, "old a\n");
  io::write_file_atomic(b, "old b\n");
  const int code = in_child(err, [&] {
    io::set_interrupt_outputs(d.path.c_str());
    const io::InterruptDeferral hold;
    io::write_file_atomic(a, "new a\n");
    ::raise(SIGTERM);  // held: the handler returns
    if (io::pending_interrupt() != SIGTERM) ::_exit(91);
    {
      const io::InterruptDeferral nested;  // a nested deferral closing does not act on it
    }
    io::write_file_atomic(b, "new b\n");  // still written: the group completes
  });                                      // the outer deferral closes here: exit 143
  CHECK(code == 143);
  CHECK(slurp(a) == "new a\n");
  CHECK(slurp(b) == "new b\n");
  // The message says what is on disk (issue: it said "left as it was" with every file new).
  CHECK(slurp(err) == "error: interrupted by SIGTERM; " + d.path +
                          " written in full (the signal came while the new outputs were being put "
                          "in place; they are complete)\n");
}

TEST_CASE("a signal held before any file of a group is in place leaves the whole group as it was",
          "[io][interrupt]") {
  Folder d;
  const std::string err = d.path + "/err", a = d.path + "/a.csv", b = d.path + "/b.json";
  io::write_file_atomic(a, "old a\n");
  io::write_file_atomic(b, "old b\n");
  const int code = in_child(err, [&] {
    io::set_interrupt_outputs(d.path.c_str());
    const io::InterruptDeferral hold;
    ::raise(SIGINT);  // held: nothing of the group is written yet
    io::write_file_atomic(a, "new a\n");  // discarded: a signal is held and nothing is in place
    io::write_file_atomic(b, "new b\n");
  });
  CHECK(code == 130);
  CHECK(slurp(a) == "old a\n");
  CHECK(slurp(b) == "old b\n");
  CHECK(slurp(err) == "error: interrupted by SIGINT; " + d.path + " left as it was\n");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d.path)) files += e.is_regular_file();
  CHECK(files == 3);  // a, b and err: the discarded temporary files are gone
}

TEST_CASE("a run folder interrupted while it is written stays the previous run, without leftovers",
          "[io][interrupt]") {
  Folder d;
  const std::string err = d.path + "/err", run = d.path + "/run";
  {
    io::RunFolder f("-o", run, {"x.csv", "y.json"});
    f.commit({{"x.csv", "old x\n"}, {"y.json", "old y\n"}});
  }
  const int code = in_child(err, [&] {
    io::set_interrupt_outputs(run.c_str());
    io::RunFolder f("-o", run, {"x.csv", "y.json"});
    const io::InterruptDeferral hold;
    ::raise(SIGTERM);  // held, as if it came while the files were written
    f.commit({{"x.csv", "new x\n"}, {"y.json", "new y\n"}});
  });
  CHECK(code == 143);
  CHECK(slurp(run + "/x.csv") == "old x\n");
  CHECK(slurp(run + "/y.json") == "old y\n");
  CHECK(slurp(err) == "error: interrupted by SIGTERM; " + run + " left as it was\n");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(d.path)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"err", "run"});  // no staging folder, no lock file
}

TEST_CASE("a signal ignored at start stays ignored", "[io][interrupt]") {
  Folder d;
  const std::string err = d.path + "/err", target = d.path + "/out.json";
  const int code = in_child(err, [&] {
    ::signal(SIGINT, SIG_IGN);
    io::install_interrupt_handlers();  // again, now that SIGINT is ignored
    ::raise(SIGINT);
    io::write_file_atomic(target, "written\n");
  });
  CHECK(code == 0);
  CHECK(slurp(target) == "written\n");
  CHECK(slurp(err).empty());
}
