#include "app/interrupt.h"

#include <atomic>
#include <cstdlib>

namespace vins::app {

namespace {

// A signal handler can reach only objects of static storage duration of a lock-free atomic
// type: this is the one such object, written by the handler and read by InterruptRequest.
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal flag must be lock-free");

extern "C" void on_stop_signal(int signal);

/// Puts `signal` back to its default action if our handler has it (async-signal-safe).
void reset_if_ours(int signal) {
  struct sigaction current {};
  if (sigaction(signal, nullptr, &current) == 0 && current.sa_handler == on_stop_signal) {
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    sigemptyset(&default_action.sa_mask);
    sigaction(signal, &default_action, nullptr);
  }
}

extern "C" void on_stop_signal(int signal) {
  int none = 0;
  g_stop_signal.compare_exchange_strong(none, signal);
  reset_if_ours(SIGINT);
  reset_if_ours(SIGTERM);
}

/// Installs the handler on `signal` unless the process inherited it as ignored; `previous`
/// receives the disposition to restore.
void install(int signal, struct sigaction& previous) {
  sigaction(signal, nullptr, &previous);
  if (previous.sa_handler == SIG_IGN) return;
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaddset(&action.sa_mask, SIGINT);  // one handler at a time
  sigaddset(&action.sa_mask, SIGTERM);
  action.sa_flags = SA_RESTART;  // a read the signal interrupts goes on
  sigaction(signal, &action, nullptr);
}

}  // namespace

InterruptRequest::InterruptRequest() {
  g_stop_signal = 0;
  install(SIGINT, previous_int_);
  install(SIGTERM, previous_term_);
}

InterruptRequest::~InterruptRequest() {
  sigaction(SIGINT, &previous_int_, nullptr);
  sigaction(SIGTERM, &previous_term_, nullptr);
}

int InterruptRequest::signal_number() const { return g_stop_signal; }

const char* InterruptRequest::signal_name() const {
  switch (g_stop_signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "";
  }
}

void InterruptRequest::end_by_signal() const {
  const int signal = g_stop_signal;
  if (signal == 0) std::abort();  // no signal asked to stop: a programming error
  struct sigaction default_action {};
  default_action.sa_handler = SIG_DFL;
  sigemptyset(&default_action.sa_mask);
  sigaction(signal, &default_action, nullptr);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, signal);
  sigprocmask(SIG_UNBLOCK, &set, nullptr);
  std::raise(signal);
  std::_Exit(128 + signal);  // the default action ends the process; this is not reached
}

}  // namespace vins::app
