#include "app/interrupt.h"

#include <csignal>

namespace vins::app {

namespace {

// A signal handler can reach only objects of static storage duration of a lock-free type: this
// is the one such object, written by the handler and read by InterruptRequest.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signal) { g_stop_signal = signal; }

struct sigaction stop_action() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART | SA_RESETHAND;  // reads go on; a second signal ends the process
  return action;
}

}  // namespace

InterruptRequest::InterruptRequest() {
  g_stop_signal = 0;
  const struct sigaction action = stop_action();
  sigaction(SIGINT, nullptr, &previous_int_);
  if (previous_int_.sa_handler != SIG_IGN) {
    sigaction(SIGINT, &action, nullptr);
    int_installed_ = true;
  }
  sigaction(SIGTERM, &action, &previous_term_);
}

InterruptRequest::~InterruptRequest() {
  if (int_installed_) sigaction(SIGINT, &previous_int_, nullptr);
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

}  // namespace vins::app
