// Tests of the ScriptSender line protocol and of sending the program to the secondary interface.

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "secondary_interface_stand_in.h"
#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/robot_server.h"
#include "ur_reverse_interface/core/transport/script_sender.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

RobotProgramSettings settings()
{
  RobotProgramSettings settings;
  settings.reverse_port = 50101;
  settings.trajectory_port = 50103;
  return settings;
}

std::string expectedProgram(const std::string& pc_address)
{
  RobotProgramSettings filled = settings();
  filled.pc_address = pc_address;
  std::string program;
  EXPECT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), filled, program).ok());
  return program + "\n";
}

bool send(RobotSocket& socket, const std::string& text)
{
  return socket.writeAll(reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

std::string receive(RobotSocket& socket, std::size_t size)
{
  std::string text(size, '\0');
  const ReadResult result = socket.readExact(reinterpret_cast<uint8_t*>(&text[0]), size, EVENT_TIMEOUT);
  EXPECT_EQ(result, ReadResult::OK) << toString(result);
  return text;
}

class ScriptSenderTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    start(ScriptSenderConfig{});
  }

  void start(ScriptSenderConfig config)
  {
    sender_.reset();
    config = testing_helpers::onFreeLoopbackPort(config, log_);
    sender_ = std::make_unique<ScriptSender>(config, testing_helpers::shippedProgramTemplate(), settings());
  }

  void connect(RobotSocket& socket, const std::string& host = "127.0.0.1", const std::string& local = "")
  {
    std::string error;
    ASSERT_TRUE(socket.connect(host, sender_->port(), 2s, &error, local)) << error;
  }

  LogCapture log_;
  std::unique_ptr<ScriptSender> sender_;
};

TEST_F(ScriptSenderTest, AnswersARequestWithTheWholeProgramAndAFinalNewline)
{
  RobotSocket robot;
  connect(robot);
  ASSERT_TRUE(send(robot, "request_program\n"));
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(robot, expected.size()), expected);
  uint8_t extra = 0;
  EXPECT_EQ(robot.readExact(&extra, 1, 100ms), ReadResult::TIMED_OUT) << "nothing may follow the program";
  EXPECT_TRUE(waitUntil([&] { return sender_->statistics().programs_sent == 1; }));
}

TEST_F(ScriptSenderTest, FillsInThePcAddressTheRobotUsed)
{
  ScriptSenderConfig config;
  config.bind_address = "0.0.0.0";
  start(config);
  RobotSocket robot;
  connect(robot, "127.0.0.3");
  ASSERT_TRUE(send(robot, "request_program\r\n"));
  const std::string expected = expectedProgram("127.0.0.3");
  EXPECT_EQ(receive(robot, expected.size()), expected);
}

TEST_F(ScriptSenderTest, IgnoresOtherRequests)
{
  RobotSocket robot;
  connect(robot);
  ASSERT_TRUE(send(robot, "hello\nrequest_program please\n\n"));
  ASSERT_TRUE(waitUntil([&] { return sender_->statistics().ignored_requests == 3; }));
  EXPECT_TRUE(log_.contains("ignoring request 'hello'")) << log_.all();
  ASSERT_TRUE(send(robot, "request_program\n"));
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(robot, expected.size()), expected) << "the first answer must be the program";
  EXPECT_TRUE(waitUntil([&] { return sender_->statistics().programs_sent == 1; }));
}

TEST_F(ScriptSenderTest, ReassemblesARequestSplitOverPackets)
{
  RobotSocket robot;
  connect(robot);
  for (const char* part : { "req", "uest_pro", "gram", "\n" })
  {
    ASSERT_TRUE(send(robot, part));
    std::this_thread::sleep_for(5ms);  // lets each part travel in its own segment
  }
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(robot, expected.size()), expected);
}

TEST_F(ScriptSenderTest, ServesSeveralClientsAtOnceAndRepeatedRequests)
{
  const std::string expected = expectedProgram("127.0.0.1");
  std::vector<std::unique_ptr<RobotSocket>> robots;
  for (int i = 0; i < 4; ++i)
  {
    robots.push_back(std::make_unique<RobotSocket>());
    connect(*robots.back());
  }
  for (auto& robot : robots)
  {
    ASSERT_TRUE(send(*robot, "request_program\nrequest_program\n"));
  }
  for (auto& robot : robots)
  {
    EXPECT_EQ(receive(*robot, expected.size()), expected);
    EXPECT_EQ(receive(*robot, expected.size()), expected);
  }
  EXPECT_TRUE(waitUntil([&] { return sender_->statistics().programs_sent == 8; }));
}

TEST_F(ScriptSenderTest, DisconnectsAClientWhoseRequestNeverEnds)
{
  ScriptSenderConfig config;
  config.max_request_bytes = 64;
  start(config);
  RobotSocket robot;
  connect(robot);
  ASSERT_TRUE(send(robot, std::string(200, 'x')));
  uint8_t byte = 0;
  EXPECT_EQ(robot.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED);
  EXPECT_TRUE(log_.waitFor("without a newline")) << log_.all();
  EXPECT_EQ(sender_->statistics().dropped_clients, 1u);
  EXPECT_EQ(sender_->statistics().programs_sent, 0u);

  RobotSocket next;
  connect(next);
  ASSERT_TRUE(send(next, "request_program\n"));
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(next, expected.size()), expected) << "the server keeps serving others";
}

TEST_F(ScriptSenderTest, DisconnectsAnIdleClient)
{
  ScriptSenderConfig config;
  config.request_timeout = 50ms;
  start(config);
  RobotSocket robot;
  connect(robot);
  uint8_t byte = 0;
  EXPECT_EQ(robot.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED);
  EXPECT_TRUE(log_.waitFor("sent no complete request within 50 ms")) << log_.all();
}

TEST_F(ScriptSenderTest, AClientTricklingBytesIsDisconnectedAtItsRequestDeadline)
{
  // Every byte used to re-arm the idle timer: a byte every 20 ms kept a connection for ever.
  ScriptSenderConfig config;
  config.request_timeout = 200ms;
  start(config);
  RobotSocket slow;
  connect(slow);
  const auto start_time = std::chrono::steady_clock::now();
  bool closed = false;
  while (!closed && std::chrono::steady_clock::now() - start_time < 3s)
  {
    send(slow, "r");
    uint8_t byte = 0;
    closed = slow.readExact(&byte, 1, 20ms) == ReadResult::CLOSED;
  }
  EXPECT_TRUE(closed) << "still connected after 3 s";
  // A re-armed timer never closes it (the loop gives up at 3 s); a loaded machine may take a few deadlines longer.
  EXPECT_LT(std::chrono::steady_clock::now() - start_time, 2500ms) << "well within a few deadlines";
  EXPECT_TRUE(log_.waitFor("sent no complete request within 200 ms")) << log_.all();
}

TEST_F(ScriptSenderTest, ServesOnlyTheRobotWhenRobotIpIsSet)
{
  ScriptSenderConfig config;
  config.robot_ip = "127.0.0.2";
  start(config);
  RobotSocket other;
  std::string error;
  if (other.connect("127.0.0.1", sender_->port(), 2s, &error, "127.0.0.1"))
  {
    send(other, "request_program\n");
    uint8_t byte = 0;
    EXPECT_EQ(other.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED);
  }
  EXPECT_TRUE(log_.waitFor("only robot_ip 127.0.0.2 is served")) << log_.all();

  RobotSocket robot;
  connect(robot, "127.0.0.1", "127.0.0.2");
  ASSERT_TRUE(send(robot, "request_program\n"));
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(robot, expected.size()), expected);
  EXPECT_EQ(sender_->statistics().refused_connections, 1u);
}

TEST_F(ScriptSenderTest, AtItsLimitANewClientTakesTheLongestConnectedOnesPlace)
{
  ScriptSenderConfig config;
  config.max_clients = 2;
  start(config);
  RobotSocket first;
  connect(first);
  ASSERT_TRUE(waitUntil([&] { return sender_->statistics().accepted_connections == 1; }));
  RobotSocket second;
  connect(second);
  ASSERT_TRUE(waitUntil([&] { return sender_->statistics().accepted_connections == 2; }));
  RobotSocket third;
  connect(third);
  uint8_t byte = 0;
  EXPECT_EQ(first.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED) << "the longest connected goes";
  ASSERT_TRUE(send(third, "request_program\n"));
  const std::string expected = expectedProgram("127.0.0.1");
  EXPECT_EQ(receive(third, expected.size()), expected);
  ASSERT_TRUE(send(second, "request_program\n"));
  EXPECT_EQ(receive(second, expected.size()), expected) << "the others stay";
  EXPECT_TRUE(log_.waitFor("was the longest connected of the 2 clients the limit allows")) << log_.all();
}

/// Clients that hold the script sender as an attacker or a broken tool would, while the robot fetches its program.
class ScriptSenderUnderAttack : public ScriptSenderTest
{
protected:
  /// Deadlines far longer than the robot may wait: a server that let an attacker's deadline pass before it served the
  /// robot would keep the robot out for one of them at least.
  void startWithDeadlines(std::chrono::milliseconds request_timeout, std::chrono::milliseconds write_timeout)
  {
    ScriptSenderConfig config;
    config.request_timeout = request_timeout;
    config.write_timeout = write_timeout;
    start(config);
  }

  /// The robot connects and requests its program; returns how long until it had all of it.
  std::chrono::milliseconds robotFetches()
  {
    const auto start_time = std::chrono::steady_clock::now();
    RobotSocket robot;
    connect(robot);
    EXPECT_TRUE(send(robot, "request_program\n"));
    const std::string expected = expectedProgram("127.0.0.1");
    EXPECT_EQ(receive(robot, expected.size()), expected);
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start_time);
  }
};

TEST_F(ScriptSenderUnderAttack, SixteenClientsTricklingBytesDoNotKeepTheRobotOut)
{
  startWithDeadlines(20s, 20s);
  std::vector<std::unique_ptr<RobotSocket>> attackers;
  for (int i = 0; i < 16; ++i)
  {
    attackers.push_back(std::make_unique<RobotSocket>());
    connect(*attackers.back());
    send(*attackers.back(), "r");
  }
  ASSERT_TRUE(waitUntil([&] { return sender_->statistics().accepted_connections == 16; }));
  for (auto& attacker : attackers)
  {
    send(*attacker, "e");  // a byte each, as a slow client keeps its connection busy
  }
  EXPECT_LT(robotFetches(), 5000ms) << "the robot got in at once, not after an attacker's 20 s deadline";
  // Counted when the server's write completes, which may be just after the robot has read the last byte.
  EXPECT_TRUE(waitUntil([&] { return sender_->statistics().programs_sent == 1; }));
}

TEST_F(ScriptSenderUnderAttack, SixteenClientsThatRequestAndNeverReadDoNotKeepTheRobotOut)
{
  startWithDeadlines(20s, 3s);
  std::vector<std::unique_ptr<RobotSocket>> attackers;
  for (int i = 0; i < 16; ++i)
  {
    attackers.push_back(std::make_unique<RobotSocket>());
    std::string error;
    // A small receive buffer: the program does not fit, so the write waits for a reader that never comes.
    ASSERT_TRUE(attackers.back()->connect("127.0.0.1", sender_->port(), 2s, &error, "", 1024)) << error;
    // Again and again: every answer makes the write longer.
    send(*attackers.back(), "request_program\nrequest_program\nrequest_program\nrequest_program\n");
  }
  ASSERT_TRUE(waitUntil([&] { return sender_->statistics().accepted_connections == 16; }));
  EXPECT_LT(robotFetches(), 2000ms) << "the robot got in at once, not after an attacker's 3 s write deadline";
  // Every attacker is gone at its write deadline.
  EXPECT_TRUE(waitUntil([&] { return sender_->statistics().dropped_clients >= 16; }, 30s))
      << sender_->statistics().dropped_clients << " dropped\n"
      << log_.all();
}

TEST(ScriptSenderStartup, ABrokenProgramIsAStartupError)
{
  ScriptSenderConfig config;
  config.port = 0;
  config.log_handler = [](LogLevel, const std::string&) {};
  try
  {
    ScriptSender sender(config, "x = {{NOT_A_SETTING}}\n", settings());
    FAIL() << "a program with an unknown placeholder was accepted";
  }
  catch (const std::runtime_error& error)
  {
    EXPECT_NE(std::string(error.what()).find("NOT_A_SETTING"), std::string::npos) << error.what();
  }
  RobotProgramSettings bad = settings();
  bad.servoj_gain = 5000.0;
  EXPECT_THROW(ScriptSender(config, testing_helpers::shippedProgramTemplate(), bad), std::runtime_error);
  RobotProgramSettings old_robot = settings();
  old_robot.robot_software_version = "3.12.1";
  try
  {
    ScriptSender sender(config, testing_helpers::shippedProgramTemplate(), old_robot);
    FAIL() << "a robot too old for the program was accepted";
  }
  catch (const std::runtime_error& error)
  {
    EXPECT_NE(std::string(error.what()).find("3.12.1 is too old"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("3.14.3"), std::string::npos) << error.what();
  }
}

TEST(SecondaryInterface, SendsTheFilledProgramWrappedAsAProgram)
{
  SecondaryInterface secondary_interface;
  const Status status = sendProgramToSecondaryInterface("127.0.0.1", testing_helpers::shippedProgramTemplate(),
                                                        settings(), secondary_interface.port());
  ASSERT_TRUE(status.ok()) << status.reason();
  ASSERT_TRUE(secondary_interface.closed().waitForCount(1));
  const std::string received = secondary_interface.received();
  std::string body = expectedProgram("127.0.0.1");
  body.pop_back();
  EXPECT_EQ(received, wrapAsProgram(body));
  EXPECT_EQ(received.rfind("def external_control():\n", 0), 0u);
  EXPECT_NE(received.find("  PC_ADDRESS = \"127.0.0.1\"\n"), std::string::npos);
}

TEST(SecondaryInterface, ReportsAnUnreachableRobot)
{
  uint16_t unused_port = 0;
  {
    RobotServerConfig config;
    config.bind_address = "127.0.0.1";
    config.log_handler = [](LogLevel, const std::string&) {};
    RobotServer placeholder(config, {});
    unused_port = placeholder.port();
  }
  Status status =
      sendProgramToSecondaryInterface("127.0.0.1", testing_helpers::shippedProgramTemplate(), settings(), unused_port);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("cannot connect"), std::string::npos) << status.reason();
  status = sendProgramToSecondaryInterface("not-an-ip", testing_helpers::shippedProgramTemplate(), settings());
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("not an IP address"), std::string::npos) << status.reason();
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
