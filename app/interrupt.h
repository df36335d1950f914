// Ctrl-C (SIGINT) and SIGTERM as a request to stop: a long command finishes the step at hand and
// writes its outputs for what it processed, instead of dying with them half written.
#pragma once

#include <csignal>

namespace vins::app {

/// While alive, SIGINT and SIGTERM set a flag instead of ending the process; the first of them
/// is kept and puts both back to their default action, so that any second one ends the process
/// at once. A signal the process inherited as ignored (SIGINT of a background job of a shell)
/// stays ignored. The destructor restores the previous handlers. One instance at a time.
class InterruptRequest {
 public:
  InterruptRequest();
  ~InterruptRequest();
  InterruptRequest(const InterruptRequest&) = delete;
  InterruptRequest& operator=(const InterruptRequest&) = delete;

  /// The signal that asked to stop (SIGINT or SIGTERM), 0 while none did.
  int signal_number() const;
  /// "SIGINT", "SIGTERM" (or "" while none).
  const char* signal_name() const;
  /// Ends the process by the signal that asked to stop, with its default action, as a shell
  /// expects of a program it interrupted (a loop of commands stops; the exit status is
  /// 128 + the signal's number). Flush the output streams first. Only after a signal.
  [[noreturn]] void end_by_signal() const;

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
};

}  // namespace vins::app
