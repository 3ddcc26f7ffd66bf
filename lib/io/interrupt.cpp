#include "io/interrupt.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <initializer_list>

namespace ffr::io {
namespace {

// One word: the number of open deferrals in the low bits, kExiting once the process has started
// to exit. Entering a deferral and deciding to exit are both compare-and-swaps on it, so no
// write can begin after the exit was decided and the exit never happens during a write.
constexpr unsigned kExiting = 1u << 31;
std::atomic<unsigned> g_state{0};
std::atomic<int> g_pending{0};
static_assert(std::atomic<unsigned>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

char g_outputs[1024] = "the previous outputs";
std::atomic<bool> g_outputs_set{false};
std::atomic<bool> g_committed{false};
char g_cleanup[4096] = "";
std::atomic<bool> g_cleanup_set{false};

void put(const char* s) {
  std::size_t n = std::strlen(s);  // strlen is async-signal-safe (POSIX.1-2016)
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

// Exits if a signal is pending and no deferral is open; otherwise returns (the last deferral to
// close will call this again).
void exit_if_pending() {
  const int sig = g_pending.load();
  if (sig == 0) return;
  unsigned s = g_state.load();
  for (;;) {
    if (s != 0) return;  // a deferral is open, or another thread is already exiting
    if (g_state.compare_exchange_weak(s, kExiting)) break;
  }
  if (g_cleanup_set.load()) ::unlink(g_cleanup);  // unlink is async-signal-safe
  put("error: interrupted by ");
  put(sig == SIGINT ? "SIGINT" : "SIGTERM");
  put("; ");
  put(g_outputs_set.load() ? g_outputs : "the previous outputs");
  // What is on disk: nothing of the new outputs was put in place (every write checks for a
  // held signal before its rename), or all of them were (the signal came during the last step,
  // and the group was completed).
  put(g_committed.load() ? " written in full (the signal came while the new outputs were being "
                           "put in place; they are complete)\n"
                         : " left as it was\n");
  ::_exit(128 + sig);
}

extern "C" void on_interrupt(int sig) {
  int expected = 0;
  g_pending.compare_exchange_strong(expected, sig);  // the first signal names the exit code
  exit_if_pending();
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int sig : {SIGINT, SIGTERM}) {
    // A signal ignored when ffr starts (SIGINT for `ffr ... &` in a script, or under nohup)
    // stays ignored, as the shell meant.
    struct sigaction old;
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(sig, &sa, nullptr);
  }
}

void set_interrupt_outputs(const char* what) {
  g_outputs_set.store(false);
  std::size_t n = std::strlen(what);
  if (n >= sizeof g_outputs) n = sizeof g_outputs - 1;
  std::memcpy(g_outputs, what, n);
  g_outputs[n] = '\0';
  g_outputs_set.store(true);
}

void note_outputs_committed() { g_committed.store(true); }

bool outputs_committed() { return g_committed.load(); }

void set_interrupt_cleanup(const char* path) {
  g_cleanup_set.store(false);
  if (path == nullptr || *path == '\0') return;
  std::size_t n = std::strlen(path);
  if (n >= sizeof g_cleanup) return;  // too long to keep: left for the next run to take over
  std::memcpy(g_cleanup, path, n);
  g_cleanup[n] = '\0';
  g_cleanup_set.store(true);
}

InterruptDeferral::InterruptDeferral() {
  unsigned s = g_state.load();
  for (;;) {
    if (s & kExiting) {
      // Another thread decided to exit: it is writing its line and calling _exit; start no write.
      for (;;) ::pause();
    }
    if (g_state.compare_exchange_weak(s, s + 1)) return;
  }
}

InterruptDeferral::~InterruptDeferral() {
  const unsigned before = g_state.fetch_sub(1);
  exit_if_pending();
  // The outermost deferral closed and the process goes on: what it committed is complete, and
  // an interrupt from now on ends the command with nothing of the next group written.
  if (before == 1) g_committed.store(false);
}

int pending_interrupt() { return g_pending.load(); }

}  // namespace ffr::io
