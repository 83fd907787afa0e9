// TrajectoryRunner on a ServerGeneration with a loopback robot program: what a start sends and refuses, and that every
// trajectory ends once, for its owner, with the robot's result or the driver's FAILURE.
#include <gtest/gtest.h>

#include <mutex>
#include <string>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/driver/server_generation.h"
#include "ur_reverse_interface/core/driver/trajectory_runner.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

/// One call of on_result or on_started.
struct Told
{
  std::string what;
  uint64_t owner;
  bool operator==(const Told& other) const
  {
    return what == other.what && owner == other.owner;
  }
};

std::ostream& operator<<(std::ostream& out, const Told& told)
{
  return out << told.what << " for " << told.owner;
}

class TrajectoryRunnerTest : public ::testing::Test, public ServerGenerationEvents
{
protected:
  void SetUp() override
  {
    TrajectoryRunner::Callbacks callbacks;
    callbacks.on_result = [this](TrajectoryResult result, const std::string& reason, uint64_t owner) {
      told_.record(Told{ std::string(toString(result)) + (reason.empty() ? "" : ": " + reason), owner });
    };
    callbacks.on_started = [this](uint64_t owner, std::optional<uint64_t> replaced) {
      told_.record(Told{ "started" + (replaced ? ", replacing " + std::to_string(*replaced) : std::string()), owner });
    };
    runner_ = std::make_unique<TrajectoryRunner>(log_.handler(), callbacks);
    ServerGenerationSettings settings;
    settings.settings = DriverSettings::onLoopback(E_SERIES_STEP_TIME);
    settings.step_time = E_SERIES_STEP_TIME;
    settings.bind_address = "127.0.0.1";
    settings.program_template = shippedProgramTemplate();
    settings.io_thread = io_thread_;
    settings.log_handler = log_.handler();
    servers_ = std::make_unique<ServerGeneration>(settings, *this);
    servers_->start();
  }

  void TearDown() override
  {
    servers_.reset();
    io_thread_->stop();
  }

  void connect(bool with_trajectory_socket = true)
  {
    ASSERT_TRUE(reverse_.connect("127.0.0.1", servers_->ports().reverse, EVENT_TIMEOUT));
    ASSERT_TRUE(waitUntil([&] { return servers_->robotConnected(); }));
    if (with_trajectory_socket)
    {
      ASSERT_TRUE(trajectory_.connect("127.0.0.1", servers_->ports().trajectory, EVENT_TIMEOUT));
      ASSERT_TRUE(waitUntil([&] { return servers_->trajectoryInterface().isRobotConnected(); }));
    }
  }

  /// As the Driver does: the servers' shared lock stands for the driver's trajectory lock here (one test thread).
  Status start(uint64_t owner, double max_joint_speed = 3.0)
  {
    const std::vector<TrajectoryPoint> points{ TrajectoryPoint::joint(Vector6d{ 0.1, 0, 0, 0, 0, 0 }, 1.0),
                                               TrajectoryPoint::joint(Vector6d{ 0.2, 0, 0, 0, 0, 0 }, 1.0) };
    return runner_->start(*servers_, points, owner, std::nullopt, max_joint_speed);
  }

  /// The robot program reports @p result on its trajectory socket.
  void report(TrajectoryResult result)
  {
    const std::vector<uint8_t> bytes = bigEndian({ static_cast<int32_t>(result) });
    ASSERT_TRUE(trajectory_.writeAll(bytes.data(), bytes.size()));
  }

  /// Reads reverse frames until a trajectory START; its point count.
  std::optional<int32_t> readStart()
  {
    const auto deadline = std::chrono::steady_clock::now() + EVENT_TIMEOUT;
    while (std::chrono::steady_clock::now() < deadline)
    {
      ReverseFrame frame;
      if (reverse_.readFrame(frame, 100ms) == ReadResult::OK &&
          frame[FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(ControlMode::FORWARD) &&
          frame[FRAME_ACTION_INDEX] == static_cast<int32_t>(TrajectoryControlMessage::START))
      {
        return frame[FRAME_POINT_COUNT_INDEX];
      }
    }
    return std::nullopt;
  }

  // ServerGenerationEvents, as the Driver handles them.
  void onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id) override
  {
    runner_->lost(generation.loop().setRobotConnected(connected, connection_id), "the robot program disconnected");
  }
  void onTrajectoryResult(ServerGeneration& generation, TrajectoryResult result) override
  {
    runner_->onResult(generation, result);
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

  LogCapture log_;
  std::shared_ptr<IoThread> io_thread_ = std::make_shared<IoThread>("ur_test_io", log_.handler());
  EventRecorder<Told> told_;
  std::unique_ptr<TrajectoryRunner> runner_;
  std::unique_ptr<ServerGeneration> servers_;
  RobotSocket reverse_;
  RobotSocket trajectory_;
};

TEST_F(TrajectoryRunnerTest, ATrajectoryNeedsTheProgramOnBothSockets)
{
  ASSERT_NO_FATAL_FAILURE(connect(false));
  const Status refused = start(1);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("not connected to both sockets (reverse: yes, trajectory: no)"), std::string::npos)
      << refused.reason();
  EXPECT_EQ(runner_->counters().refused, 1u);
  EXPECT_EQ(runner_->counters().started, 0u);
  EXPECT_EQ(servers_->loop().outstandingTrajectories(), 0);
}

TEST_F(TrajectoryRunnerTest, ASplineTheArmCannotFollowIsRefusedBeforeAnythingIsSent)
{
  ASSERT_NO_FATAL_FAILURE(connect());
  const std::vector<TrajectoryPoint> fast{
    TrajectoryPoint::cubicSpline(Vector6d{ 0.1, 0, 0, 0, 0, 0 }, Vector6d{}, 1.0),
    TrajectoryPoint::cubicSpline(Vector6d{ 0.1, 0, 0, 0, 0, 1.5 }, Vector6d{}, 0.1)
  };
  const Status refused = runner_->start(*servers_, fast, 1, std::nullopt, 3.0);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(log_.contains("trajectory refused, nothing was sent"));
  EXPECT_EQ(runner_->counters().refused, 1u);
  EXPECT_EQ(servers_->trajectoryInterface().statistics().points_sent, 0u);
}

TEST_F(TrajectoryRunnerTest, TheResultsGoToTheirOwnersAndAStartSaysWhatItReplaces)
{
  ASSERT_NO_FATAL_FAILURE(connect());
  ASSERT_TRUE(start(7).ok());
  EXPECT_EQ(readStart(), std::optional<int32_t>(2)) << "START announces the points sent before it";
  EXPECT_EQ(servers_->trajectoryInterface().statistics().points_sent, 2u);
  ASSERT_TRUE(start(8).ok());
  ASSERT_NO_FATAL_FAILURE(report(TrajectoryResult::CANCELED));  // the robot ends the replaced one
  ASSERT_NO_FATAL_FAILURE(report(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(told_.waitForCount(4));
  EXPECT_EQ(
      told_.events(),
      (std::vector<Told>{ { "started", 7 }, { "started, replacing 7", 8 }, { "CANCELED", 7 }, { "SUCCESS", 8 } }));
  EXPECT_EQ(runner_->counters().started, 2u);
  EXPECT_TRUE(log_.contains("trajectory replaced: owner 7's by owner 8's"));

  ASSERT_NO_FATAL_FAILURE(report(TrajectoryResult::SUCCESS));
  ASSERT_TRUE(waitUntil([&] { return runner_->counters().unexpected_results == 1; })) << "a result for nothing";
  EXPECT_EQ(told_.events().size(), 4u) << "not passed on";
}

TEST_F(TrajectoryRunnerTest, WhatTheRobotCanNoLongerReportEndsWithFailureOnceForEachOwner)
{
  ASSERT_NO_FATAL_FAILURE(connect());
  ASSERT_TRUE(start(3).ok());
  ASSERT_TRUE(start(4).ok());
  reverse_.close();
  ASSERT_TRUE(told_.waitForCount(4));
  const std::vector<Told> told = told_.events();
  EXPECT_EQ(told[2], (Told{ "FAILURE: the robot program disconnected", 3 }));
  EXPECT_EQ(told[3], (Told{ "FAILURE: the robot program disconnected", 4 }));
  EXPECT_EQ(runner_->counters().lost, 2u);
  EXPECT_TRUE(log_.contains("2 trajectory(ies) in progress: FAILURE, the robot program disconnected"));

  runner_->endedBySafetyStop({ 5 }, "PROTECTIVE_STOP");
  EXPECT_EQ(told_.events().back(),
            (Told{ "FAILURE: the robot stopped in safety mode PROTECTIVE_STOP while the trajectory ran", 5 }));
  EXPECT_EQ(runner_->counters().ended_by_safety_stop, 1u);
  runner_->lost({}, "nothing");
  EXPECT_EQ(told_.events().size(), 5u) << "no owners, no calls";
}

TEST_F(TrajectoryRunnerTest, ACancelTheRobotDoesNotAnswerInTimeEndsWhatOwesTheAnswer)
{
  ASSERT_NO_FATAL_FAILURE(connect());
  servers_->loop().setConfirmationTimeout(500ms);
  ASSERT_TRUE(start(9).ok());
  ASSERT_TRUE(servers_->loop().cancelTrajectory().ok());
  const std::optional<std::chrono::steady_clock::time_point> due = servers_->loop().cancelAnswerDue();
  ASSERT_TRUE(due.has_value());
  runner_->endUnansweredCancels(*servers_, *due - 1ms);
  EXPECT_EQ(runner_->counters().cancel_unconfirmed, 0u) << "not due yet";
  runner_->endUnansweredCancels(*servers_, *due);
  ASSERT_TRUE(told_.waitForCount(2));
  EXPECT_EQ(told_.events()[1].owner, 9u);
  EXPECT_NE(told_.events()[1].what.find("did not answer the trajectory CANCEL within 500 ms"), std::string::npos)
      << told_.events()[1].what;
  EXPECT_EQ(runner_->counters().cancel_unconfirmed, 1u);
  EXPECT_EQ(runner_->counters().lost, 1u);
  ASSERT_NO_FATAL_FAILURE(report(TrajectoryResult::CANCELED));  // late: the abandoned one's
  ASSERT_TRUE(log_.waitFor("for a trajectory the driver had already ended"));
  EXPECT_EQ(told_.events().size(), 2u);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
