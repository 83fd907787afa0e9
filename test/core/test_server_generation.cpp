// One generation of a robot's servers (core::ServerGeneration) alone: what it binds, what it serves, the events its
// servers tell and on which thread, and a start that fails.

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/driver/server_generation.h"

using namespace ur_reverse_interface::core;
using namespace ur_reverse_interface::core::testing_helpers;

namespace
{
/// Records each event with the thread it came on.
class RecordedEvents : public ServerGenerationEvents
{
public:
  void onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id) override
  {
    generation.loop().setRobotConnected(connected, connection_id);  // the owner's part
    record(std::string(connected ? "connected " : "disconnected ") + std::to_string(connection_id));
  }
  void onTrajectoryResult(ServerGeneration&, TrajectoryResult result) override
  {
    record(std::string("trajectory ") + toString(result));
  }
  void onTrajectorySocketClosed(ServerGeneration&) override
  {
    record("trajectory socket closed");
  }
  void onToolContactResult(ServerGeneration&, ToolContactResult result) override
  {
    record(std::string("tool contact ") + toString(result));
  }
  void onScriptCommandSocketClosed(ServerGeneration&) override
  {
    record("script command socket closed");
  }
  void onFrameSent(const ReverseFrame&) override
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_sent_;
  }
  std::size_t framesSent()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_sent_;
  }
  EventRecorder<std::string> events;

private:
  void record(const std::string& event)
  {
    events.record(event + " on " + nameOfThisThread());
  }
  std::mutex mutex_;
  std::size_t frames_sent_ = 0;
};

ServerGenerationSettings onLoopback(LogCapture& log)
{
  ServerGenerationSettings settings;
  settings.settings = DriverSettings::onLoopback(E_SERIES_STEP_TIME);
  settings.step_time = E_SERIES_STEP_TIME;
  settings.bind_address = "127.0.0.1";
  settings.program_template = shippedProgramTemplate();
  settings.io_thread = std::make_shared<IoThread>("ur_test_io", log.handler());
  settings.log_handler = log.handler();
  return settings;
}

void sendInt(RobotSocket& robot, int32_t value)
{
  const std::vector<uint8_t> bytes = bigEndian({ value });
  ASSERT_TRUE(robot.writeAll(bytes.data(), bytes.size()));
}
}  // namespace

TEST(ServerGeneration, BindsFourServersOnFreePortsAndFillsThemIntoTheProgram)
{
  LogCapture log;
  RecordedEvents events;
  ServerGeneration generation(onLoopback(log), events);
  generation.start();
  const ServerPorts ports = generation.ports();
  EXPECT_NE(ports.reverse, 0);
  EXPECT_NE(ports.trajectory, 0);
  EXPECT_NE(ports.script_command, 0);
  EXPECT_NE(ports.script_sender, 0);
  EXPECT_EQ(generation.program().reverse_port, ports.reverse);
  EXPECT_EQ(generation.program().trajectory_port, ports.trajectory);
  EXPECT_EQ(generation.program().script_command_port, ports.script_command);
  EXPECT_EQ(generation.program().step_time, E_SERIES_STEP_TIME);

  RobotSocket client;
  ASSERT_TRUE(client.connect("127.0.0.1", ports.script_sender, EVENT_TIMEOUT));
  const std::string request = "request_program\n";
  ASSERT_TRUE(client.writeAll(reinterpret_cast<const uint8_t*>(request.data()), request.size()));
  const std::string filled = "REVERSE_PORT = " + std::to_string(ports.reverse) + "\n";
  std::string program;
  uint8_t buffer[4096];
  std::size_t received = 0;
  while (program.find(filled) == std::string::npos && program.size() < 1000000 &&
         client.readSome(buffer, sizeof buffer, received, EVENT_TIMEOUT) == ReadResult::OK)
  {
    program.append(reinterpret_cast<const char*>(buffer), received);
  }
  EXPECT_NE(program.find(filled), std::string::npos) << "the program names the bound port";
  EXPECT_EQ(program.find("{{REVERSE_PORT}}"), std::string::npos);
}

TEST(ServerGeneration, ItsServersTellTheirEventsOnTheIoThread)
{
  LogCapture log;
  RecordedEvents events;
  ServerGeneration generation(onLoopback(log), events);
  generation.start();
  const ServerPorts ports = generation.ports();

  RobotSocket reverse;
  ASSERT_TRUE(reverse.connect("127.0.0.1", ports.reverse, EVENT_TIMEOUT));
  ASSERT_TRUE(events.events.waitForCount(1));
  EXPECT_TRUE(waitUntil([&] { return generation.robotConnected(); }));
  ASSERT_TRUE(waitUntil([&] { return events.framesSent() > 0; })) << "the loop streams to the program";

  RobotSocket trajectory;
  ASSERT_TRUE(trajectory.connect("127.0.0.1", ports.trajectory, EVENT_TIMEOUT));
  ASSERT_TRUE(waitUntil([&] { return generation.trajectoryInterface().isRobotConnected(); }));
  ASSERT_NO_FATAL_FAILURE(sendInt(trajectory, 2));
  ASSERT_TRUE(events.events.waitForCount(2));
  trajectory.close();
  ASSERT_TRUE(events.events.waitForCount(3));

  RobotSocket commands;
  ASSERT_TRUE(commands.connect("127.0.0.1", ports.script_command, EVENT_TIMEOUT));
  ASSERT_TRUE(waitUntil([&] { return generation.scriptCommands().isRobotConnected(); }));
  ASSERT_NO_FATAL_FAILURE(sendInt(commands, 1));
  ASSERT_TRUE(events.events.waitForCount(4));
  commands.close();
  ASSERT_TRUE(events.events.waitForCount(5));
  reverse.close();
  ASSERT_TRUE(events.events.waitForCount(6));

  const std::vector<std::string> told = events.events.events();
  const std::string id = std::to_string(generation.reverseInterface().statistics().server.accepted_connections.value());
  EXPECT_EQ(told, (std::vector<std::string>{
                      "connected " + id + " on ur_test_io", "trajectory FAILURE on ur_test_io",
                      "trajectory socket closed on ur_test_io", "tool contact CANCELED on ur_test_io",
                      "script command socket closed on ur_test_io", "disconnected " + id + " on ur_test_io" }));
}

TEST(ServerGeneration, AStartThatFailsSaysWhyAndItsDestructorFreesWhatHadStarted)
{
  LogCapture log;
  RecordedEvents events;
  RecordedEvents other_events;
  ServerGeneration occupant(onLoopback(log), other_events);
  occupant.start();
  ServerGenerationSettings settings = onLoopback(log);
  settings.settings.trajectory_port = occupant.ports().trajectory;  // taken
  uint16_t reverse_port = 0;
  {
    ServerGeneration generation(settings, events);
    try
    {
      generation.start();
      FAIL() << "a port in use must fail the start";
    }
    catch (const std::exception& error)
    {
      EXPECT_NE(std::string(error.what()).find(std::to_string(occupant.ports().trajectory)), std::string::npos)
          << error.what();
    }
    reverse_port = generation.reverseInterface().port();
    EXPECT_NE(reverse_port, 0) << "the reverse server had started";
  }
  ServerGenerationSettings again = onLoopback(log);
  again.settings.reverse_port = reverse_port;
  ServerGeneration reuse(again, events);
  EXPECT_NO_THROW(reuse.start()) << "the failed generation's reverse port is free once it is gone: " << log.all();
}
