// The robot's state from its RTDE interface, seen from ROS: the driver against the simulated controller
// (robot_state.test).

#include <geometry_msgs/PoseStamped.h>
#include <std_msgs/Float64.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <map>

#include "rostest_helpers.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/SetSpeedSlider.h"
#include "ur_reverse_interface/TrajectoryExecutionResult.h"

using namespace ur_reverse_interface;
using namespace ur_reverse_interface::rostest_helpers;

namespace
{
using RobotStateTest = RobotStateCellTest;

/// The key of a joint vector at the wire's resolution (1e-6 rad).
std::vector<int64_t> keyOf(const std::vector<double>& values)
{
  std::vector<int64_t> key;
  for (double value : values)
  {
    key.push_back(std::llround(value * 1e6));
  }
  return key;
}
}  // namespace

TEST_F(RobotStateTest, JointStatesFollowAServojSineStepByStep)
{
  MessageRecorder<sensor_msgs::JointState> joint_states("/joint_states");
  MessageRecorder<ReverseFrameStamped> frames(robot_ + "/received_frames");
  ASSERT_TRUE(waitFor([&] { return joint_states.count() > 10 && frames.connected(); }));
  const std::vector<double> start = joint_states.latest().position;
  ASSERT_EQ(start.size(), 6u);
  EXPECT_EQ(joint_states.latest().name, mapping::defaultJointNames());

  ros::WallRate rate(500.0);
  const ros::WallTime begin = ros::WallTime::now();
  for (double t = 0.0; t < 2.0; t = (ros::WallTime::now() - begin).toSec())
  {
    std::vector<double> q = start;
    q[0] += 0.05 * std::sin(2.0 * M_PI * 0.5 * t);
    q[5] -= 0.03 * std::sin(2.0 * M_PI * 0.5 * t);
    robot_under_test->commands.publish(jointCommandOf(q, {}));
    rate.sleep();
  }

  // The robot's servoj targets, by value, with the time it read each.
  std::map<std::vector<int64_t>, ros::Time> targets;
  for (const auto& frame : frames.messages())
  {
    if (frame.mode_name == "SERVOJ")
    {
      targets.emplace(keyOf(std::vector<double>(frame.values.begin(), frame.values.end())), frame.header.stamp);
    }
  }
  ASSERT_GT(targets.size(), 500u) << "the robot read the stream";
  // While the sine runs, each step's state is the arm at the target the robot read in that step (the simulated arm
  // is at its servoj target at the end of the step), published as it arrives.
  std::size_t matched = 0;
  std::vector<double> delays;
  ros::Time first;
  ros::Time last;
  for (const auto& state : joint_states.messages())
  {
    const auto target = targets.find(keyOf(state.position));
    if (target == targets.end())
    {
      continue;
    }
    ++matched;
    first = first.isZero() ? state.header.stamp : first;
    last = state.header.stamp;
    delays.push_back((state.header.stamp - target->second).toSec());
  }
  ASSERT_GT(matched, 500u);
  // On an idle machine about 500 Hz and a median delay under a step; a loaded one drops controller steps and wakes
  // the processes later. A driver that batched the states at 20 Hz or below (a median delay of 25 ms) fails the delay.
  const double rate_hz = static_cast<double>(matched) / (last - first).toSec();
  EXPECT_GT(rate_hz, 200.0) << "one joint state per 2 ms control step";
  std::sort(delays.begin(), delays.end());
  EXPECT_LT(delays[delays.size() / 2], 0.02) << "the median state is published as it arrives, not held back";
  std::size_t unmatched_in_window = 0;
  for (const auto& state : joint_states.messages())
  {
    if (state.header.stamp > first && state.header.stamp < last && targets.count(keyOf(state.position)) == 0)
    {
      ++unmatched_in_window;
    }
  }
  EXPECT_LT(unmatched_in_window, matched / 50) << "a state that is no target means a step the arm was elsewhere";
}

TEST_F(RobotStateTest, TheTcpTransformIsThePoseTheRobotReports)
{
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  MessageRecorder<geometry_msgs::PoseStamped> robot_pose(robot_ + "/tcp_pose");
  ASSERT_TRUE(
      waitFor([&] { return robot_pose.count() > 0 && buffer.canTransform("base", "tool0_controller", ros::Time(0)); }));
  const auto transform = buffer.lookupTransform("base", "tool0_controller", ros::Time(0));
  const auto pose = robot_pose.latest().pose;
  EXPECT_NEAR(transform.transform.translation.x, pose.position.x, 1e-9);
  EXPECT_NEAR(transform.transform.translation.y, pose.position.y, 1e-9);
  EXPECT_NEAR(transform.transform.translation.z, pose.position.z, 1e-9);
  const auto& q = transform.transform.rotation;
  const double dot =
      q.x * pose.orientation.x + q.y * pose.orientation.y + q.z * pose.orientation.z + q.w * pose.orientation.w;
  EXPECT_NEAR(std::fabs(dot), 1.0, 1e-9) << "the same rotation";
}

TEST_F(RobotStateTest, TheSpeedSliderAtHalfShowsOnTheSpeedScalingTopic)
{
  MessageRecorder<std_msgs::Float64> factor("/driver/speed_scaling_factor");
  ASSERT_TRUE(waitFor([&] { return factor.count() > 0; }));
  EXPECT_EQ(factor.latest().data, 1.0);
  SetSpeedSlider::Request half;
  half.fraction = 0.5;
  EXPECT_TRUE((callService<SetSpeedSlider>(robot_, "set_speed_slider", half).success));
  EXPECT_TRUE(waitFor([&] { return factor.latest().data == 0.5; }));
  SetSpeedSlider::Request full;
  full.fraction = 1.0;
  EXPECT_TRUE((callService<SetSpeedSlider>(robot_, "set_speed_slider", full).success));
  EXPECT_TRUE(waitFor([&] { return factor.latest().data == 1.0; }));
}

TEST_F(RobotStateTest, ARobotThatGoesSilentOrDropsTheConnectionComesBack)
{
  MessageRecorder<sensor_msgs::JointState> joint_states("/joint_states");
  ASSERT_TRUE(waitFor([&] { return joint_states.count() > 10; }));
  std_srvs::SetBool::Request silence;
  silence.data = true;
  EXPECT_TRUE((callService<std_srvs::SetBool>(robot_, "rtde_silence", silence).success));
  EXPECT_TRUE(waitFor([&] { return !status.latest().streaming; })) << "robot_status says the state is not current";
  const std::size_t during = joint_states.count();
  silence.data = false;
  EXPECT_TRUE((callService<std_srvs::SetBool>(robot_, "rtde_silence", silence).success));
  EXPECT_TRUE(waitFor([&] { return status.latest().streaming && joint_states.count() > during + 100; }))
      << "the driver connected again and the joint states flow";

  const std::size_t before_drop = joint_states.count();
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "rtde_drop_clients").success));
  EXPECT_TRUE(waitFor([&] { return joint_states.count() > before_drop + 200; }));
  auto diagnostics = diagnosticsOf("reverse interface");
  EXPECT_TRUE(waitFor([&] { return diagnostics.count() > 0; }));
}

TEST_F(RobotStateTest, AProtectiveStopEndsATrajectoryWithFailureAndTheStatusSaysWhy)
{
  MessageRecorder<TrajectoryExecutionResult> results("/driver/trajectory_result");
  ros::Publisher trajectories =
      ros::NodeHandle().advertise<trajectory_msgs::JointTrajectory>("/driver/joint_trajectory", 1);
  ASSERT_TRUE(waitFor([&] { return trajectories.getNumSubscribers() > 0 && results.connected(); }));
  const std::vector<double> start = robot_under_test->positions();
  ASSERT_EQ(start.size(), 6u);
  trajectory_msgs::JointTrajectory trajectory;
  trajectory.joint_names = mapping::defaultJointNames();
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions = start;
  point.positions[0] += 0.6;
  point.time_from_start = ros::Duration(3.0);
  trajectory.points.push_back(point);
  trajectories.publish(trajectory);
  ASSERT_TRUE(waitFor([&] {
    const auto velocities = robot_under_test->velocities();
    return !velocities.empty() && velocities[0] > 0.01;
  })) << "the arm moves";

  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "protective_stop").success));
  ASSERT_TRUE(waitFor([&] { return results.count() > 0; }));
  const auto result = results.latest();
  EXPECT_EQ(result.result, TrajectoryExecutionResult::FAILURE);
  EXPECT_NE(result.reason.find("PROTECTIVE_STOP"), std::string::npos) << result.reason;
  EXPECT_TRUE(waitFor([&] { return status.latest().safety_stopped; }));
  EXPECT_EQ(status.latest().safety_mode_name, "PROTECTIVE_STOP");
  EXPECT_EQ(status.latest().runtime_state_name, "PAUSED");
  auto diagnostics = diagnosticsOf("reverse interface");
  EXPECT_TRUE(waitFor([&] { return diagnostics.contains("2 the robot's safety system stopped it"); }))
      << "an ERROR in the diagnostics";

  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "unlock_protective_stop").success));
  EXPECT_TRUE(waitFor([&] { return !status.latest().safety_stopped; }));
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "resume").success));
  EXPECT_TRUE(waitFor([&] { return status.latest().runtime_state_name == "PLAYING"; }));
  EXPECT_EQ(results.count(), 1u) << "the robot's own late result of the ended trajectory goes to nobody";
}

int main(int argc, char** argv)
{
  return runChecker(argc, argv, "robot_state_checker");
}
