#pragma once
/// @file interrupt.hpp
/// SIGINT and SIGTERM: an interrupted command leaves its previous outputs as they were and exits
/// with 128 + the signal number (130, 143) after one line on stderr.
///
/// How: every output goes through write_file_atomic (a temporary file in the same folder, then a
/// rename), and every write_file_atomic, like every group of writes that must land together (a
/// run folder, a study's summary files), runs inside an InterruptDeferral. A signal that arrives
/// outside any deferral ends the process at once (no temporary file can exist then); one that
/// arrives inside is held until the last deferral closes (milliseconds: only writing is deferred,
/// never computing), so that either none or all of the group has been renamed into place.
/// The handler does only async-signal-safe things: atomics, write(2), _exit(2).

namespace ffr::io {

/// Installs the SIGINT and SIGTERM handlers (once, from main, before any thread starts); a signal
/// that is ignored at start (a background job of a shell script, nohup) is left ignored.
void install_interrupt_handlers();

/// Names what an interrupt leaves as it was, for the stderr line
/// "error: interrupted by SIGINT; <what> left as it was" (or, when the signal came while the new
/// outputs were being put in place, "<what> written in full ..."). Call before the work starts (copies at
/// most 1000 bytes; not thread-safe against itself, safe against the handler).
void set_interrupt_outputs(const char* what);

/// Records that a new output was put in place (a rename); from then on an interrupt's line says
/// the outputs were written in full instead of "left as it was". write_file_atomic and
/// RunFolder::commit call it; a write that finds a held signal before anything was committed
/// discards its temporary file instead, so a group is either all old or all new.
void note_outputs_committed();
bool outputs_committed();

/// A file the interrupt handler removes before it exits (a run folder's lock file); empty or
/// nullptr clears it.
void set_interrupt_cleanup(const char* path);

/// While one of these exists (in any thread), SIGINT and SIGTERM are held; the last one to close
/// acts on a held signal. Nests. Not copyable.
class InterruptDeferral {
 public:
  InterruptDeferral();
  ~InterruptDeferral();
  InterruptDeferral(const InterruptDeferral&) = delete;
  InterruptDeferral& operator=(const InterruptDeferral&) = delete;
};

/// The signal held by a deferral and not yet acted on, 0 if none (for tests).
int pending_interrupt();

}  // namespace ffr::io
