// Tests of the frame chooser alone: which frame each cycle sends, from given inputs at given times, with no thread,
// lock or socket in between.

#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <random>

#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/streaming/frame_chooser.h"
#include "ur_reverse_interface/core/streaming/streaming_config.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = FrameChooser::Clock;

const Vector6d POSITIONS{ 0.1, -0.2, 0.3, -0.4, 0.5, -0.6 };

class FrameChooserTest : public ::testing::Test
{
protected:
  FrameChoice chooseAt(std::chrono::milliseconds at)
  {
    FrameChoice choice = chooser_.choose(inputs_, t0_ + at);
    inputs_.action.reset();  // the loop takes each action off its queue once
    if (choice.send)
    {
      // What makes it a CheckedFrame, which the reverse interface sends without checking again.
      const Status valid = validateReverseFrame(choice.frame, E_SERIES_STEP_TIME);
      EXPECT_TRUE(valid.ok()) << valid.reason();
      EXPECT_EQ(choice.frame.stepTime(), E_SERIES_STEP_TIME);
    }
    return choice;
  }

  void setSetpoint(ControlMode mode, const Vector6d& values, std::chrono::milliseconds at)
  {
    inputs_.setpoint.mode = mode;
    ASSERT_TRUE(buildMotionFrame(mode, values, 0, inputs_.setpoint.frame).ok());
    inputs_.setpoint.received = t0_ + at;
    inputs_.setpoint.sequence = ++sequence_;
  }

  void queueAction(const ReverseFrame& frame, ControlMode resulting_mode)
  {
    inputs_.action = StreamingAction{ frame, resulting_mode, ++sequence_ };
  }

  static ReverseFrame motionFrame(ControlMode mode, const Vector6d& values, int32_t timeout_ms)
  {
    ReverseFrame frame;
    EXPECT_TRUE(buildMotionFrame(mode, values, timeout_ms, frame).ok());
    return frame;
  }

  static ReverseFrame trajectoryFrame(TrajectoryControlMessage message, int32_t point_count)
  {
    ReverseFrame frame;
    EXPECT_TRUE(buildTrajectoryControlFrame(message, point_count, 200, frame).ok());
    return frame;
  }

  const Clock::time_point t0_ = Clock::time_point{} + 1h;
  FrameChooser chooser_{ E_SERIES_STEP_TIME };
  CycleInputs inputs_;
  uint64_t sequence_ = 0;
};

TEST_F(FrameChooserTest, KeepsAnIdleRobotAliveEveryQuarterOfTheKeepaliveTimeout)
{
  inputs_.config.keepalive_timeout = 200ms;
  const FrameChoice first = chooseAt(0ms);
  ASSERT_TRUE(first.send);
  EXPECT_EQ(first.frame.fields(), buildIdleFrame(200));
  EXPECT_EQ(first.mode, ControlMode::IDLE);
  EXPECT_EQ(chooser_.lastMode(), ControlMode::IDLE);
  EXPECT_FALSE(chooseAt(2ms).send);
  EXPECT_FALSE(chooseAt(49ms).send);
  EXPECT_TRUE(chooseAt(50ms).send);
  EXPECT_FALSE(chooseAt(52ms).send);

  inputs_.config.keepalive_timeout = BLOCKING_READ;  // a blocking robot read: once a second
  EXPECT_FALSE(chooseAt(999ms).send);
  const FrameChoice blocking = chooseAt(1050ms);
  ASSERT_TRUE(blocking.send);
  EXPECT_EQ(blocking.frame.fields(), buildIdleFrame(0));
}

TEST_F(FrameChooserTest, StreamsTheSetpointWithTheRealtimeReadTimeoutEveryCycle)
{
  inputs_.config.robot_receive_timeout = 1ms;  // raised to the step time, as doc/protocol.md says
  setSetpoint(ControlMode::SERVOJ, POSITIONS, 0ms);
  for (const auto at : { 0ms, 2ms, 4ms })
  {
    const FrameChoice choice = chooseAt(at);
    ASSERT_TRUE(choice.send);
    EXPECT_EQ(choice.frame.fields(), motionFrame(ControlMode::SERVOJ, POSITIONS, 2));
    EXPECT_FALSE(choice.deadman_tripped);
  }
}

TEST_F(FrameChooserTest, AnActionGoesBeforeANewerSetpointWhichFollowsInTheNextCycle)
{
  const ReverseFrame start = trajectoryFrame(TrajectoryControlMessage::START, 3);
  queueAction(start, ControlMode::FORWARD);
  setSetpoint(ControlMode::SPEEDJ, POSITIONS, 0ms);
  inputs_.outstanding_trajectories = 1;
  const FrameChoice action = chooseAt(0ms);
  EXPECT_EQ(action.frame.fields(), start);
  EXPECT_EQ(action.mode, ControlMode::FORWARD);
  EXPECT_EQ(chooseAt(2ms).frame.fields(), motionFrame(ControlMode::SPEEDJ, POSITIONS, 20));
}

TEST_F(FrameChooserTest, ASetpointOlderThanTheLastActionIsNotSentAgain)
{
  setSetpoint(ControlMode::SPEEDJ, POSITIONS, 0ms);
  EXPECT_EQ(chooseAt(0ms).mode, ControlMode::SPEEDJ);
  queueAction(buildIdleFrame(200), ControlMode::IDLE);
  EXPECT_EQ(chooseAt(2ms).frame.fields(), buildIdleFrame(200));
  EXPECT_FALSE(chooseAt(4ms).send);  // no SPEEDJ again: the stop came after it
  EXPECT_TRUE(chooseAt(52ms).send);
  EXPECT_EQ(chooser_.lastMode(), ControlMode::IDLE);
}

TEST_F(FrameChooserTest, TheDeadmanSendsZeroVelocityOnceThenIdle)
{
  inputs_.config.command_timeout = 100ms;
  setSetpoint(ControlMode::SPEEDL, POSITIONS, 0ms);
  EXPECT_FALSE(chooseAt(100ms).deadman_tripped);  // exactly the timeout is still fresh
  const FrameChoice tripped = chooseAt(101ms);
  ASSERT_TRUE(tripped.send);
  EXPECT_TRUE(tripped.deadman_tripped);
  EXPECT_EQ(tripped.mode, ControlMode::SPEEDL);
  EXPECT_EQ(tripped.frame.fields(), motionFrame(ControlMode::SPEEDL, Vector6d{}, 20));
  const FrameChoice after = chooseAt(103ms);
  EXPECT_FALSE(after.deadman_tripped);
  EXPECT_EQ(after.frame.fields(), buildIdleFrame(200));
  EXPECT_FALSE(chooseAt(105ms).send);
}

TEST_F(FrameChooserTest, TheDeadmanHoldsTheLastPositionInPositionModes)
{
  for (const ControlMode mode : { ControlMode::SERVOJ, ControlMode::POSE })
  {
    chooser_.reset();
    setSetpoint(mode, POSITIONS, 0ms);
    const FrameChoice tripped = chooseAt(200ms);
    EXPECT_TRUE(tripped.deadman_tripped) << toString(mode);
    EXPECT_EQ(tripped.frame.fields(), motionFrame(mode, POSITIONS, 20)) << toString(mode);
  }
}

TEST_F(FrameChooserTest, ForwardIsKeptAliveWhileATrajectoryIsOutstandingThenIdle)
{
  queueAction(trajectoryFrame(TrajectoryControlMessage::START, 2), ControlMode::FORWARD);
  inputs_.outstanding_trajectories = 1;
  chooseAt(0ms);
  EXPECT_FALSE(chooseAt(2ms).send);
  EXPECT_EQ(chooseAt(50ms).frame.fields(), trajectoryFrame(TrajectoryControlMessage::NOOP, 0));
  inputs_.outstanding_trajectories = 0;  // the result came back
  const FrameChoice idle = chooseAt(52ms);
  ASSERT_TRUE(idle.send);  // a change of mode is said at once, not at the next keepalive
  EXPECT_EQ(idle.frame.fields(), buildIdleFrame(200));
}

TEST_F(FrameChooserTest, FreedriveIsKeptAliveWithItsNoopEveryQuarterOfTheKeepaliveTimeout)
{
  ReverseFrame start;
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::START, 200, start).ok());
  ReverseFrame noop;
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::NOOP, 200, noop).ok());
  queueAction(start, ControlMode::FREEDRIVE);
  EXPECT_EQ(chooseAt(0ms).frame.fields(), start);
  EXPECT_FALSE(chooseAt(2ms).send);
  EXPECT_FALSE(chooseAt(48ms).send);
  EXPECT_EQ(chooseAt(50ms).frame.fields(), noop);
  EXPECT_FALSE(chooseAt(52ms).send);
  EXPECT_EQ(chooseAt(100ms).frame.fields(), noop);
  EXPECT_EQ(chooser_.lastMode(), ControlMode::FREEDRIVE);
}

TEST_F(FrameChooserTest, TheDeadmanLeavesTheModeAnEarlierActionSetForIdle)
{
  ReverseFrame start;
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::START, 200, start).ok());
  queueAction(start, ControlMode::FREEDRIVE);
  chooseAt(0ms);
  setSetpoint(ControlMode::SPEEDJ, POSITIONS, 2ms);
  EXPECT_EQ(chooseAt(2ms).mode, ControlMode::SPEEDJ);
  EXPECT_TRUE(chooseAt(200ms).deadman_tripped);
  const FrameChoice after = chooseAt(202ms);
  ASSERT_TRUE(after.send);
  EXPECT_EQ(after.frame.fields(), buildIdleFrame(200))
      << "IDLE after the deadman, not the FREEDRIVE keepalive of before";
}

TEST_F(FrameChooserTest, NothingFollowsStopped)
{
  setSetpoint(ControlMode::SPEEDJ, POSITIONS, 0ms);
  chooseAt(0ms);
  queueAction(buildStoppedFrame(), ControlMode::STOPPED);
  const FrameChoice stopped = chooseAt(2ms);
  EXPECT_EQ(stopped.mode, ControlMode::STOPPED);
  EXPECT_EQ(stopped.frame.fields(), buildStoppedFrame());
  for (const auto at : { 4ms, 60ms, 2000ms })
  {
    EXPECT_FALSE(chooseAt(at).send);
  }
}

TEST_F(FrameChooserTest, AfterAResetItStartsFromIdleWithNothingSent)
{
  queueAction(buildStoppedFrame(), ControlMode::STOPPED);
  chooseAt(0ms);
  chooser_.reset();
  EXPECT_EQ(chooser_.lastMode(), ControlMode::UNINITIALIZED);
  const FrameChoice first = chooseAt(2ms);
  ASSERT_TRUE(first.send);
  EXPECT_EQ(first.frame.fields(), buildIdleFrame(200));
  EXPECT_FALSE(chooseAt(4ms).send) << "an IDLE keepalive, then the next one a quarter of the timeout later";
}

TEST_F(FrameChooserTest, AfterAResetTheLastActionNoLongerHidesAnOlderSetpoint)
{
  sequence_ = 100;
  queueAction(buildIdleFrame(200), ControlMode::IDLE);  // input number 101
  chooseAt(0ms);
  chooser_.reset();  // the loop's input numbers start again low on a new connection in this test
  setSetpoint(ControlMode::SPEEDJ, POSITIONS, 2ms);
  inputs_.setpoint.sequence = 5;
  const FrameChoice streamed = chooseAt(2ms);
  ASSERT_TRUE(streamed.send);
  EXPECT_EQ(streamed.mode, ControlMode::SPEEDJ) << "the action before the reset is forgotten";
}

TEST(FrameChooserInvariant, EveryFrameItChoosesPassesTheProtocolCheckOnBothGenerations)
{
  // Random inputs as StreamingLoop gives them (settings validateStreamingConfig passed, setpoints and actions from the
  // builders with the loop's read timeouts, any timing, STOPPED and reconnects): every frame chosen must pass the check
  // the reverse interface no longer makes, and none is refused. The counts show the paths were taken.
  std::mt19937 random(20261221);
  const std::vector<ControlMode> realtime = { ControlMode::SERVOJ, ControlMode::SPEEDJ, ControlMode::SPEEDL,
                                              ControlMode::POSE };
  const auto anyTimeout = [&]() {
    switch (random() % 5)
    {
      case 0:
        return std::chrono::milliseconds(0);
      case 1:
        return std::chrono::milliseconds(1 + random() % 8);  // at or below a step
      case 2:
        return std::chrono::milliseconds(200 + random() % 100000);  // beyond the realtime clamp
      case 3:
        return std::chrono::milliseconds(std::numeric_limits<int32_t>::max());
      default:
        return std::chrono::milliseconds(random() % 200);
    }
  };
  for (const std::chrono::milliseconds step_time : { E_SERIES_STEP_TIME, CB3_STEP_TIME })
  {
    FrameChooser chooser(step_time);
    CycleInputs inputs;
    inputs.config.control_rate = 1000.0 / static_cast<double>(step_time.count());
    inputs.config.robot_receive_timeout = 5 * step_time;
    ASSERT_TRUE(validateStreamingConfig(inputs.config, step_time).ok());
    uint64_t sequence = 0;
    auto now = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
    int sent = 0;
    int accepted_settings = 0;
    int deadman_trips = 0;
    std::map<int32_t, int> keepalives;  // by mode, for frames that are no action and no setpoint
    for (int cycle = 0; cycle < 40000; ++cycle)
    {
      if (random() % 200 == 0)
      {
        StreamingConfig config = inputs.config;
        config.robot_receive_timeout = anyTimeout();
        config.keepalive_timeout = anyTimeout();
        config.command_timeout = std::chrono::milliseconds(1 + random() % 300);
        if (validateStreamingConfig(config, step_time).ok())
        {
          inputs.config = config;
          ++accepted_settings;
        }
      }
      const auto keepalive = [&](ControlMode mode) {
        return validReadTimeout(mode, inputs.config.keepalive_timeout, step_time);
      };
      inputs.action.reset();
      bool expect_keepalive = true;
      const unsigned event = random() % 100;
      if (event < 25)
      {
        const ControlMode mode = realtime[random() % realtime.size()];
        Vector6d values;
        for (double& value : values)
        {
          value = std::uniform_real_distribution<double>(-2147.0, 2147.0)(random);
        }
        inputs.setpoint.mode = mode;
        ASSERT_TRUE(buildMotionFrame(mode, values, 0, inputs.setpoint.frame).ok());
        inputs.setpoint.received = now;
        inputs.setpoint.sequence = ++sequence;
      }
      else if (event < 31)
      {
        ReverseFrame frame;
        ControlMode resulting = ControlMode::IDLE;
        switch (random() % 7)
        {
          case 0:
            ASSERT_TRUE(buildTrajectoryControlFrame(TrajectoryControlMessage::START, 1 + random() % 100,
                                                    keepalive(ControlMode::FORWARD), frame)
                            .ok());
            resulting = ControlMode::FORWARD;
            ++inputs.outstanding_trajectories;
            break;
          case 1:
            ASSERT_TRUE(
                buildTrajectoryControlFrame(TrajectoryControlMessage::CANCEL, 0, keepalive(ControlMode::FORWARD), frame)
                    .ok());
            resulting = ControlMode::FORWARD;
            break;
          case 2:
            ASSERT_TRUE(
                buildFreedriveFrame(FreedriveControlMessage::START, keepalive(ControlMode::FREEDRIVE), frame).ok());
            resulting = ControlMode::FREEDRIVE;
            break;
          case 3:
            ASSERT_TRUE(
                buildFreedriveFrame(FreedriveControlMessage::STOP, keepalive(ControlMode::FREEDRIVE), frame).ok());
            break;
          case 4:
            if (random() % 20 == 0)
            {
              frame = buildStoppedFrame();
              resulting = ControlMode::STOPPED;
              break;
            }
            [[fallthrough]];
          default:
            frame = buildIdleFrame(keepalive(ControlMode::IDLE));
            break;
        }
        inputs.action = StreamingAction{ frame, resulting, ++sequence };
        expect_keepalive = false;
      }
      else if (event < 35 && inputs.outstanding_trajectories > 0)
      {
        --inputs.outstanding_trajectories;
      }
      else if (event == 35 && random() % 10 == 0)
      {
        chooser.reset();  // a new robot connection: the loop clears its inputs as well
        inputs.setpoint = StreamingSetpoint{};
        inputs.outstanding_trajectories = 0;
      }
      now += std::chrono::microseconds(random() % 50000);
      const uint64_t setpoint_before = inputs.setpoint.sequence;
      const FrameChoice choice = chooser.choose(inputs, now);
      ASSERT_TRUE(choice.refused.empty()) << "cycle " << cycle << ": " << choice.refused;
      if (!choice.send)
      {
        continue;
      }
      ++sent;
      const Status valid = validateReverseFrame(choice.frame, step_time);
      ASSERT_TRUE(valid.ok()) << "cycle " << cycle << ": " << valid.reason();
      ASSERT_EQ(choice.frame.stepTime(), step_time);
      deadman_trips += choice.deadman_tripped ? 1 : 0;
      if (expect_keepalive && !isRealtimeMode(choice.mode) && setpoint_before == inputs.setpoint.sequence)
      {
        ++keepalives[choice.frame[FRAME_CONTROL_MODE_INDEX]];
      }
    }
    EXPECT_GT(sent, 10000) << "the inputs hardly made the chooser send";
    EXPECT_GT(accepted_settings, 20) << "the settings hardly changed";
    EXPECT_GT(deadman_trips, 100);
    EXPECT_GT(keepalives[static_cast<int32_t>(ControlMode::IDLE)], 100);
    EXPECT_GT(keepalives[static_cast<int32_t>(ControlMode::FORWARD)], 10);
    EXPECT_GT(keepalives[static_cast<int32_t>(ControlMode::FREEDRIVE)], 10);
  }
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
