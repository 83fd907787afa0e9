// The I/O thread one robot's servers share: work run and waited for, names, failures, and servers that share it.

#include <atomic>
#include <boost/asio.hpp>
#include <memory>
#include <stdexcept>
#include <string>

#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/robot_server.h"
#include "ur_reverse_interface/core/transport/rtde_client.h"
#include "ur_reverse_interface/core/transport/script_sender.h"

using namespace ur_reverse_interface::core;
using namespace ur_reverse_interface::core::testing_helpers;

namespace
{
RobotServerConfig serverOn(const std::shared_ptr<IoThread>& io_thread, const std::string& name, LogCapture& log)
{
  RobotServerConfig config;
  config.name = name;
  config.bind_address = "127.0.0.1";
  config.log_handler = log.handler();
  config.io_thread = io_thread;
  return config;
}
}  // namespace

TEST(IoThread, RunsWorkOnItsOwnNamedThreadAndReturnsOnceItRan)
{
  IoThread io_thread("ur_test_io");
  std::string name;
  bool on_it = false;
  io_thread.runAndWait([&] {
    name = nameOfThisThread();
    on_it = io_thread.inThisThread();
  });
  EXPECT_EQ(name, "ur_test_io");
  EXPECT_TRUE(on_it);
  EXPECT_FALSE(io_thread.inThisThread());
}

TEST(IoThread, NamesAreCutToWhatLinuxKeeps)
{
  IoThread io_thread("ur_a_name_longer_than_fifteen");
  std::string name;
  io_thread.runAndWait([&] { name = nameOfThisThread(); });
  EXPECT_EQ(name, "ur_a_name_longe");
}

TEST(IoThread, WorkAskedForOnTheThreadItselfRunsAtOnce)
{
  IoThread io_thread("ur_test_io");
  int order = 0;
  int inner_ran_at = 0;
  io_thread.runAndWait([&] {
    io_thread.runAndWait([&] { inner_ran_at = ++order; });
    ++order;
  });
  EXPECT_EQ(inner_ran_at, 1);
  EXPECT_EQ(order, 2);
}

TEST(IoThread, WhatTheWorkThrowsIsThrownToTheCaller)
{
  IoThread io_thread("ur_test_io");
  EXPECT_THROW(io_thread.runAndWait([] { throw std::runtime_error("refused"); }), std::runtime_error);
  bool ran = false;
  io_thread.runAndWait([&] { ran = true; });
  EXPECT_TRUE(ran);
}

TEST(IoThread, AHandlerThatThrowsIsLoggedAndTheThreadGoesOn)
{
  LogCapture log;
  IoThread io_thread("ur_test_io", log.handler());
  boost::asio::post(io_thread.context(), [] { throw std::runtime_error("a broken handler"); });
  ASSERT_TRUE(log.waitFor("a broken handler")) << log.all();
  EXPECT_TRUE(log.contains("ERROR internal error: a handler on the I/O thread threw")) << log.all();
  bool ran = false;
  io_thread.runAndWait([&] { ran = true; });
  EXPECT_TRUE(ran);
}

TEST(IoThread, OnceStoppedWorkRunsOnTheCaller)
{
  IoThread io_thread("ur_test_io");
  io_thread.stop();
  io_thread.stop();  // idempotent
  std::string name;
  io_thread.runAndWait([&] { name = nameOfThisThread(); });
  EXPECT_EQ(name, nameOfThisThread());
}

TEST(IoThread, TwoServersOnOneThreadServeTheirRobotsAndOneGoesWithoutTheOther)
{
  LogCapture log;
  auto io_thread = std::make_shared<IoThread>("ur_test_io", log.handler());
  EventRecorder<std::string> received;
  auto callbacks_for = [&](const std::string& which) {
    RobotServer::Callbacks callbacks;
    callbacks.on_data = [&received, which](const ConnectionInfo&, const uint8_t* data, std::size_t size) {
      received.record(which + ":" + std::string(reinterpret_cast<const char*>(data), size) + ":" + nameOfThisThread());
    };
    return callbacks;
  };
  auto first = std::make_unique<RobotServer>(serverOn(io_thread, "first", log), callbacks_for("first"));
  RobotServer second(serverOn(io_thread, "second", log), callbacks_for("second"));
  RobotSocket to_first;
  RobotSocket to_second;
  ASSERT_TRUE(to_first.connect("127.0.0.1", first->port(), EVENT_TIMEOUT));
  ASSERT_TRUE(to_second.connect("127.0.0.1", second.port(), EVENT_TIMEOUT));
  ASSERT_TRUE(waitUntil([&] { return first->isConnected() && second.isConnected(); }));
  const uint8_t a[] = { 'a' };
  const uint8_t b[] = { 'b' };
  ASSERT_TRUE(to_first.writeAll(a, 1));
  ASSERT_TRUE(received.waitForCount(1));
  ASSERT_TRUE(to_second.writeAll(b, 1));
  ASSERT_TRUE(received.waitForCount(2));
  EXPECT_EQ(received.events()[0], "first:a:ur_test_io");
  EXPECT_EQ(received.events()[1], "second:b:ur_test_io");

  // The first goes: its port is free when its destructor returned, and the second serves on.
  const uint16_t first_port = first->port();
  first.reset();
  RobotServerConfig again = serverOn(io_thread, "again", log);
  again.port = first_port;
  EXPECT_NO_THROW(RobotServer(again, RobotServer::Callbacks{})) << log.all();
  ASSERT_TRUE(to_second.writeAll(b, 1));
  ASSERT_TRUE(received.waitForCount(3));
  EXPECT_EQ(received.events()[2], "second:b:ur_test_io");
  EXPECT_TRUE(second.isConnected());
}

TEST(IoThread, AServerDestroyedInACallbackOfAnotherOnTheSameThreadClosesAtOnce)
{
  LogCapture log;
  auto io_thread = std::make_shared<IoThread>("ur_test_io", log.handler());
  std::unique_ptr<RobotServer> victim =
      std::make_unique<RobotServer>(serverOn(io_thread, "victim", log), RobotServer::Callbacks{});
  const uint16_t victim_port = victim->port();
  std::atomic<bool> destroyed{ false };
  RobotServer::Callbacks callbacks;
  callbacks.on_connect = [&](const ConnectionInfo&) {
    victim.reset();  // on the I/O thread: it must not wait for itself
    destroyed = true;
  };
  RobotServer killer(serverOn(io_thread, "killer", log), callbacks);
  RobotSocket robot;
  ASSERT_TRUE(robot.connect("127.0.0.1", killer.port(), EVENT_TIMEOUT));
  ASSERT_TRUE(waitUntil([&] { return destroyed.load(); })) << "the I/O thread waited for itself";
  RobotServerConfig again = serverOn(io_thread, "again", log);
  again.port = victim_port;
  EXPECT_NO_THROW(RobotServer(again, RobotServer::Callbacks{})) << log.all();
}

TEST(IoThread, WhatRunsOnTheThreadHoldsNoReferenceToIt)
{
  // The last reference to an IoThread must never go on that thread (it would be stopped on itself, which terminates):
  // a server, the script sender and the RTDE client hold theirs outside what their handlers keep alive.
  LogCapture log;
  auto io_thread = std::make_shared<IoThread>("ur_test_io", log.handler());
  RobotServer server(serverOn(io_thread, "server", log), RobotServer::Callbacks{});
  EXPECT_EQ(io_thread.use_count(), 2);
  ScriptSenderConfig sender_config;
  sender_config.port = 0;
  sender_config.bind_address = "127.0.0.1";
  sender_config.log_handler = log.handler();
  sender_config.io_thread = io_thread;
  ScriptSender sender(std::move(sender_config), shippedProgramTemplate(),
                      ur_reverse_interface::loopback::programOnLoopback(50001, 50003, 50004, E_SERIES_STEP_TIME));
  EXPECT_EQ(io_thread.use_count(), 3);
  RtdeClientConfig rtde_config;
  rtde_config.robot_ip = "127.0.0.1";
  rtde_config.port = 1;  // nobody there: it keeps trying
  rtde_config.log_handler = log.handler();
  rtde_config.io_thread = io_thread;
  RtdeClient client(std::move(rtde_config), RtdeClient::Callbacks{});
  EXPECT_EQ(io_thread.use_count(), 4);
}

TEST(IoTimer, CallsOnTheThreadWhenDueAndArmingAgainReplacesTheTime)
{
  IoThread io_thread("ur_test_io");
  EventRecorder<std::string> calls;
  IoTimer timer(io_thread, [&] { calls.record("due on " + nameOfThisThread()); });
  const auto now = IoTimer::Clock::now();
  io_thread.runAndWait([&] {
    timer.armAt(now + std::chrono::hours(1));
    timer.armAt(now);  // replaces the hour
  });
  ASSERT_TRUE(calls.waitForCount(1));
  EXPECT_EQ(calls.events()[0], "due on ur_test_io");
  io_thread.runAndWait([&] { EXPECT_EQ(timer.expiry(), now); });

  io_thread.runAndWait([&] {
    timer.armAt(now);
    timer.cancel();
  });
  bool idle = false;
  // Work posted after the cancel runs after what the timer would have done; nothing more was called.
  io_thread.runAndWait([&] { idle = true; });
  io_thread.runAndWait([] {});
  EXPECT_TRUE(idle);
  EXPECT_EQ(calls.events().size(), 1u);
  io_thread.stop();
}
