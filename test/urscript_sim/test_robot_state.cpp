// The driver reading the robot's state from the simulated controller's RTDE interface while it runs the served
// program: the state it offers, and what a safety stop does to a running trajectory and to motion commands.

#include "served_program_cell.h"

using namespace ur_reverse_interface;
using namespace ur_reverse_interface::urscript_sim;
using namespace ur_reverse_interface::urscript_sim::testing_helpers;

namespace
{
class RobotStateTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ASSERT_NO_FATAL_FAILURE(cell.startRobotProgram());
    ASSERT_TRUE(cell.waitForMode(ControlMode::IDLE)) << cell.messages();
    ASSERT_TRUE(eventually([this] { return cell.driver().robotState().has_value(); }));
  }
  ServedProgramCell cell{ 2, {}, true };
};
}  // namespace

TEST_F(RobotStateTest, TheDriverOffersTheArmAsTheRobotReportsIt)
{
  const auto state = cell.driver().robotState();
  ASSERT_TRUE(state);
  const JointVector positions = cell.controller().armState().positions;
  for (int j = 0; j < 6; ++j)
  {
    EXPECT_EQ(state->actual_q[j], positions[j]) << "the arm stands while the program idles";
  }
  EXPECT_EQ(state->runtime_state, 2u) << "PLAYING";
  EXPECT_EQ(state->safety_mode, 1);
  const auto statistics = cell.driver().statistics();
  EXPECT_TRUE(statistics.robot_state_enabled);
  EXPECT_TRUE(statistics.robot_state.streaming);
  EXPECT_EQ(statistics.robot_state.frequency, 500.0);
  EXPECT_TRUE(statistics.latest_robot_state.has_value());
  EXPECT_FALSE(statistics.safety_stopped);
}

TEST_F(RobotStateTest, AProtectiveStopEndsTheTrajectoryWithFailureAndHoldsMotionUntilTheRobotIsNormalAgain)
{
  Vector6d target = toVector(cell.controller().armState().positions);
  target[0] += 0.5;
  ASSERT_TRUE(cell.driver().executeTrajectory({ core::TrajectoryPoint::joint(target, 3.0) }).ok());
  ASSERT_TRUE(eventually([&] { return cell.controller().armState().velocities[0] > 0.01; })) << cell.messages();

  cell.controller().protectiveStop("a test pressed it");
  ASSERT_TRUE(eventually([&] { return cell.results().size() == 1; }));
  EXPECT_EQ(cell.results()[0], TrajectoryResult::FAILURE);
  EXPECT_NE(cell.resultReasons()[0].find("safety mode PROTECTIVE_STOP"), std::string::npos) << cell.resultReasons()[0];
  EXPECT_TRUE(cell.driver().safetyStopped());
  EXPECT_EQ(cell.driver().statistics().trajectories_ended_by_safety_stop, 1u);
  EXPECT_EQ(cell.driver().statistics().safety_stops, 1u);

  const core::Status refused = cell.driver().setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{ 0.1, 0, 0, 0, 0, 0 });
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("safety system"), std::string::npos) << refused.reason();
  EXPECT_FALSE(cell.driver().executeTrajectory({ core::TrajectoryPoint::joint(target, 1.0) }).ok());

  ASSERT_TRUE(cell.controller().unlockProtectiveStop());
  ASSERT_TRUE(eventually([&] { return !cell.driver().safetyStopped(); }));
  const JointVector stopped_at = cell.controller().armState().positions;
  cell.controller().resume();
  ASSERT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
  // The program reads the CANCEL the driver queued at the stop and ends the old trajectory; the arm does not go on.
  ASSERT_TRUE(cell.waitForMode(ControlMode::IDLE)) << cell.messages();
  ASSERT_TRUE(eventually([&] { return cell.trajectoryResultsSent().size() == 1; }));
  EXPECT_EQ(cell.trajectoryResultsSent()[0].value, static_cast<int32_t>(TrajectoryResult::CANCELED));
  EXPECT_EQ(cell.results().size(), 1u) << "the robot's late result goes to nobody: the trajectory had ended";
  EXPECT_NEAR(cell.controller().armState().positions[0], stopped_at[0], 1e-3) << "no motion towards the old goal";

  const Vector6d back = toVector(cell.controller().armState().positions);
  Vector6d next = back;
  next[0] -= 0.1;
  ASSERT_TRUE(cell.driver().executeTrajectory({ core::TrajectoryPoint::joint(next, 0.5) }).ok());
  ASSERT_TRUE(eventually([&] { return cell.results().size() == 2; }));
  EXPECT_EQ(cell.results()[1], TrajectoryResult::SUCCESS);
  EXPECT_NEAR(cell.controller().armState().positions[0], next[0], 1e-6);
}

TEST_F(RobotStateTest, ARealtimeCommandRunningAtTheStopIsDroppedNotResumed)
{
  ASSERT_TRUE(cell.driver().setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{ 0.05, 0, 0, 0, 0, 0 }).ok());
  ASSERT_TRUE(cell.waitForMode(ControlMode::SPEEDJ));
  cell.controller().protectiveStop("a test pressed it");
  ASSERT_TRUE(eventually([&] { return cell.driver().safetyStopped(); }));
  ASSERT_TRUE(cell.controller().unlockProtectiveStop());
  ASSERT_TRUE(eventually([&] { return !cell.driver().safetyStopped(); }));
  cell.controller().resume();
  EXPECT_TRUE(cell.waitForMode(ControlMode::IDLE)) << "the program goes on with IDLE, not the dropped SPEEDJ";
}

TEST_F(RobotStateTest, TheStreamingLoopFollowsTheRobotsSteps)
{
  ASSERT_TRUE(eventually([&] { return cell.driver().statistics().robot_paced; }));
  // Each state that reaches the PC a step after the one before moves the loop's cycle onto the robot's step; states
  // the PC read in a burst do not (Driver::paceLoop()). On an idle machine that is nearly every step (200 in 0.4 s);
  // a loaded one reads more of them in bursts and takes longer, but the loop keeps following.
  const uint64_t before = cell.driver().statistics().streaming.robot_steps;
  const uint64_t steps_before = cell.controller().stepCount();
  EXPECT_TRUE(eventually([&] { return cell.driver().statistics().streaming.robot_steps >= before + 200; }))
      << (cell.driver().statistics().streaming.robot_steps - before) << " of "
      << (cell.controller().stepCount() - steps_before) << " robot steps moved the loop's cycle onto them";
}
