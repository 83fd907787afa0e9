// The robot's state from its RTDE interface, seen from ROS: the driver against the simulated controller
// (robot_state.test).

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <std_msgs/Float64.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <iostream>
#include <map>
#include <set>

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

TEST_F(RobotStateTest, TheDriverAddsAtMostFiveThreadsToItsManagerAndNamesItsOwn)
{
  // The robot program on every socket (SetUp waited for the reverse one and for the RTDE stream).
  LineRecorder<diagnostic_msgs::DiagnosticArray> sockets(
      "/diagnostics", [](const diagnostic_msgs::DiagnosticArray& message, Lines& lines) {
        for (const auto& status : message.status)
        {
          for (const auto& value : status.values)
          {
            lines.push_back(value.key + "=" + value.value);
          }
        }
      });
  ASSERT_TRUE(waitFor(
      [&] {
        return sockets.contains("trajectory socket connected=True") &&
               sockets.contains("script command socket connected=True");
      },
      ros::WallDuration(30.0)))
      << "the robot program never connected to the trajectory and script command sockets";
  ASSERT_GT(manager_pid_, 0);
  ASSERT_FALSE(manager_threads_before_driver_.empty());

  std::map<int, std::string> added = threadsOf(manager_pid_);
  for (const auto& [tid, name] : manager_threads_before_driver_)
  {
    added.erase(tid);
  }
  std::string shown;
  std::multiset<std::string> names;
  for (const auto& [tid, name] : added)
  {
    shown += " " + name + "(" + std::to_string(tid) + ")";
    names.insert(name);
  }
  std::cout << "threads the driver added to its manager:" << shown << std::endl;
  EXPECT_LE(added.size(), 5u) << "threads the driver added to its manager:" << shown;
  // One I/O thread for every socket of the robot and its RTDE interface, one streaming thread, one for the ROS-side
  // timers (status, the trajectory goal's wakes).
  EXPECT_EQ(names.count("ur_io"), 1u) << shown;
  EXPECT_EQ(names.count("ur_stream"), 1u) << shown;
  EXPECT_EQ(names.count("ur_ros_timers"), 1u) << shown;
  EXPECT_EQ(names.count("ur_rtde"), 0u) << "the RTDE client has a thread of its own:" << shown;
  // The threads ours are named after: what a thread of the manager's is called. More than one such would be one of ours
  // left unnamed (roscpp's timer thread, which actionlib's status timer starts, is one).
  EXPECT_LE(names.count("nodelet"), 1u) << "a thread the driver added kept the manager's name:" << shown;
}

TEST_F(RobotStateTest, JointStatesFollowAServojSineStepByStep)
{
  MessageRecorder<sensor_msgs::JointState> joint_states("/joint_states");
  // The simulated controller's own view of its arm: at 50 Hz, the arm at the end of its latest control step.
  MessageRecorder<sensor_msgs::JointState> arm(robot_ + "/joint_states");
  MessageRecorder<ReverseFrameStamped> frames(robot_ + "/received_frames");
  ASSERT_TRUE(waitFor([&] { return joint_states.count() > 10 && arm.count() > 2 && frames.connected(); }));
  const std::vector<double> start = joint_states.latest().position;
  ASSERT_EQ(start.size(), 6u);
  EXPECT_EQ(joint_states.latest().name, mapping::defaultJointNames());

  ros::WallRate rate(500.0);
  const ros::Time sine_began = ros::Time::now();
  const ros::WallTime begin = ros::WallTime::now();
  for (double t = 0.0; t < 2.0; t = (ros::WallTime::now() - begin).toSec())
  {
    std::vector<double> q = start;
    q[0] += 0.05 * std::sin(2.0 * M_PI * 0.5 * t);
    q[5] -= 0.03 * std::sin(2.0 * M_PI * 0.5 * t);
    robot_under_test->commands.publish(jointCommandOf(q, {}));
    rate.sleep();
  }
  const ros::Time sine_ended = ros::Time::now();

  std::size_t servoj_frames = 0;
  for (const auto& frame : frames.messages())
  {
    servoj_frames += frame.mode_name == "SERVOJ" ? 1 : 0;
  }
  ASSERT_GT(servoj_frames, 500u) << "the robot read the stream";
  // The arm trails its servoj targets (servoj's lag), so a state is matched, by value, with the arm as the controller
  // itself published it: each of those states must be among the driver's joint states, published as it arrived.
  std::map<std::vector<int64_t>, ros::Time> published;
  std::size_t states_while_moving = 0;
  ros::Time first;
  ros::Time last;
  for (const auto& state : joint_states.messages())
  {
    if (state.header.stamp < sine_began || state.header.stamp > sine_ended)
    {
      continue;
    }
    published.emplace(keyOf(state.position), state.header.stamp);
    ++states_while_moving;
    first = first.isZero() ? state.header.stamp : first;
    last = state.header.stamp;
  }
  std::size_t sampled = 0;
  std::size_t matched = 0;
  std::vector<double> delays;
  for (const auto& reached : arm.messages())
  {
    if (reached.header.stamp < first || reached.header.stamp > last)
    {
      continue;
    }
    ++sampled;
    const auto state = published.find(keyOf(reached.position));
    if (state != published.end())
    {
      ++matched;
      delays.push_back(std::fabs((state->second - reached.header.stamp).toSec()));
    }
  }
  ASSERT_GT(sampled, 20u) << "2 s of the controller's arm at 50 Hz";
  EXPECT_GE(matched * 10, sampled * 9) << "a state of the arm the driver did not publish: " << matched << " of "
                                       << sampled;
  ASSERT_FALSE(delays.empty());
  // On an idle machine about 500 Hz and a delay under a step; a loaded one drops controller steps and wakes the
  // processes later. A driver that batched the states at 20 Hz or below (a median delay of 25 ms) fails the delay.
  const double rate_hz = static_cast<double>(states_while_moving) / (last - first).toSec();
  EXPECT_GT(rate_hz, 200.0) << "one joint state per 2 ms control step";
  std::sort(delays.begin(), delays.end());
  EXPECT_LT(delays[delays.size() / 2], 0.02) << "the median state is published as it arrives, not held back";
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
