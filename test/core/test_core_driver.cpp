// core::Driver against a bare loopback robot: the rules between the servers, proven without ROS.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "secondary_interface_stand_in.h"
#include "test_helpers.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using testing_helpers::EVENT_TIMEOUT;
using testing_helpers::EventRecorder;
using testing_helpers::LogCapture;
using testing_helpers::ReadResult;
using testing_helpers::RobotSocket;
using testing_helpers::shippedProgramTemplate;
using testing_helpers::waitUntil;

struct ReportedResult
{
  TrajectoryResult result;
  std::string reason;
  uint64_t owner = 0;
};

/// Asks the script sender for the program as the URCap does; what arrived until it went quiet.
std::string fetchProgram(uint16_t port)
{
  RobotSocket client;
  std::string program;
  if (!client.connect("127.0.0.1", port, EVENT_TIMEOUT))
  {
    ADD_FAILURE() << "cannot connect to the script sender";
    return program;
  }
  const std::string request = std::string(PROGRAM_REQUEST) + "\n";
  EXPECT_TRUE(client.writeAll(reinterpret_cast<const uint8_t*>(request.data()), request.size()));
  std::vector<uint8_t> buffer(65536);
  std::size_t received = 0;
  while (client.readSome(buffer.data(), buffer.size(), received, program.empty() ? EVENT_TIMEOUT : 300ms) ==
         ReadResult::OK)
  {
    program.append(reinterpret_cast<const char*>(buffer.data()), received);
  }
  return program;
}

/// The most a TCP socket's send buffer grows to (the third figure of net.ipv4.tcp_wmem), 4 MiB when unknown.
std::size_t largestSendBuffer()
{
  std::ifstream file("/proc/sys/net/ipv4/tcp_wmem");
  std::size_t minimum = 0;
  std::size_t initial = 0;
  std::size_t maximum = 0;
  return (file >> minimum >> initial >> maximum) ? maximum : std::size_t{ 4 } << 20;
}

DriverSettings loopbackSettings()
{
  DriverSettings settings = DriverSettings::onLoopback(E_SERIES_STEP_TIME);
  settings.streaming.realtime_priority = 0;
  return settings;
}

/// loopbackSettings() with the shortest confirmation timeout: for a robot that never answers.
DriverSettings shortestConfirmationTimeout()
{
  DriverSettings settings = loopbackSettings();
  settings.confirmation_timeout = MIN_CONFIRMATION_TIMEOUT;
  return settings;
}

/// A driver on free loopback ports and the two sockets of a robot program that connects to it.
class DriverTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ASSERT_NO_FATAL_FAILURE(makeDriver());
  }

  void makeDriver(DriverConfig config = {})
  {
    config.program_template = shippedProgramTemplate();
    config.bind_address = "127.0.0.1";
    config.retry_interval = 50ms;
    config.log_handler = log_.handler();
    DriverCallbacks callbacks;
    callbacks.on_robot_program_state = [this](bool connected) { program_states_.record(connected); };
    callbacks.on_trajectory_result = [this](TrajectoryResult result, const std::string& reason, uint64_t owner) {
      results_.record(ReportedResult{ result, reason, owner });
    };
    callbacks.on_frame_sent = [this](const ReverseFrame&) { ++frames_seen_; };
    callbacks.on_servers_changed = [this](const ServerPorts& ports) { server_changes_.record(ports.reverse); };
    callbacks.on_tool_contact_result = [this](ToolContactResult result, const std::string& reason) {
      tool_contact_results_.record(std::make_pair(result, reason));
    };
    driver_.reset();
    driver_ = std::make_unique<Driver>(config, callbacks);
  }

  void connectReverse()
  {
    std::string error;
    ASSERT_TRUE(reverse_.connect("127.0.0.1", driver_->statistics().reverse_port, EVENT_TIMEOUT, &error)) << error;
    ASSERT_TRUE(waitUntil([&] { return driver_->robotConnected(); }));
  }

  void connectTrajectory()
  {
    std::string error;
    ASSERT_TRUE(trajectory_.connect("127.0.0.1", driver_->statistics().trajectory_port, EVENT_TIMEOUT, &error))
        << error;
    ASSERT_TRUE(waitUntil([&] { return driver_->trajectoryConnected(); }));
  }

  void connectBoth()
  {
    ASSERT_NO_FATAL_FAILURE(connectReverse());
    ASSERT_NO_FATAL_FAILURE(connectTrajectory());
  }

  /// Reads frames until one of @p mode (and, for FORWARD, trajectory message @p message) or the timeout.
  std::optional<ReverseFrame> readUntil(ControlMode mode, std::optional<TrajectoryControlMessage> message = {},
                                        std::chrono::milliseconds timeout = EVENT_TIMEOUT)
  {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline)
    {
      ReverseFrame frame;
      if (reverse_.readFrame(frame, 100ms) != ReadResult::OK)
      {
        continue;
      }
      ++frames_read_;
      if (frame[FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(mode) &&
          (!message || frame[1] == static_cast<int32_t>(*message)))
      {
        return frame;
      }
    }
    return std::nullopt;
  }

  void sendResult(TrajectoryResult result)
  {
    const std::vector<uint8_t> bytes = testing_helpers::bigEndian({ static_cast<int32_t>(result) });
    ASSERT_TRUE(trajectory_.writeAll(bytes.data(), bytes.size()));
  }

  static std::vector<TrajectoryPoint> points(std::size_t count)
  {
    std::vector<TrajectoryPoint> points;
    for (std::size_t i = 0; i < count; ++i)
    {
      points.push_back(TrajectoryPoint::joint(Vector6d{ 0.001 * static_cast<double>(i % 1000), 0, 0, 0, 0, 0 }, 0.5));
    }
    return points;
  }

  LogCapture log_;
  EventRecorder<bool> program_states_;
  EventRecorder<ReportedResult> results_;
  EventRecorder<uint16_t> server_changes_;
  EventRecorder<std::pair<ToolContactResult, std::string>> tool_contact_results_;
  std::atomic<uint64_t> frames_seen_{ 0 };
  /// Frames readUntil() read.
  uint64_t frames_read_ = 0;
  std::unique_ptr<Driver> driver_;
  RobotSocket reverse_;
  RobotSocket trajectory_;
};

TEST_F(DriverTest, NothingRunsBeforeTheFirstConfigurationAndCommandsSayWhy)
{
  const DriverStatistics statistics = driver_->statistics();
  EXPECT_FALSE(statistics.servers_running);
  const Status refused = driver_->setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("stopped"), std::string::npos) << refused.reason();
  EXPECT_FALSE(driver_->executeTrajectory(points(1)).ok());
  EXPECT_FALSE(driver_->sendProgramToRobot().ok());
}

TEST_F(DriverTest, ConfigureStartsTheServersAndServesTheProgramWithTheirPorts)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  const DriverStatistics statistics = driver_->statistics();
  ASSERT_TRUE(statistics.servers_running);
  EXPECT_GT(statistics.reverse_port, 0);
  EXPECT_GT(statistics.trajectory_port, 0);
  EXPECT_GT(statistics.script_sender_port, 0);
  ASSERT_TRUE(server_changes_.waitForCount(1));
  EXPECT_EQ(server_changes_.events().back(), statistics.reverse_port);

  const std::string program = fetchProgram(statistics.script_sender_port);
  EXPECT_NE(program.find(std::to_string(statistics.reverse_port)), std::string::npos);
  EXPECT_NE(program.find(std::to_string(statistics.trajectory_port)), std::string::npos);
}

TEST_F(DriverTest, TheScriptCommandServerIsServedToTheProgramAndItsCommandsNeedTheRobot)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  const DriverStatistics statistics = driver_->statistics();
  ASSERT_GT(statistics.script_command_port, 0);
  EXPECT_NE(fetchProgram(statistics.script_sender_port)
                .find("SCRIPT_COMMAND_PORT = " + std::to_string(statistics.script_command_port)),
            std::string::npos);
  const Status refused = driver_->zeroFtSensor();
  EXPECT_FALSE(refused.ok());
  EXPECT_EQ(driver_->statistics().script_commands.failed_commands, 1u);
  EXPECT_FALSE(driver_->startToolContact().ok());
  EXPECT_EQ(driver_->toolContactState(), ToolContactState::OFF);
  EXPECT_EQ(driver_->statistics().refused_tool_contact_requests, 1u);
}

TEST_F(DriverTest, ToolContactIsRefusedOnCb3WhichHasNoToolContact)
{
  DriverConfig config;
  config.step_time = CB3_STEP_TIME;
  ASSERT_NO_FATAL_FAILURE(makeDriver(config));
  DriverSettings settings = DriverSettings::onLoopback(CB3_STEP_TIME);
  settings.streaming.realtime_priority = 0;
  ASSERT_TRUE(driver_->configure(settings).ok());
  const Status refused = driver_->startToolContact();
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("needs an e-Series robot"), std::string::npos) << refused.reason();
  EXPECT_EQ(driver_->toolContactState(), ToolContactState::OFF);
}

TEST_F(DriverTest, ATrajectoryNeedsTheProgramOnBothSocketsAndSendsNothingWithoutThem)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  const Status refused = driver_->executeTrajectory(points(2));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("trajectory: no"), std::string::npos) << refused.reason();
  EXPECT_EQ(driver_->statistics().trajectory.points_sent, 0u);
  EXPECT_EQ(driver_->statistics().refused_trajectories, 1u);
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 300ms)) << "no START went out";

  ASSERT_NO_FATAL_FAILURE(connectTrajectory());
  EXPECT_TRUE(driver_->executeTrajectory(points(2)).ok());
}

TEST_F(DriverTest, AnInvalidPointRefusesTheTrajectoryWithTheReasonAndFreesItsPlace)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  std::vector<TrajectoryPoint> broken = points(3);
  broken[2].duration = -1.0;
  const Status refused = driver_->executeTrajectory(broken);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("because of point 2"), std::string::npos)
      << "the trajectory interface's reason reaches the caller: " << refused.reason();
  EXPECT_EQ(driver_->statistics().refused_trajectories, 1u);
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 300ms)) << "no START went out";
  ASSERT_TRUE(driver_->executeTrajectory(points(3)).ok()) << "the reserved START place was given back";
  EXPECT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
}

TEST_F(DriverTest, ASplineSegmentTheArmCannotFollowRefusesTheTrajectoryBeforeAnythingIsSent)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  // 1.5 rad in 0.1 s from rest to rest peaks at 22.5 rad/s, beyond the program's max_joint_speed (3.14159 rad/s).
  // Without a robot state the first segment is the robot program's to check; the second starts at the first point.
  const std::vector<TrajectoryPoint> fast{
    TrajectoryPoint::cubicSpline(Vector6d{ 0.1, 0, 0, 0, 0, 0 }, Vector6d{}, 1.0),
    TrajectoryPoint::cubicSpline(Vector6d{ 0.1, 0, 0, 0, 0, 1.5 }, Vector6d{}, 0.1),
  };
  const Status refused = driver_->executeTrajectory(fast);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("point 1: its spline segment (0.1 s) needs joint 5 at 22.5 rad/s"), std::string::npos)
      << refused.reason();
  EXPECT_EQ(driver_->statistics().trajectory.points_sent, 0u);
  EXPECT_EQ(driver_->statistics().refused_trajectories, 1u);
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 300ms)) << "no START went out";
  std::vector<TrajectoryPoint> slow = fast;
  slow[1].duration = 1.0;
  EXPECT_TRUE(driver_->executeTrajectory(slow).ok()) << "1.5 rad in 1 s peaks at 2.25 rad/s";
}

TEST_F(DriverTest, TheStartThatAnnouncesThePointsGoesOnlyOnceAllOfThemAreSent)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  // A robot that does not read its trajectory socket yet: the points wait in the buffers, which they overfill.
  ASSERT_NO_FATAL_FAILURE(connectTrajectory());
  const std::size_t POINTS = (2 * largestSendBuffer() + (1 << 20)) / TRAJECTORY_POINT_BYTES;  // more than fits
  std::atomic<bool> done{ false };
  Status result = Status::failure("not run");
  std::thread sender([&] {
    result = driver_->executeTrajectory(points(POINTS));
    done = true;
  });
  ASSERT_TRUE(trajectory_.waitReadable(EVENT_TIMEOUT)) << "the points are on their way";
  // Well within the trajectory interface's write timeout (1 s), after which it would drop the robot.
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 150ms))
      << "START before its points are sent";
  EXPECT_FALSE(done) << "the points must fill the socket buffers for this test to mean anything";
  std::vector<uint8_t> bytes(POINTS * TRAJECTORY_POINT_BYTES);
  EXPECT_EQ(trajectory_.readExact(bytes.data(), bytes.size(), EVENT_TIMEOUT), ReadResult::OK);
  sender.join();
  ASSERT_TRUE(result.ok()) << result.reason() << "\n" << log_.all();
  const std::optional<ReverseFrame> start = readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START);
  ASSERT_TRUE(start);
  EXPECT_EQ((*start)[2], static_cast<int32_t>(POINTS)) << "START announces the number of points";
  EXPECT_GT(POINTS * TRAJECTORY_POINT_BYTES, largestSendBuffer());
  EXPECT_EQ(driver_->statistics().trajectories_started, 1u);
}

TEST_F(DriverTest, AFullActionQueueRefusesATrajectoryBeforeAnyOfItsPointsIsSent)
{
  DriverSettings slow = loopbackSettings();
  slow.streaming.control_rate = SLOWEST_CONTROL_RATE;  // one action per period (67 ms) leaves the queue full
  slow.streaming.robot_receive_timeout = MAX_REALTIME_READ_TIMEOUT;
  slow.streaming.keepalive_timeout = 0ms;
  ASSERT_TRUE(driver_->configure(slow).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  // The first action goes out at once (the period's early frame); after it the loop sends one frame a period at most.
  ASSERT_TRUE(driver_->setFreedrive(false).ok());
  ASSERT_TRUE(readUntil(ControlMode::FREEDRIVE, std::nullopt));
  // A cycle counts itself in the critical section in which it takes an action: a count read before the queue is
  // filled and unchanged after the trajectory means no place was freed in between. A cycle can fall between filling
  // the queue and the trajectory; such an attempt proves nothing and is made again, a few times at most.
  bool conclusive = false;
  for (int attempt = 0; attempt < 5 && !conclusive; ++attempt)
  {
    const uint64_t points_before = driver_->statistics().trajectory.points_sent;
    const uint64_t cycles_before = driver_->statistics().streaming.cycles;
    int queued = 0;
    while (driver_->setFreedrive(queued % 2 == 0).ok())
    {
      ASSERT_LT(++queued, 100) << "the action queue has a bound";
    }
    const Status refused = driver_->executeTrajectory(points(2));
    if (driver_->statistics().streaming.cycles != cycles_before)
    {
      std::vector<uint8_t> bytes(2 * TRAJECTORY_POINT_BYTES);  // what a trajectory accepted meanwhile sent
      std::size_t received = 0;
      while (trajectory_.readSome(bytes.data(), bytes.size(), received, 100ms) == ReadResult::OK)
      {
      }
      continue;
    }
    conclusive = true;
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.reason().find("already waiting"), std::string::npos) << refused.reason();
    EXPECT_EQ(driver_->statistics().trajectory.points_sent, points_before)
        << "points without their START would wait for the next";
    std::size_t received = 0;
    uint8_t byte = 0;
    EXPECT_EQ(trajectory_.readSome(&byte, 1, received, 100ms), ReadResult::TIMED_OUT);
  }
  EXPECT_TRUE(conclusive) << "a cycle fell into every attempt";
}

TEST_F(DriverTest, AProgramThatReconnectsWhileItsPointsAreSentNeverGetsThemWithoutTheirStart)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  const std::size_t count = (2 * largestSendBuffer() + (1 << 20)) / TRAJECTORY_POINT_BYTES;
  Status result = Status::success();
  std::thread sender([&] { result = driver_->executeTrajectory(points(count)); });
  ASSERT_TRUE(trajectory_.waitReadable(EVENT_TIMEOUT)) << "the points are on their way";
  // The program restarts on the reverse socket while the points still fill its trajectory socket.
  reverse_.close();
  ASSERT_TRUE(waitUntil([&] { return !driver_->robotConnected(); }));
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  std::vector<uint8_t> bytes(count * TRAJECTORY_POINT_BYTES);
  const ReadResult drained = trajectory_.readExact(bytes.data(), bytes.size(), EVENT_TIMEOUT);
  sender.join();
  ASSERT_FALSE(result.ok()) << "START cannot go to the new connection";
  EXPECT_NE(result.reason().find("connection changed"), std::string::npos) << result.reason();
  if (drained == ReadResult::OK)
  {
    uint8_t byte = 0;
    EXPECT_EQ(trajectory_.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED)
        << "the trajectory connection holding points without a START is dropped";
  }
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 300ms));
  EXPECT_EQ(driver_->statistics().trajectories_started, 0u);
}

TEST_F(DriverTest, ARobotThatDisconnectsDuringATrajectoryEndsItWithFailureAndTheReason)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1)).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  reverse_.close();
  trajectory_.close();
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::FAILURE);
  EXPECT_NE(results_.events()[0].reason.find("disconnected"), std::string::npos) << results_.events()[0].reason;
  EXPECT_EQ(driver_->statistics().trajectories_lost, 1u);
  ASSERT_TRUE(program_states_.waitForCount(2));
  EXPECT_EQ(program_states_.events(), (std::vector<bool>{ true, false }));
}

TEST_F(DriverTest, ATrajectorySocketThatClosesDuringATrajectoryEndsItAndCancelsItOnTheRobot)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1)).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  // Only the trajectory socket goes: no result can come on it.
  trajectory_.close();
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::FAILURE);
  EXPECT_NE(results_.events()[0].reason.find("disconnected"), std::string::npos) << results_.events()[0].reason;
  EXPECT_EQ(driver_->statistics().trajectories_lost, 1u);
  EXPECT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL))
      << "the program, still on its reverse socket, is told to stop it";

  // The socket back: the next trajectory's result is its own, not swallowed for the one ended above.
  ASSERT_NO_FATAL_FAILURE(connectTrajectory());
  ASSERT_TRUE(driver_->executeTrajectory(points(1)).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(results_.waitForCount(2));
  EXPECT_EQ(results_.events()[1].result, TrajectoryResult::SUCCESS);
}

TEST_F(DriverTest, TheRobotsResultIsPassedOnAndAResultWhileNoneRunsIsOnlyCounted)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().unexpected_trajectory_results == 1; }));
  EXPECT_TRUE(log_.waitFor("while none was running"));
  EXPECT_TRUE(results_.events().empty());

  ASSERT_TRUE(driver_->executeTrajectory(points(1)).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::CANCELED);
  EXPECT_EQ(results_.events()[0].reason, "") << "empty: as the robot reported it";
}

TEST_F(DriverTest, EachResultReachesTheOwnerOfItsTrajectoryAndOnlyTheNewestOwnerCanCancel)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 11).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 22).ok()) << "a newer trajectory replaces the running one";
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));

  EXPECT_TRUE(driver_->cancelTrajectoryOf(11).ok()) << "nothing of 11's is left to cancel: success, nothing sent";
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL, 300ms)) << "no CANCEL for 11";
  EXPECT_TRUE(driver_->cancelTrajectoryOf(22).ok());
  EXPECT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL));
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL, 300ms))
      << "one CANCEL for the two calls: 22's";

  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(results_.waitForCount(2));
  EXPECT_EQ(results_.events()[0].owner, 11u);
  EXPECT_EQ(results_.events()[1].owner, 22u);
  EXPECT_TRUE(driver_->cancelTrajectoryOf(22).ok()) << "ended: nothing to cancel";
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL, 300ms));

  // A trajectory the driver ends itself (the robot went) reaches its owner too.
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 33).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  reverse_.close();
  trajectory_.close();
  ASSERT_TRUE(results_.waitForCount(3));
  EXPECT_EQ(results_.events()[2].result, TrajectoryResult::FAILURE);
  EXPECT_EQ(results_.events()[2].owner, 33u);
  EXPECT_FALSE(log_.contains("no start was recorded")) << log_.all();
}

TEST_F(DriverTest, ACancelTheRobotNeverAnswersEndsTheTrajectoryAtTheConfirmationTimeoutAndALateResultIsIgnored)
{
  ASSERT_TRUE(driver_->configure(shortestConfirmationTimeout()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  // A robot that reads every frame and never answers.
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 7).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  const auto canceled_at = std::chrono::steady_clock::now();
  ASSERT_TRUE(driver_->cancelTrajectory().ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL));
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_GE(std::chrono::steady_clock::now() - canceled_at, MIN_CONFIRMATION_TIMEOUT) << "never before the timeout";
  const ReportedResult ended = results_.events()[0];
  EXPECT_EQ(ended.result, TrajectoryResult::FAILURE);
  EXPECT_EQ(ended.owner, 7u);
  EXPECT_NE(ended.reason.find("did not answer the trajectory CANCEL within 500 ms"), std::string::npos) << ended.reason;
  EXPECT_EQ(driver_->statistics().trajectories_cancel_unconfirmed, 1u);
  EXPECT_EQ(driver_->statistics().trajectories_lost, 1u);
  EXPECT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL))
      << "the abandoned trajectory is canceled on the robot again";

  // The robot answers after all: taken as the abandoned trajectory's, passed on to nobody.
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  EXPECT_TRUE(log_.waitFor("had already ended"));
  EXPECT_EQ(driver_->statistics().unexpected_trajectory_results, 0u);
  // The next trajectory's result is its own.
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 8).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(results_.waitForCount(2));
  EXPECT_EQ(results_.events()[1].result, TrajectoryResult::SUCCESS);
  EXPECT_EQ(results_.events()[1].owner, 8u);
  EXPECT_EQ(results_.events()[1].reason, "");
}

TEST_F(DriverTest, ACancelAnsweredInTimeIsNotEndedByTheDriverAndEachAnswerOwedRestartsTheWait)
{
  // Answers that must come in time get the shipped timeout: ten times what a loaded machine delays a socket write.
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 1).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 2).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->cancelTrajectory().ok());  // owes two answers
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL));
  // The robot stops the arm (it reads frames meanwhile), then answers for the first trajectory only.
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START, 200ms));
  const auto first_answer_at = std::chrono::steady_clock::now();
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].reason, "");
  // The second answer is owed from the first on: without it the driver ends the second trajectory.
  ASSERT_TRUE(results_.waitForCount(2, 3 * DEFAULT_CONFIRMATION_TIMEOUT));
  EXPECT_GE(std::chrono::steady_clock::now() - first_answer_at, DEFAULT_CONFIRMATION_TIMEOUT)
      << "the wait for the second answer starts at the first";
  EXPECT_EQ(results_.events()[1].owner, 2u);
  EXPECT_NE(results_.events()[1].reason.find("did not answer the trajectory CANCEL within 5000 ms"), std::string::npos)
      << results_.events()[1].reason;
  // Its answer after all (taken as the abandoned one's, as results come in order).
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(log_.waitFor("had already ended"));

  // Answered at once: nothing more happens while the driver is watched for longer than the timeout.
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 3).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->cancelTrajectory().ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(results_.waitForCount(3));
  EXPECT_EQ(results_.events()[2].reason, "");
  EXPECT_FALSE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::CANCEL,
                         DEFAULT_CONFIRMATION_TIMEOUT + std::chrono::seconds(1)))
      << "no second CANCEL: nothing was abandoned";
  EXPECT_EQ(results_.events().size(), 3u);
  EXPECT_EQ(driver_->statistics().trajectories_cancel_unconfirmed, 1u);
}

TEST_F(DriverTest, AnAbandonedTrajectorysLateResultDoesNotAnswerANewerCancel)
{
  ASSERT_TRUE(driver_->configure(shortestConfirmationTimeout()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 1).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->cancelTrajectory().ok());
  ASSERT_TRUE(results_.waitForCount(1)) << "abandoned at the timeout";
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 2).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->cancelTrajectory().ok());
  // The first trajectory's answer comes late: it is not the second one's.
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_TRUE(log_.waitFor("had already ended"));
  ASSERT_TRUE(results_.waitForCount(2)) << "the second CANCEL is still owed its answer";
  EXPECT_EQ(results_.events()[1].owner, 2u);
  EXPECT_EQ(results_.events()[1].result, TrajectoryResult::FAILURE);
  EXPECT_NE(results_.events()[1].reason.find("did not answer the trajectory CANCEL"), std::string::npos)
      << results_.events()[1].reason;
}

TEST_F(DriverTest, ATrajectoryStartedAfterAnUnansweredCancelIsNotAbandonedWithIt)
{
  ASSERT_TRUE(driver_->configure(shortestConfirmationTimeout()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 1).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  ASSERT_TRUE(driver_->cancelTrajectory().ok());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 3).ok()) << "started after the CANCEL: it owes it nothing";
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].owner, 1u);
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::FAILURE);
  EXPECT_EQ(driver_->statistics().trajectories_cancel_unconfirmed, 1u);
  // The robot answers after all: the first answer is the abandoned one's, the next the newer trajectory's own.
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::CANCELED));
  ASSERT_NO_FATAL_FAILURE(sendResult(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(results_.waitForCount(2));
  EXPECT_EQ(results_.events()[1].owner, 3u);
  EXPECT_EQ(results_.events()[1].result, TrajectoryResult::SUCCESS);
  EXPECT_EQ(results_.events()[1].reason, "");
}

TEST_F(DriverTest, AnEndOfToolContactTheRobotNeverAnswersEndsTheDetectionAtTheConfirmationTimeout)
{
  DriverSettings settings = shortestConfirmationTimeout();
  ASSERT_TRUE(driver_->configure(settings).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  RobotSocket commands;
  std::string error;
  ASSERT_TRUE(commands.connect("127.0.0.1", driver_->statistics().script_command_port, EVENT_TIMEOUT, &error)) << error;
  ASSERT_TRUE(waitUntil([&] { return driver_->scriptCommandConnected(); }));
  ASSERT_TRUE(driver_->startToolContact().ok());
  const auto ended_at = std::chrono::steady_clock::now();
  ASSERT_TRUE(driver_->cancelToolContact().ok());
  EXPECT_EQ(driver_->toolContactState(), ToolContactState::ENDING);
  ASSERT_TRUE(tool_contact_results_.waitForCount(1));
  EXPECT_GE(std::chrono::steady_clock::now() - ended_at, MIN_CONFIRMATION_TIMEOUT) << "never before the timeout";
  EXPECT_EQ(tool_contact_results_.events()[0].first, ToolContactResult::CANCELED);
  EXPECT_NE(tool_contact_results_.events()[0].second.find("did not answer the end of tool contact detection within "
                                                          "500 ms"),
            std::string::npos)
      << tool_contact_results_.events()[0].second;
  EXPECT_EQ(driver_->toolContactState(), ToolContactState::OFF);
  EXPECT_EQ(driver_->statistics().tool_contact_ends_unconfirmed, 1u);
  EXPECT_EQ(driver_->statistics().tool_contacts_lost, 1u);

  // A new detection starts; the answer to the old END comes after all: it is the old detection's, not the new one's.
  ASSERT_TRUE(driver_->startToolContact().ok());
  const std::vector<uint8_t> canceled =
      testing_helpers::bigEndian({ static_cast<int32_t>(ToolContactResult::CANCELED) });
  ASSERT_TRUE(commands.writeAll(canceled.data(), canceled.size()));
  ASSERT_TRUE(log_.waitFor("for a tool contact detection the driver had already ended"));
  EXPECT_EQ(driver_->toolContactState(), ToolContactState::WATCHING);
  EXPECT_EQ(tool_contact_results_.events().size(), 1u);
  EXPECT_EQ(driver_->statistics().unexpected_tool_contact_results, 0u);

  // Answered in time (the shipped timeout from the next end on): the robot's answer ends it, not the driver.
  settings.confirmation_timeout = DEFAULT_CONFIRMATION_TIMEOUT;
  ASSERT_TRUE(driver_->configure(settings).ok());
  ASSERT_TRUE(driver_->scriptCommandConnected()) << "a new timeout keeps the servers";
  ASSERT_TRUE(driver_->cancelToolContact().ok());
  ASSERT_TRUE(commands.writeAll(canceled.data(), canceled.size()));
  ASSERT_TRUE(tool_contact_results_.waitForCount(2));
  EXPECT_EQ(tool_contact_results_.events()[1].second, "");
  EXPECT_FALSE(waitUntil([&] { return tool_contact_results_.events().size() > 2; },
                         DEFAULT_CONFIRMATION_TIMEOUT + std::chrono::seconds(1)));
  EXPECT_EQ(driver_->statistics().tool_contact_ends_unconfirmed, 1u);
}

TEST_F(DriverTest, ANewConnectionGetsNothingMeantForThePreviousOne)
{
  DriverSettings slow = loopbackSettings();
  slow.streaming.control_rate = SLOWEST_CONTROL_RATE;  // actions wait long enough to be overtaken by a reconnect
  slow.streaming.robot_receive_timeout = MAX_REALTIME_READ_TIMEOUT;
  slow.streaming.keepalive_timeout = 400ms;
  ASSERT_TRUE(driver_->configure(slow).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  for (int i = 0; i < 10; ++i)
  {
    ASSERT_TRUE(driver_->setFreedrive(i % 2 == 0).ok());
  }
  reverse_.close();
  ASSERT_TRUE(waitUntil([&] { return !driver_->robotConnected(); }));
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  // The new connection hears keepalives of the mode the loop is in, never the old connection's queued actions.
  for (int i = 0; i < 3; ++i)
  {
    ReverseFrame frame;
    ASSERT_EQ(reverse_.readFrame(frame, EVENT_TIMEOUT), ReadResult::OK);
    EXPECT_NE(frame[1], static_cast<int32_t>(FreedriveControlMessage::START)) << "frame " << i;
    EXPECT_NE(frame[FRAME_CONTROL_MODE_INDEX], static_cast<int32_t>(ControlMode::FREEDRIVE)) << "frame " << i;
  }
  EXPECT_EQ(driver_->statistics().trajectories_lost, 0u);
}

TEST_F(DriverTest, OnlyStreamingChangesKeepTheServersAndTheRobotConnected)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  DriverSettings faster = loopbackSettings();
  faster.streaming.control_rate = 250.0;
  faster.streaming.command_timeout = 50ms;
  ASSERT_TRUE(driver_->configure(faster).ok());
  EXPECT_EQ(driver_->statistics().server_starts, 1u);
  EXPECT_TRUE(driver_->trajectoryConnected());
}

TEST_F(DriverTest, AServerSettingChangeRestartsTheServersAndFailsTheRunningTrajectory)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 7).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  DriverSettings new_gain = loopbackSettings();
  new_gain.program.servoj_gain = 1000.0;
  ASSERT_TRUE(driver_->configure(new_gain).ok());
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::FAILURE);
  EXPECT_NE(results_.events()[0].reason.find("restarted its servers"), std::string::npos);
  EXPECT_EQ(results_.events()[0].owner, 7u) << "the lost trajectory's owner is told";
  EXPECT_EQ(driver_->statistics().server_starts, 2u);
  EXPECT_FALSE(driver_->robotConnected()) << "the program must reconnect to the new servers";
  ReverseFrame frame;
  EXPECT_EQ(reverse_.readFrame(frame, EVENT_TIMEOUT), ReadResult::CLOSED) << "the old connection is closed";
  // stopped (0), then started again
  ASSERT_TRUE(server_changes_.waitForCount(3));
  EXPECT_EQ(server_changes_.events()[1], 0);
  EXPECT_GT(server_changes_.events()[2], 0);
}

TEST_F(DriverTest, StreamingSettingsTheRobotCannotLiveWithAreRefusedAndChangeNothing)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  DriverSettings too_fast = loopbackSettings();
  too_fast.streaming.control_rate = 1000.0;  // a robot that steps every 2 ms would only queue
  too_fast.program.servoj_gain = 1000.0;     // refused with the rest
  const Status refused = driver_->configure(too_fast);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("1000"), std::string::npos) << refused.reason();
  const DriverStatistics statistics = driver_->statistics();
  EXPECT_EQ(statistics.refused_settings, 1u);
  EXPECT_EQ(statistics.server_starts, 1u);
  EXPECT_TRUE(driver_->robotConnected());
  EXPECT_TRUE(log_.contains("refused the streaming settings"));
}

TEST_F(DriverTest, AProgramSettingOutsideItsRangeOrNaNIsRefusedAndTheRobotStaysConnected)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  const DriverSettings running = loopbackSettings();
  // Each of the robot program's tuning values, NaN and then outside its range.
  const std::vector<std::pair<std::string, double RobotProgramSettings::*>> values = {
    { "servoj_gain", &RobotProgramSettings::servoj_gain },
    { "servoj_lookahead_time", &RobotProgramSettings::servoj_lookahead_time },
    { "speedj_acceleration", &RobotProgramSettings::speedj_acceleration },
    { "speedl_acceleration", &RobotProgramSettings::speedl_acceleration },
    { "max_joint_speed", &RobotProgramSettings::max_joint_speed },
  };
  uint64_t refusals = 0;
  for (const auto& [name, value] : values)
  {
    for (const double bad : { std::nan(""), 1e9 })
    {
      DriverSettings settings = running;
      settings.program.*value = bad;
      const Status refused = driver_->configure(settings);
      ASSERT_FALSE(refused.ok()) << name << " " << bad;
      EXPECT_NE(refused.reason().find(name), std::string::npos) << refused.reason();
      ++refusals;
    }
  }
  const DriverStatistics statistics = driver_->statistics();
  EXPECT_EQ(statistics.refused_settings, refusals);
  EXPECT_EQ(statistics.server_starts, 1u) << "the servers were not restarted";
  EXPECT_TRUE(statistics.servers_running);
  EXPECT_TRUE(statistics.start_error.empty()) << statistics.start_error;
  EXPECT_TRUE(driver_->robotConnected()) << "the robot was dropped for a refused value";
  EXPECT_TRUE(log_.contains("refused the robot program settings: servoj_gain nan is outside [100, 2000]; the "
                            "previous settings stay in effect"))
      << log_.all();
  EXPECT_TRUE(driver_->setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{}).ok()) << "the driver still streams";
}

TEST_F(DriverTest, ARobotStateRateThatWouldTimeOutBetweenTwoStatesIsRefused)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  DriverSettings settings = loopbackSettings();
  settings.robot_ip = "127.0.0.1";
  settings.robot_state.enabled = true;
  settings.robot_state.data_timeout = 500ms;
  for (const double frequency : { 1e-300, 1.0, 3.99 })
  {
    settings.robot_state.frequency = frequency;
    const Status refused = driver_->configure(settings);
    ASSERT_FALSE(refused.ok()) << frequency;
    EXPECT_NE(refused.reason().find("two states within the data timeout (500 ms)"), std::string::npos)
        << refused.reason();
  }
  EXPECT_EQ(driver_->statistics().refused_settings, 3u);
  EXPECT_FALSE(driver_->statistics().robot_state_enabled) << "no client for a refused rate";
  settings.robot_state.frequency = 4.0;
  EXPECT_TRUE(driver_->configure(settings).ok()) << "two states within 500 ms";
  settings.robot_state.frequency = 0.0;
  EXPECT_TRUE(driver_->configure(settings).ok()) << "the robot's rate";
}

TEST_F(DriverTest, AProgramSettingTheRobotCannotRunKeepsTheServersDownWithTheReason)
{
  DriverSettings old_robot = loopbackSettings();
  old_robot.program.robot_software_version = "5.3.0";
  const Status refused = driver_->configure(old_robot);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("5.3.0"), std::string::npos) << refused.reason();
  EXPECT_FALSE(driver_->statistics().servers_running);
  EXPECT_NE(driver_->statistics().start_error.find("5.3.0"), std::string::npos);
  EXPECT_FALSE(driver_->setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{}).ok());

  EXPECT_FALSE(waitUntil([&] { return driver_->statistics().failed_server_starts > 1; }, 300ms))
      << "not retried: only new settings help";

  old_robot.program.robot_software_version = "5.11.4";
  ASSERT_TRUE(driver_->configure(old_robot).ok());
  EXPECT_TRUE(driver_->statistics().servers_running);
}

TEST_F(DriverTest, APortInUseIsRetriedUntilItIsFree)
{
  RobotServerConfig blocker_config;
  blocker_config.bind_address = "127.0.0.1";
  blocker_config.log_handler = [](LogLevel, const std::string&) {};
  auto blocker = std::make_unique<RobotServer>(blocker_config, RobotServer::Callbacks{});
  DriverSettings settings = loopbackSettings();
  settings.reverse_port = blocker->port();
  const Status failed = driver_->configure(settings);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.reason().find(std::to_string(settings.reverse_port)), std::string::npos) << failed.reason();
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().failed_server_starts >= 2; })) << "retried";
  EXPECT_EQ(log_.count("cannot start the servers"), 1u) << "the same error is logged once";
  blocker.reset();
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().servers_running; }));
  EXPECT_EQ(driver_->statistics().reverse_port, settings.reverse_port);
  EXPECT_TRUE(driver_->statistics().start_error.empty());
}

TEST_F(DriverTest, StopServersFreesThePortsAndFailsTheRunningTrajectory)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectBoth());
  ASSERT_TRUE(driver_->executeTrajectory(points(1), 8).ok());
  ASSERT_TRUE(readUntil(ControlMode::FORWARD, TrajectoryControlMessage::START));
  const uint16_t port = driver_->statistics().reverse_port;
  driver_->stopServers();
  ASSERT_TRUE(results_.waitForCount(1));
  EXPECT_EQ(results_.events()[0].result, TrajectoryResult::FAILURE);
  EXPECT_EQ(results_.events()[0].owner, 8u) << "the lost trajectory's owner is told";
  EXPECT_FALSE(driver_->statistics().servers_running);
  RobotServerConfig config;
  config.bind_address = "127.0.0.1";
  config.port = port;
  config.log_handler = [](LogLevel, const std::string&) {};
  EXPECT_NO_THROW(RobotServer(config, RobotServer::Callbacks{})) << "the port is free again";
}

TEST_F(DriverTest, EveryFrameSentIsReportedToTheOwner)
{
  ASSERT_TRUE(driver_->configure(loopbackSettings()).ok());
  ASSERT_NO_FATAL_FAILURE(connectReverse());
  ASSERT_TRUE(driver_->setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{ 0.1, 0, 0, 0, 0, 0 }).ok());
  ASSERT_TRUE(readUntil(ControlMode::SPEEDJ));
  ASSERT_TRUE(driver_->stopMotion().ok());
  ASSERT_TRUE(readUntil(ControlMode::IDLE));
  EXPECT_EQ(driver_->activeMode(), ControlMode::IDLE);
  driver_->stopServers();
  EXPECT_EQ(driver_->activeMode(), ControlMode::UNINITIALIZED);
  // What the robot read, counted again to the end of the connection, is what the owner was told of.
  uint64_t read = 0;
  ReverseFrame frame;
  while (reverse_.readFrame(frame, EVENT_TIMEOUT) == ReadResult::OK)
  {
    ++read;
  }
  EXPECT_EQ(read + frames_read_, frames_seen_.load());
  EXPECT_GE(frames_seen_.load(), 2u);
}

TEST_F(DriverTest, HeadlessModeSendsTheProgramForTheBoundPortsWhenTheServersStart)
{
  SecondaryInterface secondary;
  DriverConfig config;
  config.headless_mode = true;
  config.secondary_interface_port = secondary.port();
  ASSERT_NO_FATAL_FAILURE(makeDriver(config));
  DriverSettings settings = loopbackSettings();
  settings.robot_ip = "127.0.0.1";
  ASSERT_TRUE(driver_->configure(settings).ok());
  const std::string reverse_port = std::to_string(driver_->statistics().reverse_port);
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().programs_sent_to_robot == 1; }));
  ASSERT_TRUE(waitUntil([&] { return secondary.received().find("\nend") != std::string::npos; }));
  EXPECT_EQ(secondary.received().rfind("def ", 0), 0u) << "a complete program";
  EXPECT_NE(secondary.received().find(reverse_port), std::string::npos);
}

TEST_F(DriverTest, HeadlessModeRetriesUntilTheSecondaryInterfaceAnswers)
{
  uint16_t free_port = 0;
  {
    SecondaryInterface probe;  // a port nobody listens on once it is gone
    free_port = probe.port();
  }
  DriverConfig config;
  config.headless_mode = true;
  config.secondary_interface_port = free_port;
  config.secondary_interface_timeout = 200ms;
  ASSERT_NO_FATAL_FAILURE(makeDriver(config));
  DriverSettings settings = loopbackSettings();
  settings.robot_ip = "127.0.0.1";
  ASSERT_TRUE(driver_->configure(settings).ok());
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().failed_program_sends >= 2; })) << "retried";
  EXPECT_TRUE(log_.contains("headless mode: cannot send the robot program"));
  EXPECT_EQ(driver_->statistics().programs_sent_to_robot, 0u);

  SecondaryInterface secondary(free_port);  // the robot's interface comes up
  ASSERT_TRUE(waitUntil([&] { return driver_->statistics().programs_sent_to_robot == 1; }));
  ASSERT_TRUE(waitUntil([&] { return secondary.received().find("\nend") != std::string::npos; }));
  const uint64_t failures = driver_->statistics().failed_program_sends;
  EXPECT_FALSE(waitUntil([&] { return driver_->statistics().programs_sent_to_robot > 1; }, 200ms))
      << "sent once it arrived, not again";
  EXPECT_EQ(driver_->statistics().failed_program_sends, failures);
}

TEST_F(DriverTest, HeadlessModeDoesNotTakeAPeerThatNeverSendsItsStateForARobot)
{
  for (const Greeting greeting : { Greeting::NOTHING, Greeting::CLOSE_AT_ONCE })
  {
    SecondaryInterface peer(0, greeting);
    DriverConfig config;
    config.headless_mode = true;
    config.secondary_interface_port = peer.port();
    config.secondary_interface_timeout = 200ms;
    ASSERT_NO_FATAL_FAILURE(makeDriver(config));
    DriverSettings settings = loopbackSettings();
    settings.robot_ip = "127.0.0.1";
    ASSERT_TRUE(driver_->configure(settings).ok());
    ASSERT_TRUE(waitUntil([&] { return driver_->statistics().failed_program_sends >= 1; }));
    EXPECT_EQ(driver_->statistics().programs_sent_to_robot, 0u) << "reported as sent";
    EXPECT_TRUE(peer.received().empty()) << "a peer that is no robot got the program";
    const Status sent = driver_->sendProgramToRobot();
    ASSERT_FALSE(sent.ok());
    if (greeting == Greeting::NOTHING)  // one that closes fails the write or the read, whichever its close meets
    {
      EXPECT_NE(sent.reason().find("sent 0 bytes of its state within 200 ms, not the at least 79 a robot sends"),
                std::string::npos)
          << sent.reason();
    }
    driver_.reset();
  }
}

TEST(DriverConstruction, RefusesAnEmptyProgramAndAStepTimeNoRobotHas)
{
  DriverConfig config;
  EXPECT_THROW(Driver{ config }, std::invalid_argument);
  config.program_template = "textmsg(\"x\")";
  config.step_time = 0ms;
  EXPECT_THROW(Driver{ config }, std::invalid_argument);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
