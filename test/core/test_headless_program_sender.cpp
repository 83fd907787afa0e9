// HeadlessProgramSender against a stand-in for the robot's secondary interface: one send at a time, the newest asked
// for last, nothing more once the servers it was for are gone or the sender closed.
#include <gtest/gtest.h>

#include <string>

#include "secondary_interface_stand_in.h"
#include "test_helpers.h"
#include "ur_reverse_interface/core/driver/headless_program_sender.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

/// A program whose reverse port tells which send it came from.
RobotProgramSettings programFor(uint16_t reverse_port)
{
  RobotProgramSettings program;
  program.pc_address = "127.0.0.1";
  program.reverse_port = reverse_port;
  program.trajectory_port = 50003;
  program.script_command_port = 50004;
  return program;
}

class HeadlessProgramSenderTest : public ::testing::Test
{
protected:
  std::unique_ptr<HeadlessProgramSender> makeSender(uint16_t port, std::chrono::milliseconds retry_interval = 100ms)
  {
    HeadlessProgramSenderConfig config;
    config.program_template = shippedProgramTemplate();
    config.secondary_interface_port = port;
    config.secondary_interface_timeout = 200ms;
    config.retry_interval = retry_interval;
    config.log_handler = log_.handler();
    return std::make_unique<HeadlessProgramSender>(io_thread_, config);
  }

  /// A port nobody listens on once the probe is gone.
  static uint16_t freePort()
  {
    SecondaryInterface probe;
    return probe.port();
  }

  LogCapture log_;
  IoThread io_thread_{ "test_io", {} };
};

TEST_F(HeadlessProgramSenderTest, RetriesUntilTheRobotTakesTheProgramThenSendsItNoMore)
{
  const uint16_t port = freePort();
  auto sender = makeSender(port);
  sender->send(programFor(41001), "127.0.0.1");
  ASSERT_TRUE(waitUntil([&] { return sender->counters().failed >= 2; })) << "retried";
  EXPECT_TRUE(log_.contains("headless mode: cannot send the robot program"));

  SecondaryInterface secondary(port);
  ASSERT_TRUE(waitUntil([&] { return sender->counters().sent == 1; }));
  ASSERT_TRUE(waitUntil([&] { return secondary.received().find("\nend") != std::string::npos; }));
  EXPECT_NE(secondary.received().find("41001"), std::string::npos);
  EXPECT_FALSE(waitUntil([&] { return sender->counters().sent > 1; }, 300ms)) << "sent once it arrived, not again";
  sender->close();
}

TEST_F(HeadlessProgramSenderTest, AfterForgetNothingIsRetried)
{
  const uint16_t port = freePort();
  auto sender = makeSender(port, 50ms);
  sender->send(programFor(41002), "127.0.0.1");
  ASSERT_TRUE(waitUntil([&] { return sender->counters().failed >= 1; }));
  sender->forget();
  io_thread_.runAndWait([] {});  // the forget is done
  const uint64_t failed = sender->counters().failed;

  SecondaryInterface secondary(port);  // the robot comes up: nothing may reach it now
  EXPECT_FALSE(waitUntil([&] { return !secondary.received().empty(); }, 500ms)) << secondary.received();
  EXPECT_EQ(sender->counters().sent, 0u);
  EXPECT_EQ(sender->counters().failed, failed) << "no attempt after the forget";
  sender->close();
}

TEST_F(HeadlessProgramSenderTest, TheProgramAskedForLastIsTheLastTheRobotGets)
{
  SecondaryInterface secondary;
  auto sender = makeSender(secondary.port());
  sender->send(programFor(41003), "127.0.0.1");
  sender->send(programFor(41004), "127.0.0.1");
  ASSERT_TRUE(waitUntil([&] { return secondary.received().find("41004") != std::string::npos; }));
  ASSERT_TRUE(waitUntil([&] { return sender->counters().sent >= 1; }));
  const std::string received = secondary.received();
  const std::size_t older = received.find("41003");
  // The first may have gone before the second was asked for; never after it.
  EXPECT_TRUE(older == std::string::npos || older < received.find("41004")) << received;
  EXPECT_EQ(received.find("41004"), received.rfind("41004")) << "the newest goes once";
  sender->close();
}

TEST_F(HeadlessProgramSenderTest, ASendNowIsCountedAndAClosedSenderSendsNothing)
{
  SecondaryInterface secondary;
  auto sender = makeSender(secondary.port());
  EXPECT_TRUE(sender->sendNow(programFor(41005), "127.0.0.1").ok());
  EXPECT_EQ(sender->counters().sent, 1u);
  EXPECT_FALSE(sender->sendNow(programFor(41005), "not an address").ok());
  EXPECT_EQ(sender->counters().failed, 1u);

  sender->close();
  sender->send(programFor(41006), "127.0.0.1");
  io_thread_.runAndWait([] {});
  EXPECT_FALSE(waitUntil([&] { return secondary.received().find("41006") != std::string::npos; }, 300ms));
  EXPECT_EQ(sender->counters().sent, 1u);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
