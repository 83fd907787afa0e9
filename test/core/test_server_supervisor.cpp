// One driver's servers over its life (core::ServerSupervisor) alone: started for the settings, kept for a streaming
// change, replaced for any other, retried while a port is in use, stopped, and what it tells its owner meanwhile.

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/driver/server_supervisor.h"

using namespace ur_reverse_interface::core;
using namespace ur_reverse_interface::core::testing_helpers;

namespace
{
/// The generation's events, as the Driver answers the part the loop needs; nothing else.
class QuietServerEvents : public ServerGenerationEvents
{
public:
  void onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id) override
  {
    generation.loop().setRobotConnected(connected, connection_id);
  }
  void onTrajectoryResult(ServerGeneration&, TrajectoryResult) override
  {
  }
  void onTrajectorySocketClosed(ServerGeneration&) override
  {
  }
  void onToolContactResult(ServerGeneration&, ToolContactResult) override
  {
  }
  void onScriptCommandSocketClosed(ServerGeneration&) override
  {
  }
  void onFrameSent(const ReverseFrame&) override
  {
  }
};

/// Records what the supervisor tells, in order.
class RecordedSupervisorEvents : public ServerSupervisorEvents
{
public:
  const char* safetyStopReason() const override
  {
    return nullptr;
  }
  void onServersStarted(ServerGeneration& servers, const DriverSettings&) override
  {
    record("started on " + std::to_string(servers.ports().reverse));
  }
  void onServersRetired() override
  {
    record("retired");
  }
  void onServersClosed(const std::vector<uint64_t>& lost, bool stopped) override
  {
    record(std::string(stopped ? "closed (stopped)" : "closed (replaced)") + ", " + std::to_string(lost.size()) +
           " lost");
  }
  void onFailedStartClosed() override
  {
    record("failed start closed");
  }
  std::vector<std::string> events()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return events_;
  }

private:
  void record(const std::string& event)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back(event);
  }
  std::mutex mutex_;
  std::vector<std::string> events_;
};

class ServerSupervisorTest : public ::testing::Test
{
protected:
  ServerSupervisorTest() : supervisor(std::make_unique<ServerSupervisor>(supervisorConfig(), server_events_, events))
  {
  }

  ServerSupervisorConfig supervisorConfig()
  {
    return ServerSupervisorConfig{
      E_SERIES_STEP_TIME, "127.0.0.1",  shippedProgramTemplate(), std::chrono::milliseconds(20),
      io_thread_,         log.handler()
    };
  }
  /// Another supervisor whose servers run for the default settings: they hold the ports a test then asks for.
  std::unique_ptr<ServerSupervisor> startOccupant()
  {
    auto occupant = std::make_unique<ServerSupervisor>(supervisorConfig(), server_events_, events);
    EXPECT_TRUE(occupant->configure(settings).status.ok()) << log.all();
    return occupant;
  }
  static ServerPorts portsOf(const ServerSupervisor& supervisor)
  {
    return supervisor.withServers(
        [](const RunningServers& servers) { return servers.servers ? servers.servers->ports() : ServerPorts{}; });
  }

  /// The running generation (null: none) and the reason commands get meanwhile.
  ServerGeneration* running() const
  {
    return supervisor->withServers([](const RunningServers& servers) { return servers.servers; });
  }
  std::string downReason() const
  {
    return supervisor->withServers([](const RunningServers& servers) { return servers.down().reason(); });
  }
  uint64_t serialOfRunning() const
  {
    return supervisor->withServers(
        [](const RunningServers& servers) { return servers.servers ? servers.servers->serial() : uint64_t{ 0 }; });
  }
  uint16_t reversePort() const
  {
    return supervisor->withServers([](const RunningServers& servers) {
      return servers.servers ? servers.servers->ports().reverse : uint16_t{ 0 };
    });
  }

  LogCapture log;
  std::shared_ptr<IoThread> io_thread_ = std::make_shared<IoThread>("ur_test_io");
  QuietServerEvents server_events_;
  RecordedSupervisorEvents events;
  const DriverSettings settings = DriverSettings::onLoopback(E_SERIES_STEP_TIME);
  std::unique_ptr<ServerSupervisor> supervisor;
};
}  // namespace

TEST_F(ServerSupervisorTest, StartsServersForTheSettingsAndStopsThem)
{
  EXPECT_EQ(running(), nullptr);
  EXPECT_EQ(downReason(), "the servers are stopped");
  const SupervisedSettings applied = supervisor->configure(settings);
  ASSERT_TRUE(applied.status.ok()) << applied.status.reason() << log.all();
  EXPECT_TRUE(applied.accepted);
  ASSERT_NE(running(), nullptr);
  const uint16_t port = reversePort();
  EXPECT_NE(port, 0);
  supervisor->stop();
  EXPECT_EQ(running(), nullptr);
  EXPECT_EQ(downReason(), "the servers are stopped");
  EXPECT_FALSE(supervisor->withServers([](const RunningServers& servers) { return servers.wanted; }));
  EXPECT_EQ(events.events(),
            (std::vector<std::string>{ "started on " + std::to_string(port), "retired", "closed (stopped), 0 lost" }));
  EXPECT_EQ(supervisor->counters().server_starts.value(), 1u);
}

TEST_F(ServerSupervisorTest, AStreamingChangeKeepsTheServersAndAnyOtherReplacesThem)
{
  ASSERT_TRUE(supervisor->configure(settings).status.ok()) << log.all();
  const uint64_t first = serialOfRunning();
  const uint16_t first_port = reversePort();

  DriverSettings streaming = settings;
  streaming.streaming.command_timeout = std::chrono::milliseconds(250);
  ASSERT_TRUE(supervisor->configure(streaming).status.ok()) << log.all();
  EXPECT_EQ(serialOfRunning(), first) << "only the loop's settings changed";
  EXPECT_EQ(
      supervisor->withServers([](const RunningServers& servers) { return servers.settings; }).streaming.command_timeout,
      std::chrono::milliseconds(250));

  DriverSettings program = streaming;
  program.program.servoj_gain = 1000.0;
  ASSERT_TRUE(supervisor->configure(program).status.ok()) << log.all();
  ASSERT_NE(running(), nullptr);
  EXPECT_EQ(events.events(),
            (std::vector<std::string>{ "started on " + std::to_string(first_port), "retired",
                                       "closed (replaced), 0 lost", "started on " + std::to_string(reversePort()) }));
  EXPECT_EQ(supervisor->counters().server_starts.value(), 2u);
}

TEST_F(ServerSupervisorTest, StreamingSettingsTheLoopRefusesChangeNothing)
{
  ASSERT_TRUE(supervisor->configure(settings).status.ok()) << log.all();
  DriverSettings too_fast = settings;
  too_fast.streaming.control_rate = 1000.0;  // two frames per e-Series step
  const SupervisedSettings applied = supervisor->configure(too_fast);
  EXPECT_FALSE(applied.status.ok());
  EXPECT_FALSE(applied.accepted);
  EXPECT_EQ(
      supervisor->withServers([](const RunningServers& servers) { return servers.settings; }).streaming.control_rate,
      settings.streaming.control_rate);
  EXPECT_EQ(events.events().size(), 1u) << "the servers kept running";
}

TEST_F(ServerSupervisorTest, APortInUseIsRetriedOnTheIoThreadUntilItIsFree)
{
  auto occupant = startOccupant();
  DriverSettings taken = settings;
  taken.trajectory_port = portsOf(*occupant).trajectory;
  ASSERT_NE(taken.trajectory_port, 0);

  const SupervisedSettings applied = supervisor->configure(taken);
  EXPECT_FALSE(applied.status.ok());
  EXPECT_TRUE(applied.accepted) << "the settings are in effect; their servers wait for the port";
  EXPECT_NE(applied.status.reason().find(std::to_string(taken.trajectory_port)), std::string::npos)
      << applied.status.reason();
  EXPECT_EQ(running(), nullptr);
  EXPECT_NE(downReason().find("the servers are not running: "), std::string::npos) << downReason();
  ASSERT_TRUE(waitUntil([&] { return supervisor->counters().failed_server_starts.value() >= 2; }))
      << "retried: " << log.all();

  occupant.reset();
  ASSERT_TRUE(waitUntil([&] { return running() != nullptr; })) << log.all();
  EXPECT_EQ(supervisor->withServers([](const RunningServers& servers) { return servers.start_error; }), "");
  EXPECT_EQ(supervisor->counters().server_starts.value(), 1u);
}

TEST_F(ServerSupervisorTest, AStopEndsTheRetries)
{
  auto occupant = startOccupant();
  DriverSettings taken = settings;
  taken.reverse_port = portsOf(*occupant).reverse;
  ASSERT_NE(taken.reverse_port, 0);
  EXPECT_FALSE(supervisor->configure(taken).status.ok());
  supervisor->stop();
  occupant.reset();
  // A retry still armed from before the stop finds nothing to start (and arms no other). Given ten retry intervals,
  // a start would have come.
  io_thread_->runAndWait([] {});
  const std::size_t failures = supervisor->counters().failed_server_starts.value();
  EXPECT_FALSE(waitUntil([&] { return running() != nullptr; }, std::chrono::milliseconds(200)));
  EXPECT_EQ(supervisor->counters().failed_server_starts.value(), failures);
  EXPECT_EQ(downReason(), "the servers are stopped");
}

TEST_F(ServerSupervisorTest, RefusedSettingsAreTheStartErrorOnlyWhileNoServersRun)
{
  EXPECT_FALSE(supervisor->refused("servoj_gain 5 is outside [100, 2000]"));
  EXPECT_EQ(downReason(), "the servers are not running: servoj_gain 5 is outside [100, 2000]");
  ASSERT_TRUE(supervisor->configure(settings).status.ok()) << log.all();
  EXPECT_TRUE(supervisor->refused("servoj_gain 5 is outside [100, 2000]"));
  EXPECT_EQ(supervisor->withServers([](const RunningServers& servers) { return servers.start_error; }), "");
}

TEST_F(ServerSupervisorTest, AProgramTheRobotCannotRunIsNotRetried)
{
  DriverSettings unusable = settings;
  unusable.program.servoj_gain = 5.0;
  const SupervisedSettings applied = supervisor->configure(unusable);
  EXPECT_FALSE(applied.status.ok());
  EXPECT_NE(applied.status.reason().find("servoj_gain"), std::string::npos) << applied.status.reason();
  io_thread_->runAndWait([] {});
  EXPECT_FALSE(waitUntil([&] { return supervisor->counters().failed_server_starts.value() > 1; },
                         std::chrono::milliseconds(200)))
      << "only other settings can help";
  EXPECT_TRUE(events.events().empty());
}

TEST_F(ServerSupervisorTest, ConcurrentChangesEndWithTheEventsOfTheLastOne)
{
  // configure() and stop() from two threads, a hundred times: each change is whole (its events included) before the
  // next begins, so the last event always tells what runs.
  for (int round = 0; round < 100; ++round)
  {
    DriverSettings other = settings;
    other.program.servoj_gain = round % 2 == 0 ? 1000.0 : 1500.0;
    std::thread stopper([&] { supervisor->stop(); });
    ASSERT_TRUE(supervisor->configure(other).accepted);
    stopper.join();
    const std::vector<std::string> told = events.events();
    ASSERT_FALSE(told.empty());
    if (running() != nullptr)
    {
      EXPECT_EQ(told.back(), "started on " + std::to_string(reversePort())) << "round " << round;
    }
    else
    {
      EXPECT_EQ(told.back(), "closed (stopped), 0 lost") << "round " << round;
    }
  }
}
