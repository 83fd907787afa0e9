// rostest checker of the script command services and the tool contact action, with the simulated controller running
// the served program: each service must reach the robot and the controller must record the matching built-in with
// the arguments given (builtin_calls); refused calls answer why and send nothing; tool contact during SPEEDL towards
// the plane under the tool (contact_plane) stops the arm, succeeds, shows TOOL_IN_CONTACT and holds until
// end_tool_contact; a cancel without contact ends CANCELED; a robot that reconnects gets nothing meant for its
// previous connection.
//
// Parameters (private): driver (default /driver), robot (default /robot).

#include <actionlib/client/simple_action_client.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <atomic>
#include <boost/make_shared.hpp>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "rostest_helpers.h"
#include "ur_reverse_interface/ControlModeState.h"
#include "ur_reverse_interface/EnableFtRtdeInput.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/SetFrictionScales.h"
#include "ur_reverse_interface/SetGravity.h"
#include "ur_reverse_interface/SetPayload.h"
#include "ur_reverse_interface/SetTcpOffset.h"
#include "ur_reverse_interface/SetToolVoltage.h"
#include "ur_reverse_interface/StartForceMode.h"
#include "ur_reverse_interface/ToolContactAction.h"
#include "ur_reverse_interface/URScriptBuiltinCall.h"
#include "ur_reverse_interface/core/protocol/protocol.h"

namespace ur_reverse_interface
{
namespace
{
using rostest_helpers::callService;
using ToolContactClient = actionlib::SimpleActionClient<ToolContactAction>;

/// The plane of the .test file: 1 cm under the start TCP, facing up.
constexpr double PLANE_HEIGHT = 0.4779;

bool waitFor(const std::function<bool()>& condition, double seconds = 10.0)
{
  return rostest_helpers::waitFor(condition, ros::WallDuration(seconds));
}

void expectNumbers(const std::vector<double>& actual, const std::vector<double>& expected, const std::string& what)
{
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (std::size_t i = 0; i < expected.size(); ++i)
  {
    EXPECT_NEAR(actual[i], expected[i], 1e-5) << what << " [" << i << "]";
  }
}

class ScriptCommandServices : public rostest_helpers::CellTest
{
protected:
  void SetUp() override
  {
    twists_ = nh_.advertise<geometry_msgs::Twist>(driver_ + "/twist_command", 10);
    ASSERT_TRUE(waitFor([&] { return robotConnected() && programRunning(); }, 30.0))
        << "the simulated robot did not connect to the driver";
    ASSERT_TRUE(waitFor([&] {
      return calls_.connected() && textmsg_.connected() && sent_frames_.connected() &&
             twists_.getNumSubscribers() > 0 && !tcpPose().header.frame_id.empty() && !driverMode().empty();
    }));
  }

  /// Leaves no detection or hold behind for the next test, whatever this one did.
  void TearDown() override
  {
    std_srvs::Trigger end;
    ros::service::call(driver_ + "/end_tool_contact", end);
    waitFor([&] { return driverMode() != "TOOL_IN_CONTACT"; }, 2.0);
  }

  /// Waits for the @p count-th call of @p name since the test started; empty numbers if none came.
  std::vector<double> awaitCall(const std::string& name, std::size_t count = 1)
  {
    std::vector<double> numbers;
    const bool came = waitFor([&] {
      std::size_t seen = 0;
      for (const auto& call : calls_.messages())
      {
        if (call.name == name && ++seen == count)
        {
          numbers = call.numbers;
          return true;
        }
      }
      return false;
    });
    EXPECT_TRUE(came) << name << " was not called on the robot";
    return numbers;
  }
  bool robotSaid(const std::string& text)
  {
    for (const auto& message : textmsg_.messages())
    {
      if (message.data.find(text) != std::string::npos)
      {
        return true;
      }
    }
    return false;
  }
  std::string driverMode()
  {
    return modes_.latest().name;
  }
  geometry_msgs::PoseStamped tcpPose()
  {
    return tcp_.latest();
  }
  /// Whether the TCP stands: the newest pose is the one of 0.1 s (of the poses' stamps) before, to within 1e-7 m.
  bool tcpAtRest()
  {
    const std::vector<geometry_msgs::PoseStamped> poses = tcp_.messages();
    if (poses.empty())
    {
      return false;
    }
    const geometry_msgs::PoseStamped& newest = poses.back();
    for (auto earlier = poses.rbegin(); earlier != poses.rend(); ++earlier)
    {
      if ((newest.header.stamp - earlier->header.stamp).toSec() >= 0.1)
      {
        return std::fabs(newest.pose.position.z - earlier->pose.position.z) < 1e-7 &&
               std::fabs(newest.pose.position.x - earlier->pose.position.x) < 1e-7 &&
               std::fabs(newest.pose.position.y - earlier->pose.position.y) < 1e-7;
      }
    }
    return false;
  }
  bool robotConnected()
  {
    return robot_connected_.latest().data;
  }
  bool programRunning()
  {
    return program_running_.latest().data;
  }

  /// Sends a tool contact goal and waits until the robot watches.
  void startDetection(ToolContactClient& client)
  {
    ASSERT_TRUE(client.waitForServer(ros::Duration(10.0)));
    const std::size_t watching_before = watchingMessages();
    client.sendGoal(ToolContactGoal());
    ASSERT_TRUE(waitFor([&] { return client.getState() == actionlib::SimpleClientGoalState::ACTIVE; }))
        << client.getState().toString();
    ASSERT_TRUE(waitFor([&] { return watchingMessages() > watching_before; })) << "the robot does not watch";
  }
  std::size_t watchingMessages()
  {
    std::size_t count = 0;
    for (const auto& message : textmsg_.messages())
    {
      count += message.data.find("watching for tool contact") != std::string::npos ? 1 : 0;
    }
    return count;
  }

  /// Publishes @p twist at 100 Hz until @p done (true) or @p seconds pass (false).
  bool publishTwistUntil(double vz, const std::function<bool()>& done, double seconds = 10.0)
  {
    geometry_msgs::Twist twist;
    twist.linear.z = vz;
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
    while (ros::WallTime::now() < deadline && ros::ok())
    {
      if (done())
      {
        return true;
      }
      twists_.publish(twist);
      ros::WallDuration(0.01).sleep();
    }
    return done();
  }

  ros::NodeHandle nh_;
  rostest_helpers::MessageRecorder<URScriptBuiltinCall> calls_{ robot_ + "/builtin_calls" };
  rostest_helpers::MessageRecorder<std_msgs::String> textmsg_{ robot_ + "/textmsg" };
  rostest_helpers::MessageRecorder<ControlModeState> modes_{ driver_ + "/control_mode" };
  rostest_helpers::MessageRecorder<geometry_msgs::PoseStamped> tcp_{ robot_ + "/tcp_pose" };
  rostest_helpers::MessageRecorder<std_msgs::Bool> robot_connected_{ robot_ + "/connected" };
  rostest_helpers::MessageRecorder<std_msgs::Bool> program_running_{ driver_ + "/robot_program_running" };
  rostest_helpers::MessageRecorder<ReverseFrameStamped> sent_frames_{ driver_ + "/sent_frames" };
  ros::Publisher twists_;
};

TEST_F(ScriptCommandServices, EachServiceReachesTheRobotAsItsBuiltin)
{
  auto trigger = callService<std_srvs::Trigger>(driver_, "zero_ftsensor");
  EXPECT_TRUE(trigger.success) << trigger.message;
  awaitCall("zero_ftsensor");

  SetPayload::Request payload;
  payload.mass = 1.5;
  payload.center_of_gravity.y = 0.01;
  payload.center_of_gravity.z = 0.1;
  auto payload_response = callService<SetPayload>(driver_, "set_payload", payload);
  EXPECT_TRUE(payload_response.success) << payload_response.message;
  expectNumbers(awaitCall("set_payload"), { 1.5, 0.0, 0.01, 0.1 }, "set_payload");
  payload.inertia = { 0.01, 0.02, 0.03, 0.0, 0.0, 0.001 };
  payload.transition_time = 0.5;
  payload_response = callService<SetPayload>(driver_, "set_payload", payload);
  EXPECT_TRUE(payload_response.success) << payload_response.message;
  expectNumbers(awaitCall("set_target_payload"), { 1.5, 0.0, 0.01, 0.1, 0.01, 0.02, 0.03, 0.0, 0.0, 0.001, 0.5 },
                "set_target_payload");

  SetToolVoltage::Request voltage;
  voltage.voltage = 24;
  auto voltage_response = callService<SetToolVoltage>(driver_, "set_tool_voltage", voltage);
  EXPECT_TRUE(voltage_response.success) << voltage_response.message;
  expectNumbers(awaitCall("set_tool_voltage"), { 24 }, "set_tool_voltage");

  SetGravity::Request gravity;
  gravity.gravity.z = 9.82;
  auto gravity_response = callService<SetGravity>(driver_, "set_gravity", gravity);
  EXPECT_TRUE(gravity_response.success) << gravity_response.message;
  expectNumbers(awaitCall("set_gravity"), { 0.0, 0.0, 9.82 }, "set_gravity");

  // A quarter turn about the flange's z axis, no offset: the TCP stays where it is (the contact tests need that).
  SetTcpOffset::Request tcp;
  tcp.offset.orientation.z = std::sqrt(0.5);
  tcp.offset.orientation.w = std::sqrt(0.5);
  auto tcp_response = callService<SetTcpOffset>(driver_, "set_tcp_offset", tcp);
  EXPECT_TRUE(tcp_response.success) << tcp_response.message;
  expectNumbers(awaitCall("set_tcp"), { 0.0, 0.0, 0.0, 0.0, 0.0, M_PI / 2.0 }, "set_tcp");

  // The task frame in a fixture frame 10 cm along base x, turned a quarter about z.
  tf2_ros::StaticTransformBroadcaster broadcaster;
  geometry_msgs::TransformStamped fixture;
  fixture.header.stamp = ros::Time::now();
  fixture.header.frame_id = "base";
  fixture.child_frame_id = "fixture";
  fixture.transform.translation.x = 0.1;
  fixture.transform.rotation.z = std::sqrt(0.5);
  fixture.transform.rotation.w = std::sqrt(0.5);
  broadcaster.sendTransform(fixture);
  StartForceMode::Request force;
  force.task_frame.header.frame_id = "fixture";
  force.task_frame.pose.position.x = 0.2;  // 0.2 along the fixture's x is 0.2 along base y
  force.task_frame.pose.orientation.w = 1.0;
  force.selection = { 0, 0, 1, 0, 0, 0 };
  force.wrench.force.z = -10.0;
  force.type = StartForceMode::Request::FRAME;
  force.limits = { 0.1, 0.1, 0.15, 0.17, 0.17, 0.17 };
  force.damping = 0.3;
  force.gain_scaling = 1.5;
  StartForceMode::Response force_response;
  ASSERT_TRUE(waitFor([&] {
    force_response = callService<StartForceMode>(driver_, "start_force_mode", force);
    return force_response.success;  // the static transform may take a moment to reach the driver
  })) << force_response.message;
  expectNumbers(awaitCall("force_mode_set_damping"), { 0.3 }, "damping");
  expectNumbers(awaitCall("force_mode_set_gain_scaling"), { 1.5 }, "gain scaling");
  expectNumbers(awaitCall("force_mode"), { 0.1, 0.2, 0.0, 0.0, 0.0, M_PI / 2.0, 0,   0,   1,    0,    0,    0,   0,
                                           0,   -10, 0,   0,   0,   2,          0.1, 0.1, 0.15, 0.17, 0.17, 0.17 },
                "force_mode");
  trigger = callService<std_srvs::Trigger>(driver_, "end_force_mode");
  EXPECT_TRUE(trigger.success) << trigger.message;
  awaitCall("end_force_mode");

  EnableFtRtdeInput::Request sensor;
  sensor.enable = true;
  sensor.sensor_mass = 0.3;
  sensor.sensor_measuring_offset.z = 0.02;
  sensor.sensor_cog.z = 0.01;
  auto sensor_response = callService<EnableFtRtdeInput>(driver_, "enable_ft_rtde_input", sensor);
  EXPECT_TRUE(sensor_response.success) << sensor_response.message;
  expectNumbers(awaitCall("ft_rtde_input_enable"), { 1, 0.3, 0, 0, 0.02, 0, 0, 0.01 }, "ft_rtde_input_enable");

  std_srvs::SetBool::Request off;
  off.data = false;
  auto friction = callService<std_srvs::SetBool>(driver_, "set_friction_compensation", off);
  EXPECT_TRUE(friction.success) << friction.message;
  EXPECT_TRUE(waitFor([&] { return robotSaid("friction compensation on: False"); }));
  SetFrictionScales::Request scales;
  scales.viscous_scale = { 0.5, 0.5, 0.5, 0.5, 0.5, 0.5 };
  scales.coulomb_scale = { 0.25, 0.25, 0.25, 0.25, 0.25, 0.25 };
  auto scales_response = callService<SetFrictionScales>(driver_, "set_friction_scales", scales);
  EXPECT_TRUE(scales_response.success) << scales_response.message;
  EXPECT_TRUE(waitFor([&] { return robotSaid("friction scales, viscous [0.5"); }));

  tcp.offset.orientation.z = 0.0;
  tcp.offset.orientation.w = 1.0;
  EXPECT_TRUE(callService<SetTcpOffset>(driver_, "set_tcp_offset", tcp).success);
  awaitCall("set_tcp", 2);
}

TEST_F(ScriptCommandServices, RefusedCallsAnswerWhyAndSendNothing)
{
  const std::size_t calls_before = calls_.count();
  SetToolVoltage::Request voltage;
  voltage.voltage = 5;
  auto response = callService<SetToolVoltage>(driver_, "set_tool_voltage", voltage);
  EXPECT_FALSE(response.success);
  EXPECT_NE(response.message.find("0, 12 or 24"), std::string::npos) << response.message;

  SetPayload::Request payload;
  payload.mass = 1.0;
  payload.inertia = { 0.1, 0.1, 0.1 };
  auto payload_response = callService<SetPayload>(driver_, "set_payload", payload);
  EXPECT_FALSE(payload_response.success);
  EXPECT_NE(payload_response.message.find("inertia has 3 values"), std::string::npos) << payload_response.message;
  payload.inertia.clear();
  payload.mass = -1.0;
  payload_response = callService<SetPayload>(driver_, "set_payload", payload);
  EXPECT_FALSE(payload_response.success);

  StartForceMode::Request force;
  force.task_frame.header.frame_id = "nowhere";
  force.task_frame.pose.orientation.w = 1.0;
  auto force_response = callService<StartForceMode>(driver_, "start_force_mode", force);
  EXPECT_FALSE(force_response.success);
  EXPECT_NE(force_response.message.find("nowhere"), std::string::npos) << force_response.message;
  force.task_frame.header.frame_id = "base";
  force.selection = { 0, 0, 2, 0, 0, 0 };
  force.type = StartForceMode::Request::FRAME;
  force_response = callService<StartForceMode>(driver_, "start_force_mode", force);
  EXPECT_FALSE(force_response.success);
  EXPECT_NE(force_response.message.find("selection"), std::string::npos) << force_response.message;
  force.selection = { 0, 0, 1, 0, 0, 0 };
  force.type = 7;
  force_response = callService<StartForceMode>(driver_, "start_force_mode", force);
  EXPECT_FALSE(force_response.success);
  EXPECT_NE(force_response.message.find("type 7"), std::string::npos) << force_response.message;

  SetTcpOffset::Request tcp;  // an all-zero quaternion
  auto tcp_response = callService<SetTcpOffset>(driver_, "set_tcp_offset", tcp);
  EXPECT_FALSE(tcp_response.success);

  auto end = callService<std_srvs::Trigger>(driver_, "end_tool_contact");
  EXPECT_FALSE(end.success) << "nothing to end";

  // Nothing reached the robot: a valid call after them is the next built-in the robot runs.
  voltage.voltage = 0;
  EXPECT_TRUE(callService<SetToolVoltage>(driver_, "set_tool_voltage", voltage).success);
  awaitCall("set_tool_voltage", 1);
  const std::vector<URScriptBuiltinCall> calls = calls_.messages();
  ASSERT_EQ(calls.size(), calls_before + 1);
  EXPECT_EQ(calls.back().name, "set_tool_voltage");
}

TEST_F(ScriptCommandServices, ToolContactDuringSpeedlStopsTheArmSucceedsAndHoldsUntilItIsEnded)
{
  ToolContactClient client(driver_ + "/tool_contact", false);
  ASSERT_NO_FATAL_FAILURE(startDetection(client));

  // Down at 5 cm/s, as a teleoperation node keeps publishing, until the driver reports the contact.
  ASSERT_TRUE(publishTwistUntil(-0.05, [&] { return client.getState().isDone(); }))
      << "no contact: " << client.getState().toString();
  EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::SUCCEEDED) << client.getState().getText();
  EXPECT_TRUE(waitFor([&] { return driverMode() == "TOOL_IN_CONTACT"; })) << driverMode();
  // Frames sent and poses published before the result reached the driver may still be on their way here: what counts
  // from here on is what the driver sent after this, and where the arm comes to rest.
  const ros::Time in_contact_seen = ros::Time::now();

  // The publisher goes on: the driver refuses (it sends no SPEEDL frame), the robot holds.
  EXPECT_TRUE(waitFor([&] { return tcpAtRest(); })) << "the arm does not come to rest";
  const double held = tcpPose().pose.position.z;
  EXPECT_NEAR(held, PLANE_HEIGHT, 0.0002) << "back where the contact began";
  publishTwistUntil(
      -0.05, [] { return false; }, 0.5);
  std::size_t frames_after = 0;
  for (const ReverseFrameStamped& frame : sent_frames_.messages())
  {
    if (frame.header.stamp > in_contact_seen)
    {
      ++frames_after;
      EXPECT_NE(frame.mode, static_cast<int32_t>(core::ControlMode::SPEEDL)) << "a frame sent after the contact";
    }
  }
  EXPECT_GT(frames_after, 3u) << "the driver goes on with keepalives (every 50 ms)";
  EXPECT_NEAR(tcpPose().pose.position.z, held, 1e-6);
  EXPECT_EQ(driverMode(), "TOOL_IN_CONTACT");

  // A second goal while in contact is rejected.
  ToolContactClient second(driver_ + "/tool_contact", false);
  ASSERT_TRUE(second.waitForServer(ros::Duration(10.0)));
  second.sendGoal(ToolContactGoal());
  EXPECT_TRUE(waitFor([&] { return second.getState().isDone(); }));
  EXPECT_EQ(second.getState(), actionlib::SimpleClientGoalState::REJECTED);

  auto end = callService<std_srvs::Trigger>(driver_, "end_tool_contact");
  EXPECT_TRUE(end.success) << end.message;
  EXPECT_TRUE(waitFor([&] { return driverMode() != "TOOL_IN_CONTACT"; })) << driverMode();
  EXPECT_TRUE(publishTwistUntil(0.02, [&] { return tcpPose().pose.position.z > held + 0.005; }))
      << "moves again after the end";
  EXPECT_TRUE(waitFor([&] { return driverMode() == "SPEEDL"; })) << driverMode();
}

TEST_F(ScriptCommandServices, CancelingBeforeAContactEndsCanceled)
{
  ToolContactClient client(driver_ + "/tool_contact", false);
  ASSERT_NO_FATAL_FAILURE(startDetection(client));
  client.cancelGoal();
  ASSERT_TRUE(waitFor([&] { return client.getState().isDone(); }));
  EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::PREEMPTED) << client.getState().getText();
  EXPECT_TRUE(waitFor([&] { return robotSaid("ended without a contact"); }));
  EXPECT_NE(driverMode(), "TOOL_IN_CONTACT");
}

TEST_F(ScriptCommandServices, ARobotThatReconnectsGetsNothingMeantForItsPreviousConnection)
{
  ToolContactClient client(driver_ + "/tool_contact", false);
  ASSERT_NO_FATAL_FAILURE(startDetection(client));

  // The program leaves (STOPPED): the goal ends with the reason; the simulated operator presses play again.
  auto stop = callService<std_srvs::Trigger>(driver_, "stop_program");
  ASSERT_TRUE(stop.success) << stop.message;
  ASSERT_TRUE(waitFor([&] { return client.getState().isDone(); }));
  EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::ABORTED);
  EXPECT_NE(client.getResult()->message.find("left the script command socket"), std::string::npos)
      << client.getResult()->message;
  ASSERT_TRUE(waitFor([&] { return !programRunning(); }));
  SetToolVoltage::Request voltage;
  voltage.voltage = 12;
  EXPECT_FALSE(callService<SetToolVoltage>(driver_, "set_tool_voltage", voltage).success) << "no robot: refused";
  const std::size_t calls_before = calls_.count();

  ASSERT_TRUE(waitFor([&] { return programRunning(); }, 30.0)) << "the program did not come back";
  ASSERT_TRUE(waitFor([&] { return robotSaid("connected reverse_socket"); }));
  ros::WallDuration(0.5).sleep();
  EXPECT_EQ(calls_.count(), calls_before) << "the new connection got a command given before it";
  EXPECT_NE(driverMode(), "TOOL_IN_CONTACT");
  voltage.voltage = 24;
  EXPECT_TRUE(callService<SetToolVoltage>(driver_, "set_tool_voltage", voltage).success);
  expectNumbers(awaitCall("set_tool_voltage"), { 24 }, "after the reconnect");
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "script_commands_checker");
}
