// app::InterruptRequest in-process: a signal sets the flag instead of ending the process and
// puts both signals back to their default action; an inherited ignore stays; the destructor
// restores what was there before.
#include <gtest/gtest.h>

#include <csignal>

#include "app/interrupt.h"

namespace vins::app {
namespace {

using Handler = void (*)(int);

Handler handler_of(int signal) {
  struct sigaction current {};
  sigaction(signal, nullptr, &current);
  return current.sa_handler;
}

extern "C" void test_handler(int) {}

TEST(InterruptRequest, ASignalIsRecordedAndBothSignalsGoBackToTheirDefault) {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  {
    const InterruptRequest interrupt;
    EXPECT_EQ(interrupt.signal_number(), 0);
    EXPECT_STREQ(interrupt.signal_name(), "");
    EXPECT_NE(handler_of(SIGINT), SIG_DFL);
    EXPECT_NE(handler_of(SIGTERM), SIG_DFL);
    ASSERT_EQ(std::raise(SIGTERM), 0);  // the process goes on
    EXPECT_EQ(interrupt.signal_number(), SIGTERM);
    EXPECT_STREQ(interrupt.signal_name(), "SIGTERM");
    // Any second signal, SIGINT as well, would end the process at once.
    EXPECT_EQ(handler_of(SIGINT), SIG_DFL);
    EXPECT_EQ(handler_of(SIGTERM), SIG_DFL);
  }
  const InterruptRequest next;  // a new request starts clear
  EXPECT_EQ(next.signal_number(), 0);
}

TEST(InterruptRequest, AnInheritedIgnoreStaysAndThePreviousHandlersComeBack) {
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGTERM, test_handler);
  {
    const InterruptRequest interrupt;
    EXPECT_EQ(handler_of(SIGINT), SIG_IGN);
    ASSERT_EQ(std::raise(SIGINT), 0);
    EXPECT_EQ(interrupt.signal_number(), 0);
    EXPECT_NE(handler_of(SIGTERM), test_handler);
  }
  EXPECT_EQ(handler_of(SIGINT), SIG_IGN);
  EXPECT_EQ(handler_of(SIGTERM), test_handler);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

}  // namespace
}  // namespace vins::app
