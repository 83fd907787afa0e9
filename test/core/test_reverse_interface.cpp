// Tests of the ReverseInterface server against a loopback TCP client as the robot, reading whole frames.
// Frames are compared as raw bytes.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <future>
#include <limits>
#include <memory>
#include <stdexcept>
#include <thread>

#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

constexpr std::chrono::milliseconds READ_TIMEOUT{ 2000 };
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double INF = std::numeric_limits<double>::infinity();

std::vector<uint8_t> readRaw(RobotSocket& robot)
{
  ReverseFrame frame;
  ReverseFrameBytes raw{};
  const ReadResult result = robot.readFrame(frame, READ_TIMEOUT, &raw);
  EXPECT_EQ(result, ReadResult::OK) << toString(result);
  return std::vector<uint8_t>(raw.begin(), raw.end());
}

/// Connects from @p local_address and checks that the server closes the connection at once. The server resets refused
/// connections, so on loopback the reset can already arrive while connect() completes.
void expectRefused(uint16_t port, const std::string& local_address)
{
  RobotSocket intruder;
  std::string error;
  if (!intruder.connect("127.0.0.1", port, 2s, &error, local_address))
  {
    EXPECT_NE(error.find("reset by peer"), std::string::npos) << error;
    return;
  }
  uint8_t byte = 0;
  EXPECT_EQ(intruder.readExact(&byte, 1, READ_TIMEOUT), ReadResult::CLOSED);
}

class ReverseInterfaceTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    start(ReverseInterfaceConfig{});
  }

  /// (Re)creates the interface on a free loopback port with @p config's other settings.
  void start(ReverseInterfaceConfig config)
  {
    interface_.reset();
    config = testing_helpers::onFreeLoopbackPort(config, log_);
    states_ = std::make_unique<EventRecorder<bool>>();
    disconnections_ = std::make_unique<EventRecorder<ConnectionInfo>>();
    interface_ = std::make_unique<ReverseInterface>(
        config, [this](bool running, const ConnectionInfo&) { states_->record(running); });
    interface_->registerDisconnectionCallback(
        [this](const ConnectionInfo& connection) { disconnections_->record(connection); });
  }

  /// Connects @p robot (optionally from @p local_address) and waits until the server reports the @p nth state event.
  void connectRobot(RobotSocket& robot, std::size_t nth_state_event, const std::string& local_address = "")
  {
    std::string error;
    ASSERT_TRUE(robot.connect("127.0.0.1", interface_->port(), 2s, &error, local_address)) << error;
    ASSERT_TRUE(states_->waitForCount(nth_state_event)) << log_.all();
  }

  LogCapture log_;
  std::unique_ptr<EventRecorder<bool>> states_;
  std::unique_ptr<EventRecorder<ConnectionInfo>> disconnections_;
  // Last, so that it is destroyed first and no callback outlives the recorders.
  std::unique_ptr<ReverseInterface> interface_;
};

TEST_F(ReverseInterfaceTest, BindsAFreePortWhenAskedForPortZero)
{
  EXPECT_NE(interface_->port(), 0);
  EXPECT_FALSE(interface_->isRobotConnected());
  EXPECT_EQ(interface_->robotConnection().id, 0u);
}

TEST_F(ReverseInterfaceTest, WritesEveryMotionModeByteExact)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  EXPECT_TRUE(interface_->isRobotConnected());
  const Vector6d values{ 0.4e-6, -0.5e-6, 1.5e-6, -2.5e-6, 2147.483647, -2147.483647 };
  for (const ControlMode mode : { ControlMode::SERVOJ, ControlMode::SPEEDJ, ControlMode::SPEEDL, ControlMode::POSE })
  {
    SCOPED_TRACE(toString(mode));
    ASSERT_TRUE(interface_->write(&values, mode, 20ms));
    EXPECT_EQ(readRaw(robot), bigEndian({ 20, 0, -1, 2, -3, 2147483647, -2147483647, static_cast<int32_t>(mode) }));
  }
  EXPECT_EQ(interface_->statistics().frames_sent, 4u);
}

TEST_F(ReverseInterfaceTest, WritesTrajectoryControlMessagesByteExact)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::START, 17, 300ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 300, 1, 17, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::NOOP));
  EXPECT_EQ(readRaw(robot), bigEndian({ 200, 0, 0, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::CANCEL, 0, BLOCKING_READ));
  EXPECT_EQ(readRaw(robot), bigEndian({ 0, -1, 0, 0, 0, 0, 0, 3 }));
}

TEST_F(ReverseInterfaceTest, WritesFreedriveMessagesByteExact)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->writeFreedriveControlMessage(FreedriveControlMessage::START));
  EXPECT_EQ(readRaw(robot), bigEndian({ 200, 1, 0, 0, 0, 0, 0, 6 }));
  ASSERT_TRUE(interface_->writeFreedriveControlMessage(FreedriveControlMessage::NOOP, 50ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 50, 0, 0, 0, 0, 0, 0, 6 }));
  ASSERT_TRUE(interface_->writeFreedriveControlMessage(FreedriveControlMessage::STOP, 1ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 2, -1, 0, 0, 0, 0, 0, 6 })) << "raised to the 2 ms step time";
}

TEST_F(ReverseInterfaceTest, WritesIdleAndStoppedByteExact)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE, BLOCKING_READ));
  EXPECT_EQ(readRaw(robot), bigEndian({ 0, 0, 0, 0, 0, 0, 0, 0 }));
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE, 1ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 2, 0, 0, 0, 0, 0, 0, 0 }));
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::STOPPED, 20ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 100, 0, 0, 0, 0, 0, 0, -2 }));
}

TEST_F(ReverseInterfaceTest, WritesPrebuiltFramesAfterValidatingThem)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->writeFrame({ 20, 1, 2, 3, 4, 5, 6, 2 }));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 1, 2, 3, 4, 5, 6, 2 }));
  EXPECT_FALSE(interface_->writeFrame({ 20, 0, 0, 0, 0, 0, 0, 7 }));
  EXPECT_FALSE(interface_->writeFrame({ 1, 0, 0, 0, 0, 0, 0, 1 }));
  ASSERT_TRUE(interface_->writeFrame(buildStoppedFrame()));
  EXPECT_EQ(readRaw(robot), bigEndian({ 100, 0, 0, 0, 0, 0, 0, -2 })) << "the refused frames must not be on the wire";
}

TEST_F(ReverseInterfaceTest, ACheckedFrameGoesOutOnlyToTheStepTimeItWasCheckedFor)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  CheckedFrame refused;
  EXPECT_FALSE(CheckedFrame::check({ 20, 0, 0, 0, 0, 0, 0, 7 }, E_SERIES_STEP_TIME, refused).ok());
  EXPECT_EQ(refused.stepTime().count(), 0) << "a failed check leaves it unchecked";
  EXPECT_FALSE(interface_->writeFrame(refused)) << "a default CheckedFrame was never checked";

  CheckedFrame for_cb3;
  ASSERT_TRUE(CheckedFrame::check({ 8, 1, 2, 3, 4, 5, 6, 1 }, CB3_STEP_TIME, for_cb3).ok());
  const Status wrong_robot = interface_->sendFrame(for_cb3);
  ASSERT_FALSE(wrong_robot.ok());
  EXPECT_NE(wrong_robot.reason().find("checked for a control period of 8 ms, not this robot's 2 ms"), std::string::npos)
      << wrong_robot.reason();

  CheckedFrame for_e_series;
  ASSERT_TRUE(CheckedFrame::check({ 20, 1, 2, 3, 4, 5, 6, 2 }, E_SERIES_STEP_TIME, for_e_series).ok());
  ASSERT_TRUE(interface_->writeFrame(for_e_series));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 1, 2, 3, 4, 5, 6, 2 })) << "only the frame checked for 2 ms";
  EXPECT_EQ(interface_->statistics().rejected_writes, 2u);
}

TEST_F(ReverseInterfaceTest, TheSendFunctionsSayWhyAndTheBoolWritersAgreeWithThem)
{
  const Vector6d values{ 1, 2, 3, 4, 5, 6 };
  const Status no_robot = interface_->sendMotion(&values, ControlMode::SPEEDJ);
  ASSERT_FALSE(no_robot.ok());
  EXPECT_NE(no_robot.reason().find("cannot write a SPEEDJ frame: no robot program is connected"), std::string::npos)
      << no_robot.reason();

  RobotSocket robot;
  connectRobot(robot, 1);
  const Status bad_mode = interface_->sendFrame({ 20, 0, 0, 0, 0, 0, 0, 7 });
  ASSERT_FALSE(bad_mode.ok());
  EXPECT_NE(bad_mode.reason().find("frame: "), std::string::npos) << bad_mode.reason();
  EXPECT_EQ(interface_->writeFrame({ 20, 0, 0, 0, 0, 0, 0, 7 }), bad_mode.ok());
  const Status no_values = interface_->sendMotion(nullptr, ControlMode::SERVOJ);
  ASSERT_FALSE(no_values.ok());
  EXPECT_NE(no_values.reason().find("SERVOJ needs six values"), std::string::npos) << no_values.reason();
  const Status negative = interface_->sendTrajectoryControl(TrajectoryControlMessage::START, -1);
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.reason().find("trajectory control message"), std::string::npos) << negative.reason();
  EXPECT_FALSE(interface_->sendFreedriveControl(FreedriveControlMessage::NOOP, -1ms).ok());
  EXPECT_EQ(interface_->statistics().rejected_writes, 5u);

  ASSERT_TRUE(interface_->sendMotion(&values, ControlMode::SPEEDJ).ok());
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 1000000, 2000000, 3000000, 4000000, 5000000, 6000000, 2 }))
      << "the refused frames must not be on the wire";
}

TEST_F(ReverseInterfaceTest, UsesTheProtocolDefaultTimeouts)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  const Vector6d zeros{};
  ASSERT_TRUE(interface_->write(&zeros, ControlMode::SPEEDJ));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 2 }));
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::START, 1));
  EXPECT_EQ(readRaw(robot), bigEndian({ 200, 1, 1, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(interface_->writeFreedriveControlMessage(FreedriveControlMessage::START));
  EXPECT_EQ(readRaw(robot), bigEndian({ 200, 1, 0, 0, 0, 0, 0, 6 }));
}

TEST_F(ReverseInterfaceTest, ClampsTimeoutsWithTheConfiguredStepTime)
{
  ReverseInterfaceConfig cb3;
  cb3.step_time = CB3_STEP_TIME;
  start(cb3);
  RobotSocket robot;
  connectRobot(robot, 1);
  const Vector6d zeros{};
  const std::pair<std::chrono::milliseconds, int32_t> realtime_cases[] = { { 0ms, 8 }, { 1ms, 8 },     { 7ms, 8 },
                                                                           { 9ms, 9 }, { 200ms, 200 }, { 201ms, 200 } };
  for (const auto& [requested, expected] : realtime_cases)
  {
    ASSERT_TRUE(interface_->write(&zeros, ControlMode::SERVOJ, requested));
    EXPECT_EQ(readRaw(robot), bigEndian({ expected, 0, 0, 0, 0, 0, 0, 1 })) << requested.count();
  }
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::NOOP, 0, 3ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 8, 0, 0, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE, 1000ms));
  EXPECT_EQ(readRaw(robot), bigEndian({ 1000, 0, 0, 0, 0, 0, 0, 0 }));
  EXPECT_EQ(interface_->stepTime(), CB3_STEP_TIME);
}

TEST_F(ReverseInterfaceTest, RefusedWritesSendNothingAndSayWhy)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  const Vector6d good{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
  struct Refusal
  {
    std::function<bool()> write;
    const char* reason_part;
  };
  const Vector6d with_nan{ 0, 0, NaN, 0, 0, 0 };
  const Vector6d with_inf{ 0, 0, 0, 0, 0, INF };
  const Vector6d with_minus_inf{ -INF, 0, 0, 0, 0, 0 };
  const Vector6d too_large{ 0, 2147.4837, 0, 0, 0, 0 };
  const Vector6d too_small{ 0, 0, 0, -2147.4837, 0, 0 };
  const Refusal refusals[] = {
    { [&] { return interface_->write(&with_nan, ControlMode::SERVOJ); }, "is NaN (index 2)" },
    { [&] { return interface_->write(&with_inf, ControlMode::SPEEDJ); }, "+infinite (index 5)" },
    { [&] { return interface_->write(&with_minus_inf, ControlMode::SPEEDL); }, "-infinite (index 0)" },
    { [&] { return interface_->write(&too_large, ControlMode::POSE); }, "does not fit" },
    { [&] { return interface_->write(&too_small, ControlMode::SERVOJ); }, "(index 3)" },
    { [&] { return interface_->write(&good, ControlMode::SERVOJ, -1ms); }, "negative" },
    { [&] { return interface_->write(nullptr, ControlMode::SERVOJ); }, "needs six values" },
    { [&] { return interface_->write(&good, ControlMode::IDLE); }, "carries no values" },
    { [&] { return interface_->write(&good, ControlMode::FORWARD); }, "writeTrajectoryControlMessage" },
    { [&] { return interface_->write(&good, ControlMode::FREEDRIVE); }, "writeFreedriveControlMessage" },
    { [&] { return interface_->write(&good, ControlMode::UNINITIALIZED); }, "status only" },
    { [&] { return interface_->write(&good, ControlMode::TOOL_IN_CONTACT); }, "status only" },
    { [&] { return interface_->write(&good, static_cast<ControlMode>(99)); }, "status only" },
    { [&] { return interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::START, -3); }, "negative" },
    { [&] { return interface_->writeTrajectoryControlMessage(static_cast<TrajectoryControlMessage>(4)); },
      "unknown trajectory action" },
    { [&] { return interface_->writeFreedriveControlMessage(static_cast<FreedriveControlMessage>(2)); },
      "unknown freedrive action" },
  };
  std::size_t count = 0;
  for (const Refusal& refusal : refusals)
  {
    SCOPED_TRACE(refusal.reason_part);
    EXPECT_FALSE(refusal.write());
    ++count;
    EXPECT_EQ(interface_->statistics().rejected_writes, count);
  }
  EXPECT_TRUE(log_.contains("is NaN (index 2)")) << log_.all();
  EXPECT_TRUE(log_.contains("nothing was sent")) << log_.all();
  EXPECT_EQ(interface_->statistics().frames_sent, 0u);

  ASSERT_TRUE(interface_->write(&good, ControlMode::SERVOJ));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 100000, 200000, 300000, 400000, 500000, 600000, 1 }))
      << "the first frame on the wire must be the valid one written after all refusals";
  EXPECT_EQ(interface_->statistics().failed_writes, 0u);
}

TEST_F(ReverseInterfaceTest, EveryRefusalReasonIsLogged)
{
  // The log throttle lets one refusal a second through; a fresh interface for each reason sees its first message.
  const Vector6d too_large{ 0, 2147.4837, 0, 0, 0, 0 };
  const Vector6d good{};
  const std::pair<std::function<bool(ReverseInterface&)>, const char*> cases[] = {
    { [&](ReverseInterface& ri) { return ri.write(&too_large, ControlMode::POSE); }, "does not fit" },
    { [&](ReverseInterface& ri) { return ri.write(&good, ControlMode::SERVOJ, -1ms); }, "negative" },
    { [&](ReverseInterface& ri) { return ri.write(&good, ControlMode::TOOL_IN_CONTACT); }, "status only" },
  };
  for (const auto& [write, reason] : cases)
  {
    start(ReverseInterfaceConfig{});
    EXPECT_FALSE(write(*interface_));
    EXPECT_TRUE(log_.contains(reason)) << reason << "\n" << log_.all();
  }
}

TEST_F(ReverseInterfaceTest, WriteWithoutARobotFails)
{
  const Vector6d zeros{};
  EXPECT_FALSE(interface_->write(&zeros, ControlMode::SERVOJ));
  EXPECT_FALSE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::NOOP));
  EXPECT_FALSE(interface_->writeFreedriveControlMessage(FreedriveControlMessage::NOOP));
  const ReverseInterfaceStatistics statistics = interface_->statistics();
  EXPECT_EQ(statistics.failed_writes, 3u);
  EXPECT_EQ(statistics.rejected_writes, 0u);
  EXPECT_EQ(statistics.frames_sent, 0u);
  EXPECT_TRUE(log_.contains("no robot program is connected")) << log_.all();
}

TEST_F(ReverseInterfaceTest, ARobotFromAnotherAddressIsClosedWhileTheFirstKeepsReceiving)
{
  RobotSocket first;
  connectRobot(first, 1);
  expectRefused(interface_->port(), "127.0.0.2");
  EXPECT_TRUE(log_.waitFor("refused connection from 127.0.0.2")) << log_.all();
  EXPECT_TRUE(log_.contains("127.0.0.1")) << log_.all();

  const Vector6d values{ 1, 2, 3, 4, 5, 6 };
  ASSERT_TRUE(interface_->write(&values, ControlMode::SERVOJ));
  EXPECT_EQ(readRaw(first), bigEndian({ 20, 1000000, 2000000, 3000000, 4000000, 5000000, 6000000, 1 }));
  EXPECT_EQ(interface_->robotConnection().address, "127.0.0.1");
  EXPECT_EQ(interface_->statistics().server.refused_connections, 1u);
  EXPECT_EQ(states_->events(), std::vector<bool>{ true }) << "the intruder must not touch the program state";
}

TEST_F(ReverseInterfaceTest, ANewConnectionFromTheSameAddressReplacesTheOldOne)
{
  RobotSocket old_program;
  connectRobot(old_program, 1);
  const uint16_t old_port = old_program.localPort();
  const uint64_t old_id = interface_->robotConnection().id;

  RobotSocket restarted_program;
  connectRobot(restarted_program, 3);
  EXPECT_EQ(states_->events(), (std::vector<bool>{ true, false, true }));
  ASSERT_TRUE(disconnections_->waitForCount(1));
  EXPECT_EQ(disconnections_->events()[0].port, old_port);
  EXPECT_EQ(disconnections_->events()[0].id, old_id);
  EXPECT_EQ(interface_->robotConnection().port, restarted_program.localPort());
  EXPECT_GT(interface_->robotConnection().id, old_id);

  uint8_t byte = 0;
  EXPECT_EQ(old_program.readExact(&byte, 1, READ_TIMEOUT), ReadResult::CLOSED);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  EXPECT_EQ(readRaw(restarted_program), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 0 }));
  EXPECT_EQ(interface_->statistics().server.replaced_connections, 1u);
}

TEST_F(ReverseInterfaceTest, ReconnectingInALoopCountsInsteadOfFloodingTheLog)
{
  // A peer at the robot's address reconnecting as fast as it can: every connection is served and counted, and each
  // kind of line reaches the log at most once per second, with the number of those it left out.
  const int reconnects = 200;
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<RobotSocket> previous;
  for (int i = 1; i <= reconnects; ++i)
  {
    auto program = std::make_unique<RobotSocket>();
    std::string error;
    ASSERT_TRUE(program->connect("127.0.0.1", interface_->port(), 2s, &error)) << error;
    ASSERT_TRUE(
        waitUntil([&] { return interface_->statistics().server.accepted_connections == static_cast<uint64_t>(i); }));
    previous = std::move(program);  // the one before is replaced, then closed here
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(interface_->statistics().server.replaced_connections, static_cast<uint64_t>(reconnects - 1));
  const std::size_t allowed = static_cast<std::size_t>(seconds) + 2;
  EXPECT_LE(log_.count("robot connected from"), allowed) << log_.all();
  EXPECT_LE(log_.count("connected again"), allowed);
  EXPECT_GE(log_.count("robot connected from"), 1u) << "the first connection is logged";
  EXPECT_GE(log_.count("connected again"), 1u);
}

TEST_F(ReverseInterfaceTest, AFrameMeantForAReplacedConnectionIsNotSent)
{
  RobotSocket old_program;
  connectRobot(old_program, 1);
  const uint64_t old_id = interface_->robotConnection().id;
  ASSERT_TRUE(interface_->writeFrame(buildIdleFrame(20), old_id));
  EXPECT_EQ(readRaw(old_program), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 0 }));

  RobotSocket restarted_program;
  connectRobot(restarted_program, 3);
  const uint64_t new_id = interface_->robotConnection().id;
  EXPECT_FALSE(interface_->writeFrame({ 20, 1, 1, 1, 1, 1, 1, 2 }, old_id));
  EXPECT_TRUE(log_.contains("meant for a robot program connection that has ended")) << log_.all();
  ASSERT_TRUE(interface_->writeFrame(buildStoppedFrame(), new_id));
  EXPECT_EQ(readRaw(restarted_program), bigEndian({ 100, 0, 0, 0, 0, 0, 0, -2 }))
      << "the frame for the old connection must not reach the new one";
}

TEST_F(ReverseInterfaceTest, KeepsListeningAfterADisconnect)
{
  EventRecorder<ConnectionInfo> unregistered;
  const uint32_t callback_id =
      interface_->registerDisconnectionCallback([&](const ConnectionInfo& info) { unregistered.record(info); });
  {
    RobotSocket robot;
    connectRobot(robot, 1);
    robot.close();
    ASSERT_TRUE(states_->waitForCount(2));
  }
  ASSERT_TRUE(unregistered.waitForCount(1));
  EXPECT_FALSE(interface_->isRobotConnected());
  EXPECT_FALSE(interface_->write(nullptr, ControlMode::IDLE));

  interface_->unregisterDisconnectionCallback(callback_id);
  RobotSocket robot_again;
  connectRobot(robot_again, 3);
  ASSERT_TRUE(interface_->writeTrajectoryControlMessage(TrajectoryControlMessage::START, 2));
  EXPECT_EQ(readRaw(robot_again), bigEndian({ 200, 1, 2, 0, 0, 0, 0, 3 }));

  robot_again.close();
  ASSERT_TRUE(states_->waitForCount(4));
  EXPECT_EQ(states_->events(), (std::vector<bool>{ true, false, true, false }));
  ASSERT_TRUE(disconnections_->waitForCount(2));
  EXPECT_EQ(unregistered.events().size(), 1u) << "an unregistered callback must not be called";
}

TEST_F(ReverseInterfaceTest, WithRobotIpSetNoOtherAddressMayConnect)
{
  ReverseInterfaceConfig config;
  config.robot_ip = "127.0.0.2";
  start(config);
  expectRefused(interface_->port(), "127.0.0.1");
  EXPECT_TRUE(log_.waitFor("only robot_ip 127.0.0.2 may connect")) << log_.all();
  EXPECT_FALSE(interface_->isRobotConnected());

  RobotSocket robot;
  connectRobot(robot, 1, "127.0.0.2");
  EXPECT_EQ(interface_->robotConnection().address, "127.0.0.2");
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 0 }));
}

TEST_F(ReverseInterfaceTest, ARobotThatStopsReadingDoesNotBlockAWriteBeyondItsBound)
{
  ReverseInterfaceConfig config;
  config.write_timeout = 50ms;
  config.send_buffer_bytes = 4096;
  start(config);
  RobotSocket stalled;
  std::string error;
  ASSERT_TRUE(stalled.connect("127.0.0.1", interface_->port(), 2s, &error, "", 4096)) << error;
  ASSERT_TRUE(states_->waitForCount(1));

  // The robot never reads: the buffers fill and a write must give up after write_timeout, not hang.
  auto writer = std::async(std::launch::async, [&] {
    const Vector6d zeros{};
    std::chrono::steady_clock::duration longest_write{};
    for (int i = 0; i < 1000000; ++i)
    {
      const auto started = std::chrono::steady_clock::now();
      const bool written = interface_->write(&zeros, ControlMode::SPEEDJ);
      longest_write = std::max(longest_write, std::chrono::steady_clock::now() - started);
      if (!written)
      {
        return std::make_pair(i, longest_write);
      }
    }
    return std::make_pair(-1, longest_write);
  });
  ASSERT_EQ(writer.wait_for(EVENT_TIMEOUT), std::future_status::ready) << "a write blocked on a stalled robot";
  const auto [frames_before_failure, longest_write] = writer.get();
  ASSERT_GT(frames_before_failure, 0) << "no write ever failed although the robot never read";
  // Bound plus generous scheduling slack: the point is that it returns, not how fast.
  EXPECT_LT(longest_write, config.write_timeout + 1000ms);

  ASSERT_TRUE(disconnections_->waitForCount(1)) << log_.all();
  EXPECT_TRUE(log_.contains("did not read its socket for 50 ms")) << log_.all();
  EXPECT_FALSE(interface_->isRobotConnected());
  EXPECT_EQ(interface_->statistics().failed_writes, 1u);
  EXPECT_EQ(states_->events(), (std::vector<bool>{ true, false }));
}

TEST_F(ReverseInterfaceTest, BytesFromTheRobotAreIgnoredAndLogged)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  // Three int32 that no report can be (more frames read than were sent: none was).
  const uint8_t junk[] = { 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12 };
  ASSERT_TRUE(robot.writeAll(junk, sizeof(junk)));
  ASSERT_TRUE(log_.waitFor("ignoring")) << log_.all();
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().ignored_bytes_received == sizeof(junk); }));
  EXPECT_EQ(interface_->statistics().invalid_reports, 3u);
  EXPECT_FALSE(interface_->statistics().robot_reports_reads);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  EXPECT_EQ(readRaw(robot), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 0 }));
  EXPECT_TRUE(interface_->isRobotConnected());
}

/// The robot program's report after a read: the count of frames it has read, big-endian.
bool reportRead(RobotSocket& robot, int32_t frames_read)
{
  const std::vector<uint8_t> bytes = bigEndian({ frames_read });
  return robot.writeAll(bytes.data(), bytes.size());
}

TEST_F(ReverseInterfaceTest, ARobotThatReportsGetsAtMostMaxFramesInFlightUnread)
{
  ReverseInterfaceConfig config;
  config.max_frames_in_flight = 3;
  start(config);
  RobotSocket robot;
  connectRobot(robot, 1);
  const Vector6d zeros{};
  ASSERT_TRUE(interface_->write(&zeros, ControlMode::SPEEDJ));
  readRaw(robot);
  ASSERT_TRUE(reportRead(robot, 1));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().robot_reports_reads; })) << log_.all();
  EXPECT_TRUE(log_.contains("reports the frames it read; at most 3 are kept unread")) << log_.all();

  // The robot stops reading: three frames go out, the fourth is held back with the reason, and nothing is sent.
  for (int i = 0; i < 3; ++i)
  {
    ASSERT_TRUE(interface_->write(&zeros, ControlMode::SPEEDJ)) << i << "\n" << log_.all();
  }
  EXPECT_FALSE(interface_->robotCanTakeFrame());
  const Status held = interface_->sendMotion(&zeros, ControlMode::SPEEDJ);
  EXPECT_FALSE(held.ok());
  EXPECT_NE(held.reason().find("3 frames it has not read yet"), std::string::npos) << held.reason();
  ReverseInterfaceStatistics statistics = interface_->statistics();
  EXPECT_EQ(statistics.frames_sent, 4u);
  EXPECT_EQ(statistics.frames_in_flight, 3u);
  EXPECT_EQ(statistics.max_frames_in_flight_seen, 3u);
  EXPECT_TRUE(statistics.robot_behind);
  EXPECT_EQ(statistics.robot_behind_episodes, 1u);
  EXPECT_EQ(statistics.held_back_frames, 2u) << "robotCanTakeFrame() and the refused send";

  // STOPPED still goes out: the program must be able to leave whatever it waits behind.
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::STOPPED)) << log_.all();

  // It reads two and says so: two more may go.
  for (int i = 0; i < 2; ++i)
  {
    readRaw(robot);
  }
  ASSERT_TRUE(reportRead(robot, 3));
  ASSERT_TRUE(waitUntil([&] { return interface_->robotCanTakeFrame(); })) << log_.all();
  EXPECT_TRUE(log_.contains("reads its frames again after")) << log_.all();
  EXPECT_FALSE(interface_->statistics().robot_behind);
  EXPECT_TRUE(interface_->write(&zeros, ControlMode::SPEEDJ));
  EXPECT_FALSE(interface_->robotCanTakeFrame()) << "3 unread again: the last SPEEDJ, STOPPED, this one";
}

TEST_F(ReverseInterfaceTest, ARobotThatKeepsFallingBehindWhileItReadsIsReportedAsTooSlow)
{
  ReverseInterfaceConfig config;
  config.max_frames_in_flight = 1;
  config.robot_stalled_after = 60s;  // never stalled here, however slowly this machine runs the test
  start(config);
  RobotSocket robot;
  connectRobot(robot, 1);
  for (int32_t i = 1; i <= 12; ++i)
  {
    ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE)) << i << "\n" << log_.all();
    EXPECT_FALSE(interface_->robotCanTakeFrame() && i > 1) << "one frame unread is the limit";
    readRaw(robot);
    ASSERT_TRUE(reportRead(robot, i));
    // Until the first report is in, the program is not known to report and nothing would be held back: wait for
    // this report itself, then let the interface see that the robot caught up.
    ASSERT_TRUE(waitUntil([&] {
      const ReverseInterfaceStatistics statistics = interface_->statistics();
      return statistics.robot_reports_reads && statistics.frames_in_flight == 0;
    })) << log_.all();
    ASSERT_TRUE(interface_->robotCanTakeFrame());
    if (i == 9)
    {
      EXPECT_FALSE(log_.contains("more slowly")) << "not after a few times behind\n" << log_.all();
    }
  }
  EXPECT_EQ(interface_->statistics().robot_behind_episodes, 11u) << "all but the first frame, sent before any report";
  EXPECT_TRUE(log_.contains("reads frames more slowly than they are sent")) << log_.all();
  EXPECT_TRUE(log_.contains("step time 2 ms here")) << log_.all();
  EXPECT_FALSE(log_.contains("paused or stalled")) << log_.all();
}

TEST_F(ReverseInterfaceTest, ARobotThatStopsReadingIsToldApartFromASlowOne)
{
  ReverseInterfaceConfig config;
  config.max_frames_in_flight = 1;
  start(config);
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  ASSERT_TRUE(reportRead(robot, 1));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().robot_reports_reads; }));
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  // Longer than the stall threshold (20 ms on e-Series) without a read: paused or stalled, not slow.
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().ms_since_robot_read > 60; }));
  EXPECT_FALSE(interface_->robotCanTakeFrame());
  EXPECT_TRUE(log_.contains("has read no frame for")) << log_.all();
  EXPECT_TRUE(log_.contains("it is paused or stalled")) << log_.all();

  robot.close();
  ASSERT_TRUE(disconnections_->waitForCount(1)) << log_.all();
  EXPECT_TRUE(interface_->robotCanTakeFrame()) << "nothing is held back for a robot that is gone";
  EXPECT_FALSE(interface_->statistics().robot_behind);
}

TEST_F(ReverseInterfaceTest, ReportsOfMoreFramesThanWereSentAreIgnored)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  ASSERT_TRUE(reportRead(robot, 2));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().invalid_reports == 1u; })) << log_.all();
  EXPECT_FALSE(interface_->statistics().robot_reports_reads);
  // A report split across two TCP segments still counts.
  const std::vector<uint8_t> bytes = bigEndian({ 1 });
  ASSERT_TRUE(robot.writeAll(bytes.data(), 2));
  ASSERT_TRUE(robot.writeAll(bytes.data() + 2, 2));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().robot_reports_reads; })) << log_.all();
  EXPECT_EQ(interface_->statistics().frames_in_flight, 0u);
}

TEST_F(ReverseInterfaceTest, ARobotProgramThatNeverReportsIsWarnedAboutAndServedAsBefore)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  for (uint32_t i = 0; i < FRAMES_BEFORE_NOT_REPORTING + 10; ++i)
  {
    ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE)) << i << "\n" << log_.all();
  }
  EXPECT_EQ(log_.count("reported no frame read after 50 frames"), 1u) << log_.all();
  EXPECT_FALSE(interface_->statistics().robot_reports_reads);
  EXPECT_EQ(interface_->statistics().held_back_frames, 0u);

  // A new connection starts counting again: a report there counts for it.
  RobotSocket again;
  connectRobot(again, 3);
  ASSERT_TRUE(interface_->write(nullptr, ControlMode::IDLE));
  ASSERT_TRUE(reportRead(again, 1));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().robot_reports_reads; })) << log_.all();
}

TEST_F(ReverseInterfaceTest, ConcurrentWritersNeverInterleaveFrames)
{
  // More bytes than the loopback buffers hold: the writers block until this thread reads. The shipped 10 ms write
  // timeout would drop the robot whenever this thread is descheduled that long; this test is about interleaving.
  ReverseInterfaceConfig config;
  config.write_timeout = 5s;
  start(config);
  RobotSocket robot;
  connectRobot(robot, 1);
  constexpr int FRAMES_PER_WRITER = 2000;
  std::atomic<int> failures{ 0 };
  auto writer = [&](ControlMode mode, double value) {
    const Vector6d values{ value, value, value, value, value, value };
    for (int i = 0; i < FRAMES_PER_WRITER; ++i)
    {
      if (!interface_->write(&values, mode))
      {
        ++failures;
      }
    }
  };
  std::thread servoj_writer(writer, ControlMode::SERVOJ, 1.0);
  std::thread speedj_writer(writer, ControlMode::SPEEDJ, -2.0);
  // Connection events on the internal thread meanwhile: intruders are refused while the robot streams.
  for (int i = 0; i < 5; ++i)
  {
    expectRefused(interface_->port(), "127.0.0.3");
  }
  int servoj_frames = 0;
  int speedj_frames = 0;
  for (int i = 0; i < 2 * FRAMES_PER_WRITER; ++i)
  {
    ReverseFrame frame;
    ASSERT_EQ(robot.readFrame(frame, READ_TIMEOUT), ReadResult::OK) << "after " << i << " frames";
    if (frame == ReverseFrame{ 20, 1000000, 1000000, 1000000, 1000000, 1000000, 1000000, 1 })
    {
      ++servoj_frames;
    }
    else if (frame == ReverseFrame{ 20, -2000000, -2000000, -2000000, -2000000, -2000000, -2000000, 2 })
    {
      ++speedj_frames;
    }
    else
    {
      FAIL() << "garbled frame after " << i << " frames";
    }
  }
  servoj_writer.join();
  speedj_writer.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(servoj_frames, FRAMES_PER_WRITER);
  EXPECT_EQ(speedj_frames, FRAMES_PER_WRITER);
}

TEST_F(ReverseInterfaceTest, DestroyingWhileConnectedClosesTheRobotAndRunsNoCallback)
{
  RobotSocket robot;
  connectRobot(robot, 1);
  interface_.reset();
  uint8_t byte = 0;
  EXPECT_EQ(robot.readExact(&byte, 1, READ_TIMEOUT), ReadResult::CLOSED);
  EXPECT_EQ(states_->events(), std::vector<bool>{ true });
}

TEST_F(ReverseInterfaceTest, ConstructDestroyAndRecreateOnTheSamePortLeaksNothing)
{
  const uint16_t port = interface_->port();
  interface_.reset();
  const std::size_t descriptors_before = countProcEntries("fd");
  const std::size_t threads_before = countProcEntries("task");
  for (int round = 0; round < 30; ++round)
  {
    SCOPED_TRACE(round);
    ReverseInterfaceConfig config;
    config.port = port;
    config.bind_address = "127.0.0.1";
    config.log_handler = [](LogLevel, const std::string&) {};
    EventRecorder<bool> states;
    ReverseInterface reverse_interface(config, [&](bool running, const ConnectionInfo&) { states.record(running); });
    ASSERT_EQ(reverse_interface.port(), port);
    RobotSocket robot;
    std::string error;
    ASSERT_TRUE(robot.connect("127.0.0.1", port, 2s, &error)) << error;
    ASSERT_TRUE(states.waitForCount(1));
    ASSERT_TRUE(reverse_interface.write(nullptr, ControlMode::IDLE));
    EXPECT_EQ(readRaw(robot), bigEndian({ 20, 0, 0, 0, 0, 0, 0, 0 }));
  }
  EXPECT_EQ(countProcEntries("fd"), descriptors_before);
  EXPECT_EQ(countProcEntries("task"), threads_before);
}

TEST_F(ReverseInterfaceTest, ARobotProgramThatHaltsAndRestarts100TimesLeaksNothing)
{
  // Warm up once so that lazily created resources exist before counting.
  {
    RobotSocket robot;
    connectRobot(robot, 1);
    robot.close();
    ASSERT_TRUE(states_->waitForCount(2));
  }
  const std::size_t descriptors_before = countProcEntries("fd");
  const std::size_t threads_before = countProcEntries("task");
  for (int restart = 0; restart < 100; ++restart)
  {
    SCOPED_TRACE(restart);
    RobotSocket robot;
    connectRobot(robot, 3 + 2 * static_cast<std::size_t>(restart));
    const Vector6d values{ 0.0, 0.0, 0.0, 0.0, 0.0, static_cast<double>(restart) / 1000.0 };
    ASSERT_TRUE(interface_->write(&values, ControlMode::SERVOJ));
    ASSERT_EQ(readRaw(robot), bigEndian({ 20, 0, 0, 0, 0, 0, restart * 1000, 1 }));
    robot.close();
    ASSERT_TRUE(states_->waitForCount(4 + 2 * static_cast<std::size_t>(restart)));
  }
  ASSERT_TRUE(waitUntil([&] { return !interface_->isRobotConnected(); }));
  EXPECT_EQ(countProcEntries("fd"), descriptors_before);
  EXPECT_EQ(countProcEntries("task"), threads_before);
  EXPECT_EQ(interface_->statistics().server.disconnections, 101u);
}

TEST(ReverseInterfaceConstruction, APortInUseIsAClearError)
{
  ReverseInterfaceConfig config;
  config.port = 0;
  config.bind_address = "127.0.0.1";
  config.log_handler = [](LogLevel, const std::string&) {};
  ReverseInterface first(config);
  config.port = first.port();
  try
  {
    ReverseInterface second(config);
    FAIL() << "a second server bound the same port";
  }
  catch (const std::runtime_error& error)
  {
    EXPECT_NE(std::string(error.what()).find("127.0.0.1:" + std::to_string(first.port())), std::string::npos)
        << error.what();
  }
}

TEST(ReverseInterfaceConstruction, InvalidSettingsAreRefused)
{
  ReverseInterfaceConfig config;
  config.port = 0;
  config.log_handler = [](LogLevel, const std::string&) {};
  config.step_time = 0ms;
  EXPECT_THROW(ReverseInterface{ config }, std::invalid_argument);
  config.step_time = E_SERIES_STEP_TIME;
  config.write_timeout = 0ms;
  EXPECT_THROW(ReverseInterface{ config }, std::invalid_argument);
  config.write_timeout = 10ms;
  config.bind_address = "not-an-address";
  EXPECT_THROW(ReverseInterface{ config }, std::runtime_error);
  config.bind_address = "";
  config.robot_ip = "robot.local";
  EXPECT_THROW(ReverseInterface{ config }, std::runtime_error);
}

TEST(ReverseInterfaceConstruction, ListensOnAllInterfacesByDefault)
{
  ReverseInterfaceConfig config;
  config.port = 0;
  LogCapture log;
  config.log_handler = log.handler();
  EventRecorder<bool> states;
  ReverseInterface reverse_interface(config, [&](bool running, const ConnectionInfo&) { states.record(running); });
  EXPECT_TRUE(log.contains("listening on 0.0.0.0:" + std::to_string(reverse_interface.port()))) << log.all();
  RobotSocket robot;
  std::string error;
  ASSERT_TRUE(robot.connect("127.0.0.1", reverse_interface.port(), 2s, &error, "127.0.0.5")) << error;
  ASSERT_TRUE(states.waitForCount(1));
  EXPECT_EQ(reverse_interface.robotConnection().address, "127.0.0.5");
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
