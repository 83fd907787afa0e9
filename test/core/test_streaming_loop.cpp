// Tests of the streaming loop with an injected clock: what goes out in each cycle, the deadman, keepalives,
// actions and their order, and connection changes.

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/streaming/streaming_loop.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = StreamingLoop::Clock;
using testing_helpers::LogCapture;
using testing_helpers::waitUntil;

constexpr uint64_t CONNECTION = 7;
/// The period of the slowest control rate a robot can live with: the thread tests use it to tell a frame sent early
/// from a regular cycle.
constexpr std::chrono::nanoseconds SLOWEST_PERIOD =
    std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(1.0 / SLOWEST_CONTROL_RATE));
static_assert(SLOWEST_PERIOD * MIN_RECEIVE_TIMEOUT_PERIODS <= MAX_REALTIME_READ_TIMEOUT);

/// For the thread tests: SLOWEST_CONTROL_RATE with the longest realtime read timeout; no deadman and no keepalive comes
/// within a test.
StreamingConfig slowestRateConfig()
{
  StreamingConfig config;
  config.control_rate = SLOWEST_CONTROL_RATE;
  config.robot_receive_timeout = MAX_REALTIME_READ_TIMEOUT;
  config.command_timeout = 60s;
  config.keepalive_timeout = 10s;
  return config;
}

struct ReverseFrameStamped
{
  ReverseFrame frame;
  uint64_t connection_id;
};

class StreamingLoopTest : public ::testing::Test
{
protected:
  StreamingLoopTest()
    : loop_(
          StreamingConfig{}, E_SERIES_STEP_TIME,
          [this](const ReverseFrame& frame, uint64_t connection_id) {
            std::lock_guard<std::mutex> lock(mutex_);
            sent_.push_back({ frame, connection_id });
            return writer_succeeds_;
          },
          log_.handler())
  {
  }

  /// Runs one cycle at t0 + @p at and returns the frames it sent.
  std::vector<ReverseFrame> cycleAt(std::chrono::milliseconds at)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sent_.clear();
    }
    loop_.cycle(t0_ + at);
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<ReverseFrame> frames;
    for (const ReverseFrameStamped& sent : sent_)
    {
      EXPECT_EQ(sent.connection_id, expected_connection_);
      frames.push_back(sent.frame);
    }
    return frames;
  }

  void connect(uint64_t connection_id = CONNECTION)
  {
    expected_connection_ = connection_id;
    loop_.setRobotConnected(true, connection_id);
  }

  Status command(ControlMode mode, const Vector6d& values, std::chrono::milliseconds at)
  {
    return loop_.setRealtimeCommand(mode, values, t0_ + at);
  }

  /// A new connection that gets @p values in @p mode at t0: each deadman case starts fresh.
  Status commandOnANewConnection(ControlMode mode, const Vector6d& values)
  {
    loop_.setRobotConnected(false);
    connect();
    return command(mode, values, 0ms);
  }

  std::mutex mutex_;
  std::vector<ReverseFrameStamped> sent_;
  bool writer_succeeds_ = true;
  uint64_t expected_connection_ = CONNECTION;
  LogCapture log_;
  const Clock::time_point t0_ = Clock::now();
  StreamingLoop loop_;
};

using Frames = std::vector<ReverseFrame>;
const ReverseFrame IDLE_KEEPALIVE{ 200, 0, 0, 0, 0, 0, 0, 0 };

TEST_F(StreamingLoopTest, SendsNothingAndRefusesCommandsWithoutARobot)
{
  const Status status = command(ControlMode::SERVOJ, { 1, 2, 3, 4, 5, 6 }, 0ms);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("no robot program is connected"), std::string::npos) << status.reason();
  EXPECT_FALSE(loop_.startTrajectory(2).ok());
  EXPECT_FALSE(loop_.setFreedrive(true).ok());
  EXPECT_FALSE(loop_.stopMotion().ok());
  EXPECT_EQ(cycleAt(2ms), Frames{});
  EXPECT_EQ(loop_.statistics().rejected_commands, 4u);
  EXPECT_TRUE(log_.contains("not queued")) << log_.all();
}

TEST_F(StreamingLoopTest, StreamsTheLatestSetpointEveryCycle)
{
  connect();
  EXPECT_EQ(cycleAt(0ms), Frames{ IDLE_KEEPALIVE }) << "a fresh connection starts in IDLE";
  ASSERT_TRUE(command(ControlMode::SERVOJ, { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 }, 1ms).ok());
  const ReverseFrame servoj{ 20, 100000, 200000, 300000, 400000, 500000, 600000, 1 };
  EXPECT_EQ(cycleAt(2ms), Frames{ servoj });
  EXPECT_EQ(cycleAt(4ms), Frames{ servoj });
  ASSERT_TRUE(command(ControlMode::SERVOJ, { -1, -1, -1, -1, -1, -1 }, 5ms).ok());
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 1, 0, 0, 0, 0, 0 }, 5ms).ok());
  EXPECT_EQ(cycleAt(6ms), (Frames{ { 20, 1000000, 0, 0, 0, 0, 0, 2 } })) << "only the newest setpoint is streamed";
  EXPECT_EQ(loop_.activeMode(), ControlMode::SPEEDJ);
}

TEST_F(StreamingLoopTest, AHeldMotionDropsTheSetpointAndRefusesMotionUntilReleased)
{
  connect();
  ASSERT_TRUE(command(ControlMode::SPEEDL, { 0, 0, -0.05, 0, 0, 0 }, 0ms).ok());
  const ReverseFrame speedl{ 20, 0, 0, -50000, 0, 0, 0, 4 };
  EXPECT_EQ(cycleAt(2ms), Frames{ speedl });
  loop_.holdMotion("held for the test");
  EXPECT_TRUE(loop_.motionHeld());
  EXPECT_EQ(cycleAt(4ms), Frames{ IDLE_KEEPALIVE }) << "the running command is dropped at once";

  const Status refused = command(ControlMode::SPEEDL, { 0, 0, -0.05, 0, 0, 0 }, 5ms);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("held for the test"), std::string::npos) << refused.reason();
  uint64_t connection = 0;
  EXPECT_FALSE(loop_.reserveTrajectoryStart(connection).ok());
  EXPECT_FALSE(loop_.setFreedrive(true).ok());
  EXPECT_EQ(loop_.statistics().refused_while_held, 3u);
  EXPECT_TRUE(loop_.stopMotion().ok()) << "stopping stays allowed";
  EXPECT_TRUE(loop_.setFreedrive(false).ok());
  EXPECT_EQ(cycleAt(6ms).size(), 1u);
  EXPECT_EQ(cycleAt(8ms).size(), 1u);

  loop_.releaseMotion();
  EXPECT_FALSE(loop_.motionHeld());
  ASSERT_TRUE(command(ControlMode::SPEEDL, { 0, 0, 0.02, 0, 0, 0 }, 9ms).ok());
  EXPECT_EQ(cycleAt(10ms), (Frames{ { 20, 0, 0, 20000, 0, 0, 0, 4 } }));

  loop_.holdMotion("held again");
  connect(CONNECTION + 1);
  EXPECT_FALSE(loop_.motionHeld()) << "a new connection starts without the old one's hold";
}

TEST_F(StreamingLoopTest, RefusesUnrepresentableSetpoints)
{
  connect();
  EXPECT_FALSE(command(ControlMode::SERVOJ, { 0, 0, std::numeric_limits<double>::quiet_NaN(), 0, 0, 0 }, 0ms).ok());
  EXPECT_FALSE(command(ControlMode::SPEEDL, { 3000, 0, 0, 0, 0, 0 }, 0ms).ok());
  EXPECT_FALSE(command(ControlMode::IDLE, {}, 0ms).ok());
  EXPECT_EQ(cycleAt(2ms), Frames{ IDLE_KEEPALIVE });
  EXPECT_EQ(loop_.statistics().rejected_commands, 3u);
}

TEST_F(StreamingLoopTest, DeadmanSendsZeroVelocityThenIdle)
{
  connect();
  for (const ControlMode mode : { ControlMode::SPEEDJ, ControlMode::SPEEDL })
  {
    SCOPED_TRACE(toString(mode));
    ASSERT_TRUE(commandOnANewConnection(mode, { 0.5, 0.5, 0.5, 0.5, 0.5, 0.5 }).ok());
    const int32_t wire_mode = static_cast<int32_t>(mode);
    EXPECT_EQ(cycleAt(50ms), (Frames{ { 20, 500000, 500000, 500000, 500000, 500000, 500000, wire_mode } }));
    EXPECT_EQ(cycleAt(100ms), (Frames{ { 20, 500000, 500000, 500000, 500000, 500000, 500000, wire_mode } }))
        << "exactly command_timeout old is still fresh";
    EXPECT_EQ(cycleAt(101ms), (Frames{ { 20, 0, 0, 0, 0, 0, 0, wire_mode } })) << "deadman: zero velocity";
    EXPECT_EQ(cycleAt(103ms), Frames{ IDLE_KEEPALIVE }) << "then IDLE";
    EXPECT_EQ(cycleAt(105ms), Frames{}) << "IDLE keepalives only every keepalive_timeout / 4";
    EXPECT_EQ(cycleAt(153ms), Frames{ IDLE_KEEPALIVE });
  }
  EXPECT_EQ(loop_.statistics().deadman_trips, 2u);
  EXPECT_TRUE(log_.contains("sending zero velocity")) << log_.all();
}

TEST_F(StreamingLoopTest, DeadmanHoldsTheLastPositionThenIdle)
{
  connect();
  for (const ControlMode mode : { ControlMode::SERVOJ, ControlMode::POSE })
  {
    SCOPED_TRACE(toString(mode));
    ASSERT_TRUE(commandOnANewConnection(mode, { 0.1, -0.1, 0.2, -0.2, 0.3, -0.3 }).ok());
    const ReverseFrame hold{ 20, 100000, -100000, 200000, -200000, 300000, -300000, static_cast<int32_t>(mode) };
    EXPECT_EQ(cycleAt(2ms), Frames{ hold });
    EXPECT_EQ(cycleAt(102ms), Frames{ hold }) << "deadman: hold the last position";
    EXPECT_EQ(cycleAt(104ms), Frames{ IDLE_KEEPALIVE });
  }
  EXPECT_EQ(loop_.statistics().deadman_trips, 2u);
  EXPECT_TRUE(log_.contains("holding the last position")) << log_.all();
}

TEST_F(StreamingLoopTest, FreshCommandsKeepTheDeadmanAway)
{
  connect();
  for (int i = 0; i < 100; ++i)
  {
    const auto at = std::chrono::milliseconds(i * 50);
    ASSERT_TRUE(command(ControlMode::SPEEDJ, { 0.1, 0, 0, 0, 0, 0 }, at).ok());
    EXPECT_EQ(cycleAt(at + 40ms), (Frames{ { 20, 100000, 0, 0, 0, 0, 0, 2 } }));
  }
  EXPECT_EQ(loop_.statistics().deadman_trips, 0u);
}

TEST_F(StreamingLoopTest, UsesTheConfiguredTimeouts)
{
  connect();
  StreamingConfig config;
  config.robot_receive_timeout = 8ms;
  config.keepalive_timeout = 40ms;
  config.command_timeout = 30ms;
  ASSERT_TRUE(loop_.setConfig(config).ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 40, 0, 0, 0, 0, 0, 0, 0 } }));
  EXPECT_EQ(cycleAt(9ms), Frames{});
  EXPECT_EQ(cycleAt(10ms), (Frames{ { 40, 0, 0, 0, 0, 0, 0, 0 } }));
  ASSERT_TRUE(command(ControlMode::SPEEDL, { 0, 0, 0.1, 0, 0, 0 }, 10ms).ok());
  EXPECT_EQ(cycleAt(12ms), (Frames{ { 8, 0, 0, 100000, 0, 0, 0, 4 } }));
  EXPECT_EQ(cycleAt(41ms), (Frames{ { 8, 0, 0, 0, 0, 0, 0, 4 } })) << "deadman after 30 ms";

  config.control_rate = 0.5;
  EXPECT_FALSE(loop_.setConfig(config).ok());
  config.control_rate = 500;
  config.command_timeout = 0ms;
  EXPECT_FALSE(loop_.setConfig(config).ok());
  EXPECT_EQ(loop_.config().command_timeout, 30ms) << "a refused config leaves the old one";
}

TEST_F(StreamingLoopTest, TrajectoryStartKeepaliveAndResult)
{
  connect();
  ASSERT_TRUE(loop_.startTrajectory(3).ok());
  EXPECT_EQ(loop_.outstandingTrajectories(), 1);
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 3, 0, 0, 0, 0, 3 } }));
  EXPECT_EQ(cycleAt(2ms), Frames{});
  EXPECT_EQ(cycleAt(50ms), (Frames{ { 200, 0, 0, 0, 0, 0, 0, 3 } })) << "NOOP keepalive while it runs";
  EXPECT_EQ(loop_.activeMode(), ControlMode::FORWARD);
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::SUCCESS).whose, ResultOwner::RUNNING);
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);
  EXPECT_EQ(cycleAt(52ms), Frames{ IDLE_KEEPALIVE }) << "back to IDLE once the result is in";
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::SUCCESS).whose, ResultOwner::NOBODY)
      << "a result for nothing that runs";
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);
  EXPECT_FALSE(loop_.startTrajectory(0).ok());
  EXPECT_FALSE(loop_.startTrajectory(-1).ok());
}

TEST_F(StreamingLoopTest, CancelNeedsARunningTrajectory)
{
  connect();
  const Status status = loop_.cancelTrajectory();
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.reason(), "no trajectory is running");
  ASSERT_TRUE(loop_.startTrajectory(2).ok());
  ASSERT_TRUE(loop_.cancelTrajectory().ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 2, 0, 0, 0, 0, 3 } })) << "one frame per cycle";
  EXPECT_EQ(cycleAt(2ms), (Frames{ { 200, -1, 0, 0, 0, 0, 0, 3 } })) << "queued actions go out in order, none dropped";
  loop_.onTrajectoryResult(TrajectoryResult::CANCELED);
  EXPECT_EQ(cycleAt(4ms), Frames{ IDLE_KEEPALIVE });
}

TEST_F(StreamingLoopTest, AbandonedTrajectoriesAreCanceledOnTheRobotAndTheirResultsTakenAsAbandoned)
{
  connect();
  ASSERT_TRUE(loop_.startTrajectory(2).ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 2, 0, 0, 0, 0, 3 } }));
  EXPECT_EQ(loop_.abandonTrajectories().size(), 1u);
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);
  EXPECT_EQ(cycleAt(2ms), (Frames{ { 200, -1, 0, 0, 0, 0, 0, 3 } })) << "the robot is told to cancel";
  EXPECT_EQ(loop_.abandonTrajectories().size(), 0u) << "nothing is outstanding any more";
  ASSERT_TRUE(loop_.startTrajectory(1).ok());
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::CANCELED).whose, ResultOwner::ABANDONED)
      << "results come in the order of their STARTs: the abandoned one's first";
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::SUCCESS).whose, ResultOwner::RUNNING);
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::SUCCESS).whose, ResultOwner::NOBODY);

  ASSERT_TRUE(loop_.startTrajectory(1).ok());
  EXPECT_EQ(loop_.abandonTrajectories().size(), 1u);
  connect(CONNECTION + 1);
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::CANCELED).whose, ResultOwner::NOBODY)
      << "a new connection owes nothing of the old one";
}

TEST_F(StreamingLoopTest, EachResultNamesItsTrajectorysOwnerAndAStartNamesWhatItReplaces)
{
  connect();
  uint64_t connection = 0;
  ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok());
  std::optional<uint64_t> replaced{ 99 };
  ASSERT_TRUE(loop_.startReservedTrajectory(2, connection, 11, &replaced).ok());
  EXPECT_FALSE(replaced.has_value()) << "nothing ran";
  ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok());
  ASSERT_TRUE(loop_.startReservedTrajectory(2, connection, 12, &replaced).ok());
  EXPECT_EQ(replaced, std::optional<uint64_t>(11));
  EXPECT_EQ(loop_.newestOutstandingTrajectory(), std::optional<uint64_t>(12));
  const ResultClaim first = loop_.onTrajectoryResult(TrajectoryResult::CANCELED);
  EXPECT_EQ(first.whose, ResultOwner::RUNNING);
  EXPECT_EQ(first.owner, 11u);
  EXPECT_EQ(loop_.abandonTrajectories(), std::vector<uint64_t>{ 12 });
  EXPECT_FALSE(loop_.newestOutstandingTrajectory().has_value());
}

TEST_F(StreamingLoopTest, ACancelOwesTheRobotsAnswerUntilTheResultComes)
{
  connect();
  ASSERT_TRUE(loop_.startTrajectory(2, 5).ok());
  EXPECT_FALSE(loop_.cancelAnswerDue().has_value());
  loop_.setConfirmationTimeout(2000ms);
  const Clock::time_point before = Clock::now();
  ASSERT_TRUE(loop_.cancelTrajectory().ok());
  const std::optional<Clock::time_point> due = loop_.cancelAnswerDue();
  ASSERT_TRUE(due.has_value());
  EXPECT_GE(*due, before + 2000ms);
  std::vector<uint64_t> abandoned;
  EXPECT_FALSE(loop_.abandonOverdueCancels(*due - 1ms, abandoned).has_value());
  const auto timeout = loop_.abandonOverdueCancels(*due, abandoned);
  ASSERT_TRUE(timeout.has_value());
  EXPECT_EQ(*timeout, 2000ms);
  EXPECT_EQ(abandoned, std::vector<uint64_t>{ 5 });
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 2, 0, 0, 0, 0, 3 } }));
  EXPECT_EQ(cycleAt(2ms), (Frames{ { 200, -1, 0, 0, 0, 0, 0, 3 } })) << "the CANCEL asked for";
  EXPECT_EQ(cycleAt(4ms), (Frames{ { 200, -1, 0, 0, 0, 0, 0, 3 } })) << "and the one for the abandoned trajectory";
  EXPECT_EQ(cycleAt(6ms), Frames{ IDLE_KEEPALIVE }) << "no third CANCEL: nothing runs, IDLE";
  EXPECT_EQ(loop_.onTrajectoryResult(TrajectoryResult::CANCELED).whose, ResultOwner::ABANDONED);

  // An answer in time ends the wait.
  ASSERT_TRUE(loop_.startTrajectory(2, 6).ok());
  ASSERT_TRUE(loop_.cancelTrajectory().ok());
  ASSERT_TRUE(loop_.cancelAnswerDue().has_value());
  const ResultClaim answer = loop_.onTrajectoryResult(TrajectoryResult::CANCELED);
  EXPECT_EQ(answer.owner, 6u);
  EXPECT_FALSE(loop_.cancelAnswerDue().has_value());
  abandoned.clear();
  EXPECT_FALSE(loop_.abandonOverdueCancels(*due + 1h, abandoned).has_value());
  EXPECT_TRUE(abandoned.empty());
}

TEST_F(StreamingLoopTest, NoPlaceIsReservedWhileTheLedgerIsFull)
{
  connect();
  std::size_t started = 0;
  for (; started < TrajectoryLedger::CAPACITY; ++started)
  {
    uint64_t connection = 0;
    ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok());
    ASSERT_TRUE(loop_.startReservedTrajectory(1, connection, started + 1).ok());
    cycleAt(std::chrono::milliseconds(2 * started));  // one action out per cycle: the queue does not fill
  }
  uint64_t connection = 0;
  const Status refused = loop_.reserveTrajectoryStart(connection);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("await their result"), std::string::npos) << refused.reason();
  const Status unreserved = loop_.startTrajectory(1);
  EXPECT_FALSE(unreserved.ok());
  EXPECT_NE(unreserved.reason().find("await their result"), std::string::npos) << unreserved.reason();
  loop_.onTrajectoryResult(TrajectoryResult::CANCELED);
  ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok()) << "a result frees a place";
  uint64_t second = 0;
  EXPECT_FALSE(loop_.reserveTrajectoryStart(second).ok()) << "the reserved place counts: the last one is taken";
}

TEST_F(StreamingLoopTest, AStartInAPlaceReservedBeforeAHoldIsRefused)
{
  // A trajectory whose points were on their way when the robot stopped must not wait in its socket to run at resume.
  connect();
  uint64_t connection = 0;
  ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok());
  loop_.holdMotion("the robot is in a safety stop", MotionHold::SAFETY_STOP);
  const Status refused = loop_.startReservedTrajectory(2, connection);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("safety stop"), std::string::npos) << refused.reason();
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);
  EXPECT_EQ(cycleAt(2ms), Frames{ IDLE_KEEPALIVE }) << "no START went out";
  loop_.releaseMotion(MotionHold::SAFETY_STOP);
  ASSERT_TRUE(loop_.reserveTrajectoryStart(connection).ok()) << "the refused start gave its place back";
  EXPECT_TRUE(loop_.startReservedTrajectory(2, connection).ok());
}

TEST_F(StreamingLoopTest, ASafetyStopHoldsOnItsOwnAndOutlastsAReconnect)
{
  connect();
  loop_.holdMotion("the robot is in a safety stop", MotionHold::SAFETY_STOP);
  loop_.holdMotion("the tool is in contact");
  Status refused = command(ControlMode::SPEEDL, { 0, 0, 0.01, 0, 0, 0 }, 1ms);
  EXPECT_NE(refused.reason().find("the tool is in contact"), std::string::npos) << refused.reason();
  loop_.releaseMotion();
  refused = command(ControlMode::SPEEDL, { 0, 0, 0.01, 0, 0, 0 }, 2ms);
  EXPECT_NE(refused.reason().find("safety stop"), std::string::npos) << "the other cause still holds";
  connect(CONNECTION + 1);
  EXPECT_TRUE(loop_.motionHeld()) << "the robot's safety stop does not end with its program's connection";
  EXPECT_FALSE(command(ControlMode::SPEEDL, { 0, 0, 0.01, 0, 0, 0 }, 3ms).ok());
  loop_.releaseMotion(MotionHold::SAFETY_STOP);
  EXPECT_FALSE(loop_.motionHeld());
  EXPECT_TRUE(command(ControlMode::SPEEDL, { 0, 0, 0.01, 0, 0, 0 }, 4ms).ok());
}

TEST_F(StreamingLoopTest, ANewTrajectoryReplacesARunningOne)
{
  connect();
  ASSERT_TRUE(loop_.startTrajectory(2).ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 2, 0, 0, 0, 0, 3 } }));
  ASSERT_TRUE(loop_.startTrajectory(5).ok());
  EXPECT_EQ(cycleAt(2ms), (Frames{ { 200, 1, 5, 0, 0, 0, 0, 3 } }));
  loop_.onTrajectoryResult(TrajectoryResult::CANCELED);  // the first one
  EXPECT_EQ(loop_.outstandingTrajectories(), 1);
  EXPECT_EQ(cycleAt(60ms), (Frames{ { 200, 0, 0, 0, 0, 0, 0, 3 } })) << "still FORWARD for the second";
  loop_.onTrajectoryResult(TrajectoryResult::SUCCESS);
  EXPECT_EQ(cycleAt(62ms), Frames{ IDLE_KEEPALIVE });
}

TEST_F(StreamingLoopTest, FreedriveStartKeepaliveStop)
{
  connect();
  ASSERT_TRUE(loop_.setFreedrive(true).ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 200, 1, 0, 0, 0, 0, 0, 6 } }));
  EXPECT_EQ(cycleAt(30ms), Frames{});
  EXPECT_EQ(cycleAt(50ms), (Frames{ { 200, 0, 0, 0, 0, 0, 0, 6 } }));
  ASSERT_TRUE(loop_.setFreedrive(false).ok());
  EXPECT_EQ(cycleAt(52ms), (Frames{ { 200, -1, 0, 0, 0, 0, 0, 6 } }));
  EXPECT_EQ(cycleAt(54ms), Frames{ IDLE_KEEPALIVE });
}

TEST_F(StreamingLoopTest, WhicheverCameLastDecidesTheMode)
{
  connect();
  ASSERT_TRUE(command(ControlMode::SERVOJ, { 1, 1, 1, 1, 1, 1 }, 0ms).ok());
  ASSERT_TRUE(loop_.stopMotion().ok());
  EXPECT_EQ(cycleAt(1ms), Frames{ IDLE_KEEPALIVE }) << "stop after the command: IDLE, no SERVOJ";
  EXPECT_EQ(cycleAt(3ms), Frames{});
  ASSERT_TRUE(command(ControlMode::SERVOJ, { 2, 2, 2, 2, 2, 2 }, 4ms).ok());
  EXPECT_EQ(cycleAt(5ms), (Frames{ { 20, 2000000, 2000000, 2000000, 2000000, 2000000, 2000000, 1 } }));
  ASSERT_TRUE(loop_.startTrajectory(1).ok());
  EXPECT_EQ(cycleAt(7ms), (Frames{ { 200, 1, 1, 0, 0, 0, 0, 3 } }));
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 0, 0, 0, 0, 0, 1 }, 8ms).ok());
  EXPECT_EQ(cycleAt(9ms), (Frames{ { 20, 0, 0, 0, 0, 0, 1000000, 2 } })) << "a command after a trajectory wins";
}

TEST_F(StreamingLoopTest, StoppedIsSentOnceAndThenNothing)
{
  connect();
  ASSERT_TRUE(loop_.stopProgram().ok());
  EXPECT_EQ(cycleAt(0ms), (Frames{ { 100, 0, 0, 0, 0, 0, 0, -2 } }));
  EXPECT_EQ(cycleAt(100ms), Frames{});
  EXPECT_EQ(cycleAt(1000ms), Frames{});
}

TEST_F(StreamingLoopTest, AConnectionChangeClearsEverything)
{
  connect(1);
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 1, 1, 1, 1, 1, 1 }, 0ms).ok());
  ASSERT_TRUE(loop_.startTrajectory(4).ok());
  EXPECT_EQ(loop_.setRobotConnected(false).size(), 1u) << "the trajectory the robot can no longer report";
  EXPECT_EQ(loop_.setRobotConnected(false).size(), 0u) << "no change";
  EXPECT_EQ(cycleAt(1ms), Frames{});
  connect(2);
  EXPECT_EQ(cycleAt(2ms), Frames{ IDLE_KEEPALIVE }) << "the reconnected robot gets no stale command";
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);

  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 1, 1, 1, 1, 1, 1 }, 3ms).ok());
  connect(3);  // the same robot address reconnected: a new connection id
  EXPECT_EQ(cycleAt(4ms), Frames{ IDLE_KEEPALIVE });
}

TEST_F(StreamingLoopTest, TheActionQueueIsBoundedAndSaysSo)
{
  connect();
  int accepted = 0;
  while (loop_.setFreedrive(accepted % 2 == 0).ok())
  {
    ++accepted;
    ASSERT_LT(accepted, 1000);
  }
  EXPECT_EQ(accepted, 32);
  EXPECT_TRUE(log_.contains("already waiting")) << log_.all();
  for (int i = 0; i < 32; ++i)
  {
    const Frames frames = cycleAt(std::chrono::milliseconds(2 * i));
    ASSERT_EQ(frames.size(), 1u) << "one frame per cycle, cycle " << i;
    EXPECT_EQ(frames[0][1], i % 2 == 0 ? 1 : -1) << "every accepted action is sent, in order";
  }
}

TEST_F(StreamingLoopTest, AReservedTrajectoryStartKeepsItsPlaceInAFullQueue)
{
  connect();
  uint64_t reserved_on = 0;
  ASSERT_TRUE(loop_.reserveTrajectoryStart(reserved_on).ok());
  EXPECT_EQ(reserved_on, CONNECTION);
  EXPECT_TRUE(loop_.trajectoryStartReserved(CONNECTION));
  int accepted = 0;
  while (loop_.setFreedrive(accepted % 2 == 0).ok())
  {
    ++accepted;
    ASSERT_LT(accepted, 1000);
  }
  EXPECT_EQ(accepted, 31) << "the reservation holds one of the 32 places";
  uint64_t second = 0;
  EXPECT_FALSE(loop_.reserveTrajectoryStart(second).ok()) << "no place left to reserve";
  ASSERT_TRUE(loop_.startReservedTrajectory(4, reserved_on).ok());
  EXPECT_FALSE(loop_.startReservedTrajectory(4, reserved_on).ok()) << "a reservation is used once";
  Frames sent;
  for (int i = 0; i < 32; ++i)
  {
    const Frames frames = cycleAt(std::chrono::milliseconds(2 * i));
    sent.insert(sent.end(), frames.begin(), frames.end());
  }
  ASSERT_EQ(sent.size(), 32u);
  EXPECT_EQ(sent.back(), (ReverseFrame{ 200, 1, 4, 0, 0, 0, 0, 3 })) << "START with the number of points, last";
}

TEST_F(StreamingLoopTest, AConnectionChangeVoidsAReservationAndAReleasedOneFreesItsPlace)
{
  connect();
  uint64_t reserved_on = 0;
  ASSERT_TRUE(loop_.reserveTrajectoryStart(reserved_on).ok());
  connect(CONNECTION + 1);
  EXPECT_FALSE(loop_.trajectoryStartReserved(reserved_on));
  const Status voided = loop_.startReservedTrajectory(2, reserved_on);
  ASSERT_FALSE(voided.ok());
  EXPECT_NE(voided.reason().find("connection changed"), std::string::npos) << voided.reason();
  EXPECT_EQ(loop_.outstandingTrajectories(), 0);

  uint64_t current = 0;
  ASSERT_TRUE(loop_.reserveTrajectoryStart(current).ok());
  loop_.releaseTrajectoryStart(reserved_on);
  EXPECT_TRUE(loop_.trajectoryStartReserved(current)) << "a stale release does not take another connection's place";
  loop_.releaseTrajectoryStart(current);
  int accepted = 0;
  while (loop_.setFreedrive(accepted % 2 == 0).ok())
  {
    ++accepted;
    ASSERT_LT(accepted, 1000);
  }
  EXPECT_EQ(accepted, 32) << "the released place is free again";
}

TEST_F(StreamingLoopTest, ActionsAndASetpointFromManyCallersStillGoOneFramePerCycleInOrder)
{
  connect();
  ASSERT_TRUE(loop_.stopMotion().ok());
  ASSERT_TRUE(loop_.setFreedrive(true).ok());
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 0.1, 0, 0, 0, 0, 0 }, 0ms).ok());
  EXPECT_EQ(cycleAt(0ms), Frames{ IDLE_KEEPALIVE }) << "IDLE first";
  EXPECT_EQ(cycleAt(2ms), (Frames{ { 200, 1, 0, 0, 0, 0, 0, static_cast<int32_t>(ControlMode::FREEDRIVE) } }))
      << "then FREEDRIVE START";
  EXPECT_EQ(cycleAt(4ms), (Frames{ { 20, 100000, 0, 0, 0, 0, 0, 2 } })) << "then the newest: the setpoint";
}

TEST_F(StreamingLoopTest, CountsWriteFailures)
{
  connect();
  writer_succeeds_ = false;
  cycleAt(0ms);
  EXPECT_EQ(loop_.statistics().write_failures, 1u);
  EXPECT_EQ(loop_.statistics().frames_sent, 0u);
  EXPECT_TRUE(log_.contains("could not send")) << log_.all();
}

TEST_F(StreamingLoopTest, WhileTheRobotCannotTakeAFrameCyclesAreSkippedAndNoActionIsLost)
{
  bool robot_ready = true;
  loop_.setRobotReadiness([&] { return robot_ready; });
  connect();
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 0.5, 0, 0, 0, 0, 0 }, 0ms).ok());
  const ReverseFrame speedj{ 20, 500000, 0, 0, 0, 0, 0, 2 };
  EXPECT_EQ(cycleAt(2ms), Frames{ speedj });
  robot_ready = false;
  ASSERT_TRUE(loop_.startTrajectory(3).ok());
  EXPECT_EQ(cycleAt(4ms), Frames{});
  EXPECT_EQ(cycleAt(150ms), Frames{}) << "not even the deadman's frame";
  EXPECT_EQ(loop_.statistics().held_back_cycles, 2u);
  robot_ready = true;
  EXPECT_EQ(cycleAt(152ms), (Frames{ { 200, 1, 3, 0, 0, 0, 0, 3 } })) << "the queued START, not lost";
  ASSERT_TRUE(command(ControlMode::SPEEDJ, { 0.5, 0, 0, 0, 0, 0 }, 153ms).ok());
  robot_ready = false;
  EXPECT_EQ(cycleAt(154ms), Frames{});
  robot_ready = true;
  EXPECT_EQ(cycleAt(300ms), (Frames{ { 20, 0, 0, 0, 0, 0, 0, 2 } }))
      << "a setpoint that aged while held back trips the deadman when sending resumes";
  EXPECT_EQ(loop_.statistics().held_back_cycles, 3u);

  robot_ready = false;
  ASSERT_TRUE(loop_.stopMotion().ok());
  ASSERT_TRUE(loop_.stopProgram().ok());
  EXPECT_EQ(cycleAt(302ms), Frames{}) << "IDLE waits";
  ASSERT_TRUE(loop_.statistics().held_back_cycles == 4u);
  robot_ready = true;
  EXPECT_EQ(cycleAt(304ms), Frames{ IDLE_KEEPALIVE });
  robot_ready = false;
  EXPECT_EQ(cycleAt(306ms), (Frames{ { 100, 0, 0, 0, 0, 0, 0, -2 } })) << "STOPPED goes out to a robot behind";
}

TEST(StreamingLoopThread, RunsAtItsRateAndStopsPromptly)
{
  std::atomic<int> frames{ 0 };
  StreamingConfig config;
  config.keepalive_timeout = 4ms;  // a keepalive every cycle at 1 kHz
  config.control_rate = 1000;
  StreamingLoop loop(
      config, 1ms,  // a robot that reads every millisecond: 1 kHz is allowed
      [&](const ReverseFrame&, uint64_t) { return ++frames > 0; }, [](LogLevel, const std::string&) {});
  loop.setRobotConnected(true, 1);
  loop.start();
  EXPECT_TRUE(loop.isRunning());
  EXPECT_TRUE(waitUntil([&] { return loop.statistics().cycles >= 20; }));
  loop.stop();
  EXPECT_FALSE(loop.isRunning());
  const uint64_t cycles = loop.statistics().cycles;
  EXPECT_GT(frames.load(), 0);
  EXPECT_EQ(loop.statistics().cycles, cycles) << "no cycle after stop()";
  loop.start();
  EXPECT_TRUE(waitUntil([&] { return loop.statistics().cycles > cycles; })) << "it can be started again";
}

TEST(StreamingLoopThread, WithoutARobotTheThreadSleepsUntilOneConnects)
{
  // An idle driver (no robot program connected) in a manager shared with other nodelets: a loop that woke at the
  // control rate for nothing cost most of a per cent of a core.
  std::atomic<int> wake_ups{ 0 };
  std::atomic<int> frames{ 0 };
  StreamingConfig config;
  config.control_rate = 500;
  StreamingLoop loop(
      config, E_SERIES_STEP_TIME, [&](const ReverseFrame&, uint64_t) { return ++frames > 0; },
      [](LogLevel, const std::string&) {});
  loop.setCycleObserver([&](Clock::time_point, Clock::time_point) { ++wake_ups; });
  loop.start();
  // Absences, so the waits can only make this weaker on a slow machine, never fail it: 100 periods at 500 Hz.
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(wake_ups.load(), 0) << "cycles without a robot";
  loop.setRobotConnected(true, 1);
  EXPECT_TRUE(waitUntil([&] { return frames.load() >= 1; })) << "the first frame to the robot that connected";
  // Its cycle was due when the robot connected, not when the thread went to sleep 200 ms before.
  EXPECT_LT(loop.statistics().max_lateness_us, 100000) << "the first cycle counted late by the time slept";
  ASSERT_TRUE(loop.setRealtimeCommand(ControlMode::SERVOJ, Vector6d{ 0.1, 0, 0, 0, 0, 0 }).ok());
  ASSERT_TRUE(waitUntil([&] { return loop.activeMode() == ControlMode::SERVOJ; }));
  loop.setRobotConnected(false, 0);
  EXPECT_TRUE(waitUntil([&] { return loop.activeMode() == ControlMode::UNINITIALIZED; }))
      << "the mode of a robot that left";
  std::this_thread::sleep_for(100ms);  // a pass under way when it left
  const int wake_ups_when_gone = wake_ups.load();
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(wake_ups.load(), wake_ups_when_gone) << "cycles after the robot left";
  const int frames_when_gone = frames.load();
  loop.setRobotConnected(true, 2);
  EXPECT_TRUE(waitUntil([&] { return frames.load() > frames_when_gone; })) << "and it wakes for the next one";
  loop.stop();
}

TEST(SendSchedule, RegularCyclesKeepTheirCadenceWhenWokenSlightlyLate)
{
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start);
  for (int i = 0; i < 10; ++i)
  {
    EXPECT_EQ(schedule.nextRegular(), start + i * 2ms);
    schedule.ranAt(schedule.nextRegular() + 300us, 2ms);  // late, but by less than a period: no drift
  }
}

TEST(SendSchedule, AfterAStallItStartsAgainFromNowWithoutABurst)
{
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start);
  schedule.ranAt(start + 7ms, 2ms);
  EXPECT_EQ(schedule.nextRegular(), start + 9ms);
}

TEST(SendSchedule, NewInputMayGoOneRegularPeriodEarlyAndTakesThatCyclesPlace)
{
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start);
  schedule.ranAt(start, 2ms);  // regular cycle at 0; the next is due at 2 ms
  EXPECT_EQ(schedule.earliestForNewInput(2ms), start);
  schedule.ranAt(start + 500us, 2ms);  // new input at 0.5 ms goes at once
  EXPECT_EQ(schedule.nextRegular(), start + 4ms) << "the early cycle replaced the one due at 2 ms";
  EXPECT_EQ(schedule.earliestForNewInput(2ms), start + 2ms) << "a second input within the period waits";
  EXPECT_EQ(schedule.thirdCycleNotBefore(2ms), start + 2ms);
  // It waits for the next period's early place, a period after the regular cycle, not after the early one: 1.5 ms
  // after the frame it follows, yet never the third within one period.
  schedule.ranAt(start + 2ms, 2ms);
  EXPECT_EQ(schedule.nextRegular(), start + 6ms) << "and takes the place of the one due at 4 ms";
}

TEST(SendSchedule, NoMoreThanTwoFramesInAPeriodAndTheControlRateInTheLongRun)
{
  // Inputs at random times; every cycle runs as early as the schedule allows.
  std::mt19937 random(42);
  std::uniform_int_distribution<int> gap_us(0, 5000);
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start);
  std::vector<Clock::time_point> sends;
  Clock::time_point input = start;
  while (sends.size() < 20000)
  {
    input += std::chrono::microseconds(gap_us(random));
    // Regular cycles that fall due before the input arrives.
    while (schedule.nextRegular() <= input)
    {
      sends.push_back(schedule.nextRegular());
      schedule.ranAt(schedule.nextRegular(), 2ms);
    }
    const Clock::time_point at =
        std::max({ input, schedule.earliestForNewInput(2ms), schedule.thirdCycleNotBefore(2ms) });
    sends.push_back(at);
    schedule.ranAt(at, 2ms);
  }
  for (std::size_t i = 2; i < sends.size(); ++i)
  {
    ASSERT_GE(sends[i] - sends[i - 2], 2ms) << "three frames within one period at send " << i;
  }
  const auto elapsed = sends.back() - sends.front();
  EXPECT_LE(static_cast<double>(sends.size() - 1), elapsed / 2ms + 1.0) << "faster than the control rate";
}

namespace
{
/// Records every frame a loop sends with the cycle that sent it as the schedule saw it (the cycle observer's deadline
/// and wake-up): a thread test then asserts the schedule's decisions, which no load changes, rather than how soon the
/// writer got to take the time.
class CycleRecorder
{
public:
  struct Sent
  {
    ReverseFrame frame;
    /// When the cycle was due (for new input: when the input arrived, or the earliest it was let out).
    Clock::time_point deadline;
    /// When the loop woke for it and decided to run it.
    Clock::time_point cycle;
  };
  /// The frame writer to construct the loop with.
  StreamingLoop::FrameWriter writer()
  {
    return [this](const ReverseFrame& frame, uint64_t) {
      std::lock_guard<std::mutex> lock(mutex_);
      sent_.push_back({ frame, deadline_, cycle_ });
      return true;
    };
  }
  /// Observes @p loop's cycles; before it starts.
  void observe(StreamingLoop& loop)
  {
    loop.setCycleObserver([this](Clock::time_point deadline, Clock::time_point woke) {
      std::lock_guard<std::mutex> lock(mutex_);
      deadline_ = deadline;
      cycle_ = woke;
    });
  }
  std::size_t count() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return sent_.size();
  }
  std::vector<Sent> sent() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return sent_;
  }

private:
  mutable std::mutex mutex_;
  std::vector<Sent> sent_;
  Clock::time_point deadline_;
  Clock::time_point cycle_;
};

/// @p d in whole microseconds, for assertions that print readable numbers.
int64_t microseconds(Clock::duration d)
{
  return std::chrono::duration_cast<std::chrono::microseconds>(d).count();
}

constexpr auto LEAD = 1000us;  // as the streaming loop paces an e-Series robot (robotPacingLead())

/// The frames of a schedule paced by robot steps whose states arrive at @p arrivals, with new input at @p inputs:
/// each cycle runs when due (a regular one at the latest when the robot step that makes it due arrives).
std::vector<Clock::time_point> framesPacedBy(const std::vector<Clock::time_point>& arrivals,
                                             std::vector<Clock::time_point> inputs, Clock::time_point start,
                                             std::chrono::nanoseconds period)
{
  SendSchedule schedule(start);
  std::vector<Clock::time_point> sends;
  std::size_t next_input = 0;
  bool input_waiting = false;
  Clock::time_point input_since;
  const auto runDue = [&](Clock::time_point until) {
    for (;;)
    {
      if (!input_waiting && next_input < inputs.size() && inputs[next_input] <= until)
      {
        input_waiting = true;
        input_since = inputs[next_input++];
      }
      Clock::time_point at = schedule.nextRegular();
      if (input_waiting)
      {
        at = std::min(at, std::max(input_since, schedule.earliestForNewInput(period)));
      }
      at = std::max(at, schedule.thirdCycleNotBefore(period));
      if (at > until)
      {
        return;
      }
      sends.push_back(at);
      schedule.ranAt(at, period);
      input_waiting = false;
    }
  };
  for (const Clock::time_point arrival : arrivals)
  {
    runDue(arrival);
    schedule.alignTo(arrival, period, LEAD);
  }
  return sends;
}

/// How many of @p sends fall in each of the robot's steps (between consecutive @p steps).
std::vector<int> sendsPerRobotStep(const std::vector<Clock::time_point>& sends,
                                   const std::vector<Clock::time_point>& steps)
{
  std::vector<int> counts(steps.size(), 0);
  for (const Clock::time_point send : sends)
  {
    const auto after = std::upper_bound(steps.begin(), steps.end(), send);
    if (after != steps.begin() && after != steps.end())
    {
      ++counts[static_cast<std::size_t>(after - steps.begin()) - 1];
    }
  }
  return counts;
}
}  // namespace

TEST(SendSchedule, PacedByTheRobotEachRobotStepGetsOneFrameWithANewSetpointEveryPcPeriod)
{
  // The robot reads at its steps; their states arrive 100 to 500 us after each step. A publisher on the PC's clock
  // renews the setpoint every 2 ms. Whatever the robot's clock does against the PC's, every robot step gets one frame
  // before it reads.
  const Clock::time_point start = Clock::now();
  std::mt19937 random(7);
  std::uniform_int_distribution<int> delay_us(100, 500);
  for (const auto robot_period : { 1980us, 2000us, 2020us })  // a robot clock 1 % fast, exact, 1 % slow
  {
    std::vector<Clock::time_point> steps;
    std::vector<Clock::time_point> arrivals;
    std::vector<Clock::time_point> inputs;
    for (int k = 1; k <= 3000; ++k)
    {
      steps.push_back(start + k * robot_period);
      arrivals.push_back(steps.back() + std::chrono::microseconds(delay_us(random)));
      inputs.push_back(start + 777us + k * 2ms);
    }
    const auto counts = sendsPerRobotStep(framesPacedBy(arrivals, inputs, start + 2ms, 2ms), steps);
    for (std::size_t k = 10; k + 1 < counts.size(); ++k)
    {
      ASSERT_EQ(counts[k], 1) << "robot step " << k << " with a robot period of " << robot_period.count() << " us";
    }
  }
}

TEST(SendSchedule, OnThePcClockAloneARobotOnePercentSlowGetsTwoFramesInOneStepOfEveryHundred)
{
  // The baseline pacing corrects.
  const Clock::time_point start = Clock::now();
  std::vector<Clock::time_point> steps;
  for (int k = 1; k <= 2000; ++k)
  {
    steps.push_back(start + k * 2020us);
  }
  SendSchedule schedule(start + 2ms);
  std::vector<Clock::time_point> sends;
  while (schedule.nextRegular() <= steps.back())
  {
    sends.push_back(schedule.nextRegular());
    schedule.ranAt(schedule.nextRegular(), 2ms);
  }
  const auto counts = sendsPerRobotStep(sends, steps);
  // 2000 robot steps of 2.02 ms against frames every 2 ms: 20 frames too many, each a step with two.
  const auto doubled = std::count(counts.begin(), counts.end(), 2);
  EXPECT_GE(doubled, 19) << "steps with a second frame, which queues";
  EXPECT_LE(doubled, 20);
}

TEST(SendSchedule, TheLeadIsHalfAPeriod)
{
  EXPECT_EQ(robotPacingLead(E_SERIES_STEP_TIME), 1000us);
  EXPECT_EQ(robotPacingLead(CB3_STEP_TIME), 4000us);
  EXPECT_EQ(robotPacingLead(1ms), 500us);
  EXPECT_EQ(LEAD, robotPacingLead(E_SERIES_STEP_TIME));
}

TEST(SendSchedule, PacedCyclesRunALeadBeforeTheRobotsNextStepAndNewInputWaitsForTheNextStep)
{
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start + 1200us);
  EXPECT_FALSE(schedule.paced());
  schedule.alignTo(start + 300us, 2ms, LEAD);
  EXPECT_TRUE(schedule.paced());
  // Of 1.3 ms + n periods (the robot's next step at 2.3 ms, less the lead), the nearest to where the cycle was.
  EXPECT_EQ(schedule.nextRegular(), start + 1300us);
  schedule.ranAt(start + 1300us, 2ms);
  EXPECT_EQ(schedule.nextRegular(), start + 3300us);
  EXPECT_EQ(schedule.earliestForNewInput(2ms), start + 2300us) << "new input waits for the robot's next step";
  schedule.alignTo(start + 2300us, 2ms, LEAD);
  EXPECT_EQ(schedule.nextRegular(), start + 3300us);
  schedule.ranAt(start + 2500us, 2ms);  // new input at 2.5 ms takes the place of the cycle due at 3.3 ms
  EXPECT_EQ(schedule.nextRegular(), start + 5300us);
  EXPECT_EQ(schedule.earliestForNewInput(2ms), start + 4300us) << "no second frame in this robot step";
  schedule.alignTo(start + 4300us, 2ms, LEAD);
  EXPECT_EQ(schedule.nextRegular(), start + 5300us) << "the next step's cycle, not this one's";
  schedule.alignTo(start + 4400us, 2ms, LEAD);  // a state 100 us late: a fifth of it
  EXPECT_EQ(schedule.nextRegular(), start + 5320us);
  schedule.ranAt(start + 5320us, 2ms);
  schedule.ranAt(start + 7320us, 2ms);
  EXPECT_TRUE(schedule.paced());
  schedule.ranAt(start + 9320us, 2ms);  // more than two periods without a robot step
  EXPECT_FALSE(schedule.paced()) << "the PC clock alone";
  EXPECT_EQ(schedule.earliestForNewInput(2ms), schedule.nextRegular() - 2ms);
}

TEST(SendSchedule, ALateRegularCycleAndTwoInputsAfterItAreNotThreeFramesInAPeriod)
{
  const Clock::time_point start = Clock::now();
  SendSchedule schedule(start);
  EXPECT_EQ(schedule.thirdCycleNotBefore(2ms), Clock::time_point::min()) << "nothing ran yet";
  // The regular cycle due at start runs 1.5 ms late; input comes at once and may go (its early place is open).
  schedule.ranAt(start + 1500us, 2ms);
  EXPECT_LE(schedule.earliestForNewInput(2ms), start + 1600us);
  schedule.ranAt(start + 1600us, 2ms);
  // More input at 2.1 ms: the early place of the next period is open from 2 ms, yet a frame then would be the third
  // within 2 ms of the late one. It waits until 3.5 ms.
  EXPECT_LE(schedule.earliestForNewInput(2ms), start + 2100us);
  EXPECT_EQ(schedule.thirdCycleNotBefore(2ms), start + 3500us);
  const Clock::time_point at =
      std::max({ start + 2100us, schedule.earliestForNewInput(2ms), schedule.thirdCycleNotBefore(2ms) });
  EXPECT_EQ(at, start + 3500us);
}

TEST(StreamingLoopThread, NewInputGoesOutAtOnceButOnlyOnceEarlyPerPeriod)
{
  CycleRecorder recorder;
  const StreamingConfig config = slowestRateConfig();  // cycles a long period apart: a frame sooner was sent early
  StreamingLoop loop(config, E_SERIES_STEP_TIME, recorder.writer(), [](LogLevel, const std::string&) {});
  recorder.observe(loop);
  loop.setRobotConnected(true, 1);
  loop.start();
  ASSERT_TRUE(waitUntil([&] { return recorder.count() == 1; }, 5s)) << "the first regular cycle (an IDLE keepalive)";

  for (int i = 0; i < 5; ++i)
  {
    ASSERT_TRUE(loop.setRealtimeCommand(ControlMode::SERVOJ, Vector6d{ 0.1 * i, 0, 0, 0, 0, 0 }).ok());
  }
  const Clock::time_point commanded = Clock::now();
  ASSERT_TRUE(waitUntil([&] { return recorder.count() >= 3; }, 5s));
  loop.stop();
  const std::vector<CycleRecorder::Sent> sent = recorder.sent();
  EXPECT_EQ(sent[1].frame[7], static_cast<int32_t>(ControlMode::SERVOJ));
  // Its cycle was due when the command arrived, not with the regular cycle a period after the keepalive.
  EXPECT_LE(sent[1].deadline, commanded) << "the command waited for the regular cycle";
  // The four commands after the first arrived within the period of the first one's early frame: none has an early
  // frame of its own. Whichever cycle goes next (the next period's early place, or the regular cycle after it when the
  // early frame took all five) streams the latest, and it is not the third frame within one period
  // (SendSchedule::thirdCycleNotBefore()).
  EXPECT_EQ(sent[2].frame[7], static_cast<int32_t>(ControlMode::SERVOJ));
  EXPECT_EQ(sent[2].frame[1], static_cast<int32_t>(std::lround(0.4 * MULT_JOINTSTATE))) << "the latest command";
  EXPECT_GE(microseconds(sent[2].cycle - sent[0].cycle), microseconds(SLOWEST_PERIOD))
      << "a superseded command got an early frame";
}

TEST(StreamingLoopThread, TheRobotsStepsMoveTheRegularCyclesOntoThem)
{
  CycleRecorder recorder;
  const StreamingConfig config = slowestRateConfig();  // a long PC period: a cycle soon after a step is the robot's
  StreamingLoop loop(config, E_SERIES_STEP_TIME, recorder.writer(), [](LogLevel, const std::string&) {});
  recorder.observe(loop);
  loop.setRobotConnected(true, 1);
  // A setpoint streams a frame every cycle (an IDLE keepalive would not).
  ASSERT_TRUE(loop.setRealtimeCommand(ControlMode::SERVOJ, Vector6d{ 0.1, 0, 0, 0, 0, 0 }).ok());
  loop.start();
  ASSERT_TRUE(waitUntil([&] { return recorder.count() == 1; }, 5s)) << "the first regular cycle";
  // A robot step a fifth of a period after the first cycle was due: on the PC clock the cycles stay four fifths of a
  // period after each step; paced, they move to a lead (robotPacingLead()) before the robot's next step, and every
  // regular cycle after that keeps that phase, whenever this thread gets to report the next step.
  const auto paced_after_step = SLOWEST_PERIOD - robotPacingLead(SLOWEST_PERIOD);
  const Clock::time_point robot_step = recorder.sent().front().deadline + SLOWEST_PERIOD / 5;
  std::this_thread::sleep_until(robot_step);
  for (int k = 0; k < 3; ++k)
  {
    const Clock::time_point step_k = robot_step + k * SLOWEST_PERIOD;
    const std::size_t before = recorder.count();
    ASSERT_TRUE(loop.onRobotStep(step_k)) << "a robot is connected";
    ASSERT_TRUE(waitUntil([&] { return recorder.count() > before; }, 5s));
    // How far the cycle's deadline is from the phase the step asks for, modulo a period: the step's own cycle, or a
    // later one if this thread was slow.
    const auto phase_error =
        ((recorder.sent().back().deadline - step_k - paced_after_step) % SLOWEST_PERIOD + SLOWEST_PERIOD) %
        SLOWEST_PERIOD;
    EXPECT_LT(microseconds(std::min(phase_error, SLOWEST_PERIOD - phase_error)), microseconds(SLOWEST_PERIOD / 100))
        << "robot step " << k << ": the cycle is not on the robot's phase";
    std::this_thread::sleep_until(step_k + SLOWEST_PERIOD);
  }
  loop.stop();
  EXPECT_EQ(loop.statistics().robot_steps, 3u);
}

TEST(StreamingLoopThread, NewInputGoesOutAtOnceWhileOtherThreadsUseTheInputs)
{
  // Another caller (a settings read, a second publisher) holding the inputs at the moment the loop wakes for a
  // command must not make that command wait for the next regular cycle.
  CycleRecorder recorder;
  const StreamingConfig config = slowestRateConfig();  // regular cycles a long period apart
  StreamingLoop loop(config, E_SERIES_STEP_TIME, recorder.writer(), [](LogLevel, const std::string&) {});
  recorder.observe(loop);
  loop.setRobotConnected(true, 1);
  loop.start();
  std::atomic<bool> reading{ true };
  std::thread reader([&] {
    while (reading)
    {
      (void)loop.config();
      (void)loop.robotConnected();
    }
  });
  constexpr int ROUNDS = 6;
  std::vector<CycleRecorder::Sent> early_frames;
  std::vector<Clock::time_point> given;
  for (int round = 0; round < ROUNDS; ++round)
  {
    // Right after a regular cycle (the first, or the one a period after the last early frame): the next is a period
    // away, so a command that waits for it is easy to tell from one sent early.
    const std::size_t before = recorder.count();
    ASSERT_TRUE(waitUntil([&] { return recorder.count() > before; }, 5s)) << "round " << round;
    const std::size_t sent_before = recorder.count();
    ASSERT_TRUE(loop.setRealtimeCommand(ControlMode::SERVOJ, Vector6d{ 0.01 * (round + 1), 0, 0, 0, 0, 0 }).ok());
    given.push_back(Clock::now());
    ASSERT_TRUE(waitUntil([&] { return recorder.count() > sent_before; }, 5s)) << "round " << round;
    early_frames.push_back(recorder.sent()[sent_before]);
  }
  reading = false;
  reader.join();
  loop.stop();
  for (int round = 0; round < ROUNDS; ++round)
  {
    // The cycle was due when the command arrived (before the call returned), not at the next regular cycle.
    EXPECT_LE(early_frames[round].deadline, given[round])
        << "round " << round << ": the command waited for the regular cycle";
    EXPECT_EQ(early_frames[round].frame[7], static_cast<int32_t>(ControlMode::SERVOJ)) << "round " << round;
    EXPECT_EQ(early_frames[round].frame[1], (round + 1) * 10000) << "round " << round << ": not the command just given";
  }
}

TEST(StreamingLoopThread, InputFromSeveralThreadsWhileTheLoopRunsIsSentWhole)
{
  // For the sanitizers above all: cycles run on the loop thread and on the input threads, never at the same time.
  std::atomic<bool> in_cycle{ false };
  std::atomic<int> overlaps{ 0 };
  std::atomic<uint64_t> written{ 0 };
  std::mutex mutex;
  std::vector<int32_t> modes;
  StreamingConfig config;
  config.control_rate = 1000;
  StreamingLoop loop(
      config, 1ms,
      [&](const ReverseFrame& frame, uint64_t) {
        if (in_cycle.exchange(true))
        {
          ++overlaps;
        }
        {
          std::lock_guard<std::mutex> lock(mutex);
          modes.push_back(frame[7]);
        }
        ++written;
        in_cycle = false;
        return true;
      },
      [](LogLevel, const std::string&) {});
  loop.setRobotConnected(true, 1);
  loop.start();
  std::vector<std::thread> inputs;
  for (int t = 0; t < 3; ++t)
  {
    inputs.emplace_back([&loop, t] {
      for (int i = 0; i < 2000; ++i)
      {
        if (t == 2 && i % 100 == 0)
        {
          (void)loop.stopMotion();
        }
        else
        {
          (void)loop.setRealtimeCommand(t == 0 ? ControlMode::SERVOJ : ControlMode::SPEEDJ,
                                        Vector6d{ 0.001 * i, 0, 0, 0, 0, 0 });
        }
      }
    });
  }
  for (std::thread& input : inputs)
  {
    input.join();
  }
  ASSERT_TRUE(waitUntil([&] { return loop.statistics().cycles > 10; }));
  loop.stop();
  EXPECT_EQ(overlaps.load(), 0) << "two threads were in a cycle at once";
  EXPECT_EQ(loop.statistics().frames_sent, written.load());
  std::lock_guard<std::mutex> lock(mutex);
  for (const int32_t mode : modes)
  {
    EXPECT_TRUE(mode == static_cast<int32_t>(ControlMode::SERVOJ) ||
                mode == static_cast<int32_t>(ControlMode::SPEEDJ) || mode == static_cast<int32_t>(ControlMode::IDLE))
        << "unexpected mode " << mode;
  }
}

TEST(StreamingLoopThread, ActionsFromFourThreadsKeepTheRateCap)
{
  // Four service callers as fast as they can: the robot still never gets three frames within one period, and no
  // more frames in all than the control rate allows (the cap is an upper bound, so a loaded machine cannot break it).
  CycleRecorder recorder;
  StreamingConfig config;  // 500 Hz
  StreamingLoop loop(config, E_SERIES_STEP_TIME, recorder.writer(), [](LogLevel, const std::string&) {});
  recorder.observe(loop);
  loop.setRobotConnected(true, 1);
  loop.start();
  const auto start = Clock::now();
  std::atomic<uint64_t> accepted{ 0 };
  std::vector<std::thread> callers;
  for (int t = 0; t < 4; ++t)
  {
    callers.emplace_back([&loop, &accepted, start, t] {
      for (int i = 0; Clock::now() - start < 500ms; ++i)
      {
        const Status status = t % 2 == 0 ? loop.setFreedrive(i % 2 == 0) : loop.stopMotion();
        accepted += status.ok() ? 1 : 0;
      }
    });
  }
  for (std::thread& caller : callers)
  {
    caller.join();
  }
  loop.stop();
  const auto elapsed = Clock::now() - start;
  const std::chrono::nanoseconds period(2000000);
  const std::vector<CycleRecorder::Sent> sent = recorder.sent();
  EXPECT_GT(accepted.load(), 0u);
  EXPECT_LE(static_cast<double>(sent.size()), static_cast<double>(elapsed / period) + 2.0)
      << sent.size() << " frames in " << std::chrono::duration<double>(elapsed).count() << " s";
  // Three frames within a period, as the loop decided to run their cycles (how late the writes then went out is the
  // machine's, not the schedule's).
  std::size_t three_in_a_period = 0;
  for (std::size_t i = 2; i < sent.size(); ++i)
  {
    three_in_a_period += sent[i].cycle - sent[i - 2].cycle < period ? 1 : 0;
  }
  EXPECT_EQ(three_in_a_period, 0u) << "of " << sent.size() << " frames";
}

TEST(StreamingLoopSettings, SettingsThatWouldMakeTheRobotHaltAreRefusedWithTheNumbers)
{
  StreamingConfig config;
  config.control_rate = 1.0;  // a frame a second against a 20 ms read timeout
  Status status = validateStreamingConfig(config, E_SERIES_STEP_TIME);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("robot_receive_timeout_ms 20 is not well above the control period (1000 ms at 1 Hz)"),
            std::string::npos)
      << status.reason();
  EXPECT_NE(status.reason().find("use a control_rate of at least 15 Hz"), std::string::npos) << status.reason();
  // Three periods asked for, but the robot gets at most 200 ms in realtime modes: it would still halt.
  config.robot_receive_timeout = 3000ms;
  status = validateStreamingConfig(config, E_SERIES_STEP_TIME);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("robot_receive_timeout_ms 3000 reaches the robot as 200 ms (realtime read timeouts "
                                 "are clamped to [2, 200] ms), which is not well above the control period"),
            std::string::npos)
      << status.reason();
  config.control_rate = 14.9;
  config.robot_receive_timeout = 200ms;
  EXPECT_FALSE(validateStreamingConfig(config, E_SERIES_STEP_TIME).ok()) << "three periods exceed 200 ms";
  config.control_rate = 15.0;
  EXPECT_TRUE(validateStreamingConfig(config, E_SERIES_STEP_TIME).ok()) << "the slowest rate: 200 ms, three periods";
  config.robot_receive_timeout = 199ms;
  EXPECT_FALSE(validateStreamingConfig(config, E_SERIES_STEP_TIME).ok());
  config.robot_receive_timeout = 100000ms;
  EXPECT_TRUE(validateStreamingConfig(config, E_SERIES_STEP_TIME).ok()) << "clamped to 200 ms, still enough";
  EXPECT_FALSE(validateStreamingConfig(StreamingConfig{}, 0ms).ok()) << "no step time";

  config = StreamingConfig{};
  config.control_rate = 1000.0;  // to a robot that reads every 2 ms
  status = validateStreamingConfig(config, E_SERIES_STEP_TIME);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("control_rate 1000 Hz is faster than the robot reads"), std::string::npos)
      << status.reason();
  config.control_rate = 500.0;  // the e-Series rate, to a CB3
  EXPECT_FALSE(validateStreamingConfig(config, CB3_STEP_TIME).ok());

  // What the shipped configurations use, and the edges.
  config = StreamingConfig{};
  EXPECT_TRUE(validateStreamingConfig(config, E_SERIES_STEP_TIME).ok()) << "500 Hz, 20 ms";
  config.control_rate = 125.0;
  config.robot_receive_timeout = 40ms;
  EXPECT_TRUE(validateStreamingConfig(config, CB3_STEP_TIME).ok()) << "125 Hz, 40 ms";
  config.robot_receive_timeout = 24ms;
  EXPECT_TRUE(validateStreamingConfig(config, CB3_STEP_TIME).ok()) << "exactly three periods";
  config.robot_receive_timeout = 23ms;
  EXPECT_FALSE(validateStreamingConfig(config, CB3_STEP_TIME).ok());
  config.robot_receive_timeout = 0ms;
  status = validateStreamingConfig(config, CB3_STEP_TIME);
  EXPECT_FALSE(status.ok()) << "0 does not block in realtime modes: the robot gets one step, 8 ms";
  EXPECT_NE(status.reason().find("robot_receive_timeout_ms 0 reaches the robot as 8 ms"), std::string::npos)
      << status.reason();
  EXPECT_NE(status.reason().find("use at least 24 ms or a higher control_rate"), std::string::npos) << status.reason();

  StreamingLoop loop(
      StreamingConfig{}, E_SERIES_STEP_TIME, [](const ReverseFrame&, uint64_t) { return true; },
      [](LogLevel, const std::string&) {});
  StreamingConfig too_fast;
  too_fast.control_rate = 1000.0;
  EXPECT_FALSE(loop.setConfig(too_fast).ok());
  EXPECT_EQ(loop.config().control_rate, 500.0) << "a refused config leaves the old one";
}

TEST(StreamingLoopConstruction, RefusesInvalidSettings)
{
  const auto writer = [](const ReverseFrame&, uint64_t) { return true; };
  StreamingConfig config;
  config.control_rate = 0;
  EXPECT_THROW(StreamingLoop(config, E_SERIES_STEP_TIME, writer), std::invalid_argument);
  EXPECT_THROW(StreamingLoop(StreamingConfig{}, 0ms, writer), std::invalid_argument);
  EXPECT_THROW(StreamingLoop(StreamingConfig{}, E_SERIES_STEP_TIME, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
