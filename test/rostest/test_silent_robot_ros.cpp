// The trajectory and tool contact actions against a robot that reads every frame and never answers, its state
// scripted on an RTDE interface of this checker's own (silent_robot.test): a goal the robot neither starts nor reports
// on, a cancel and an end of tool contact it never confirms, each end with the reason instead of holding the action.

#include <actionlib/client/simple_action_client.h>
#include <control_msgs/FollowJointTrajectoryAction.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "driver_under_test.h"
#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/ToolContactAction.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

using namespace ur_reverse_interface;
using namespace ur_reverse_interface::driver_test;
using TrajectoryClient = actionlib::SimpleActionClient<control_msgs::FollowJointTrajectoryAction>;
using ToolContactClient = actionlib::SimpleActionClient<ToolContactAction>;
using control_msgs::FollowJointTrajectoryResult;
using GoalState = actionlib::SimpleClientGoalState;

namespace
{
/// The robot's state, published as a controller would at 500 Hz: robot time from the checker's steady clock, the arm
/// at rest at START, the program playing or paused as told.
class ScriptedRtde
{
public:
  ScriptedRtde() : server_(config())
  {
    thread_ = std::thread([this] { run(); });
  }
  ~ScriptedRtde()
  {
    running_ = false;
    thread_.join();
  }
  uint16_t port() const
  {
    return server_.port();
  }
  void setPaused(bool paused)
  {
    paused_ = paused;
  }

  static constexpr double START[6] = { 0.1, -1.5, 1.2, -1.2, -1.57, 0.0 };

private:
  static urscript_sim::RtdeServerConfig config()
  {
    urscript_sim::RtdeServerConfig config;
    config.port = 0;
    return config;
  }
  void run()
  {
    const auto begin = std::chrono::steady_clock::now();
    urscript_sim::RobotSnapshot snapshot;
    for (std::size_t joint = 0; joint < 6; ++joint)
    {
      snapshot.arm.positions[joint] = START[joint];
      snapshot.arm.target_positions[joint] = START[joint];
    }
    while (running_)
    {
      snapshot.time = 1000.0 + std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
      ++snapshot.step;
      snapshot.program = paused_ ? urscript_sim::ProgramState::PAUSED : urscript_sim::ProgramState::RUNNING;
      server_.publish(snapshot);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  urscript_sim::RtdeServer server_;
  std::atomic<bool> running_{ true };
  std::atomic<bool> paused_{ false };
  std::thread thread_;
};

constexpr double START_TIMEOUT = 1.0;
constexpr int MAX_POINTS = 1000;
/// core::leftoverPointsAllowance(MAX_POINTS, 2 ms): 100 steps.
constexpr double LEFTOVER_POINTS_ALLOWANCE = 0.2;
constexpr double CONFIRMATION_TIMEOUT = 0.5;
const ros::Duration RESULT_WAIT(30.0);

class SilentRobotTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    rtde_ = new ScriptedRtde();
    ros::NodeHandle driver_nh("/driver");
    rostest_helpers::setLoopbackServers(driver_nh);
    driver_nh.setParam("robot_ip", "127.0.0.1");
    driver_nh.setParam("rtde_port", static_cast<int>(rtde_->port()));
    driver_nh.setParam("realtime_priority", 0);
    driver_nh.setParam("robot_receive_timeout_ms", 200);
    driver_nh.setParam("trajectory_start_timeout", START_TIMEOUT);
    driver_nh.setParam("max_trajectory_points", MAX_POINTS);
    driver_nh.setParam("confirmation_timeout", CONFIRMATION_TIMEOUT);
    ros::NodeHandle private_nh("~");
    loadDriver(private_nh.param<std::string>("manager", "/manager"), "driver");
  }
  static void TearDownTestSuite()
  {
    delete rtde_;
    rtde_ = nullptr;
  }

  void SetUp() override
  {
    rtde_->setPaused(false);
    ASSERT_NO_FATAL_FAILURE(robot_.connectRobot());
    ASSERT_TRUE(trajectory_client_.waitForServer(ros::Duration(10.0)));
    ASSERT_TRUE(waitFor([&] { return status_.count() > 0 && status_.latest().streaming; }))
        << "no robot_status with a streaming RTDE";
  }
  void TearDown() override
  {
    robot_.disconnectRobot();
  }

  /// One quintic point moving joint 0 by 0.2 rad from the start in 1 s (the plan leaves the start at once).
  static control_msgs::FollowJointTrajectoryGoal moveGoal()
  {
    control_msgs::FollowJointTrajectoryGoal goal;
    goal.trajectory.joint_names = mapping::defaultJointNames();
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions.assign(std::begin(ScriptedRtde::START), std::end(ScriptedRtde::START));
    point.positions[0] += 0.2;
    point.velocities.assign(6, 0.0);
    point.accelerations.assign(6, 0.0);
    point.time_from_start = ros::Duration(1.0);
    goal.trajectory.points.push_back(point);
    return goal;
  }

  bool readTrajectoryControl(core::TrajectoryControlMessage message)
  {
    return robot_
        .readUntil([message](const ReverseFrame& frame) {
          return frame[7] == static_cast<int32_t>(ControlMode::FORWARD) && frame[1] == static_cast<int32_t>(message);
        })
        .has_value();
  }

  static inline ScriptedRtde* rtde_ = nullptr;
  DriverUnderTest robot_{ "/driver" };
  rostest_helpers::MessageRecorder<RobotStatus> status_{ "/driver/robot_status" };
  TrajectoryClient trajectory_client_{ "/driver/follow_joint_trajectory", true };
};

TEST_F(SilentRobotTest, AGoalTheRobotNeitherStartsNorReportsOnIsAbortedWithTheReasonAndCanceled)
{
  const ros::WallTime sent_at = ros::WallTime::now();
  trajectory_client_.sendGoal(moveGoal());
  ASSERT_TRUE(readTrajectoryControl(core::TrajectoryControlMessage::START));
  ASSERT_TRUE(trajectory_client_.waitForResult(RESULT_WAIT)) << "the goal is held for ever";
  // The scripted robot's clock is this checker's: never before the timeout (plus what leftover points may take).
  EXPECT_GE((ros::WallTime::now() - sent_at).toSec(), START_TIMEOUT + LEFTOVER_POINTS_ALLOWANCE);
  EXPECT_EQ(trajectory_client_.getState(), GoalState::ABORTED) << trajectory_client_.getState().toString();
  const auto result = trajectory_client_.getResult();
  EXPECT_EQ(result->error_code, FollowJointTrajectoryResult::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(result->error_string.find("did not start the trajectory"), std::string::npos) << result->error_string;
  EXPECT_TRUE(readTrajectoryControl(core::TrajectoryControlMessage::CANCEL)) << "the trajectory is canceled";
}

TEST_F(SilentRobotTest, APausedProgramHoldsTheGoalAndACancelItNeverAnswersEndsItWithTheReason)
{
  rtde_->setPaused(true);
  trajectory_client_.sendGoal(moveGoal());
  ASSERT_TRUE(readTrajectoryControl(core::TrajectoryControlMessage::START));
  // Paused: the robot cannot start it, so the start watch does not count (four of its timeouts here).
  EXPECT_FALSE(trajectory_client_.waitForResult(ros::Duration(4 * START_TIMEOUT)))
      << trajectory_client_.getState().toString() << ": " << trajectory_client_.getResult()->error_string;
  const ros::WallTime canceled_at = ros::WallTime::now();
  trajectory_client_.cancelGoal();
  ASSERT_TRUE(readTrajectoryControl(core::TrajectoryControlMessage::CANCEL));
  ASSERT_TRUE(trajectory_client_.waitForResult(RESULT_WAIT)) << "the cancel is held for ever";
  EXPECT_GE((ros::WallTime::now() - canceled_at).toSec(), CONFIRMATION_TIMEOUT) << "never before the timeout";
  EXPECT_EQ(trajectory_client_.getState(), GoalState::ABORTED) << trajectory_client_.getState().toString();
  const auto result = trajectory_client_.getResult();
  EXPECT_EQ(result->error_code, FollowJointTrajectoryResult::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(result->error_string.find("did not answer the trajectory CANCEL"), std::string::npos)
      << result->error_string;

  // The action takes the next goal.
  trajectory_client_.sendGoal(moveGoal());
  EXPECT_TRUE(readTrajectoryControl(core::TrajectoryControlMessage::START));
  trajectory_client_.cancelGoal();
  EXPECT_TRUE(trajectory_client_.waitForResult(RESULT_WAIT));
}

TEST_F(SilentRobotTest, AnEndOfToolContactItNeverAnswersEndsTheGoalWithTheReasonAndANewOneCanStart)
{
  RobotSocket commands;
  std::string error;
  ASSERT_TRUE(commands.connect("127.0.0.1", static_cast<uint16_t>(robot_.boundPort("script_command")), 2s, &error))
      << error;
  ToolContactClient tool_contact("/driver/tool_contact", true);
  ASSERT_TRUE(tool_contact.waitForServer(ros::Duration(10.0)));
  // Refused until the driver has taken the script command connection.
  ASSERT_TRUE(waitFor([&] {
    tool_contact.sendGoal(ToolContactGoal());
    tool_contact.waitForResult(ros::Duration(0.5));
    return tool_contact.getState() != GoalState::REJECTED;
  }));
  ASSERT_TRUE(waitFor([&] { return tool_contact.getState() == GoalState::ACTIVE; }))
      << tool_contact.getState().toString() << ": " << tool_contact.getState().getText();
  const ros::WallTime canceled_at = ros::WallTime::now();
  tool_contact.cancelGoal();
  ASSERT_TRUE(tool_contact.waitForResult(RESULT_WAIT)) << "the end of tool contact is held for ever";
  EXPECT_GE((ros::WallTime::now() - canceled_at).toSec(), CONFIRMATION_TIMEOUT) << "never before the timeout";
  EXPECT_EQ(tool_contact.getState(), GoalState::ABORTED) << tool_contact.getState().toString();
  EXPECT_NE(tool_contact.getState().getText().find("did not answer the end of tool contact"), std::string::npos)
      << tool_contact.getState().getText();

  tool_contact.sendGoal(ToolContactGoal());
  EXPECT_FALSE(tool_contact.waitForResult(ros::Duration(0.5))) << tool_contact.getState().getText();
  EXPECT_EQ(tool_contact.getState(), GoalState::ACTIVE) << "a new detection starts";
  tool_contact.cancelGoal();
  EXPECT_TRUE(tool_contact.waitForResult(RESULT_WAIT));
}

}  // namespace

int main(int argc, char** argv)
{
  return rostest_helpers::runChecker(argc, argv, "silent_robot_checker");
}
