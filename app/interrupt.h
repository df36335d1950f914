// Ctrl-C (SIGINT) and SIGTERM as a request to stop: a long command finishes the step at hand and
// writes its outputs for what it processed, instead of dying with them half written.
#pragma once

#include <signal.h>

namespace vins::app {

/// While alive, SIGINT and SIGTERM set a flag instead of ending the process. Each handler is
/// reset by its first signal, so a second one ends the process at once. A SIGINT that the
/// process inherited as ignored (a background job of a shell) stays ignored. The destructor
/// restores the previous handlers. One instance at a time.
class InterruptRequest {
 public:
  InterruptRequest();
  ~InterruptRequest();
  InterruptRequest(const InterruptRequest&) = delete;
  InterruptRequest& operator=(const InterruptRequest&) = delete;

  /// The signal that asked to stop (SIGINT or SIGTERM), 0 while none did.
  int signal_number() const;
  /// The conventional exit code of a process that a signal stopped: 128 + its number.
  int exit_code() const { return 128 + signal_number(); }
  /// "SIGINT", "SIGTERM" (or "" while none).
  const char* signal_name() const;

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
  bool int_installed_ = false;
};

}  // namespace vins::app
