// rostest checker for the driver's inputs: a loopback robot client connects to the driver's sockets like the robot
// program, the test publishes ROS inputs and asserts on the frames the robot reads, field by field. Run against the
// nodelet in a manager (driver_inputs.test) and against the plain node (node_inputs.test).

#include <cmath>
#include <string>

#include "driver_under_test.h"

namespace ur_reverse_interface
{
namespace
{
using namespace driver_test;

class DriverInputs : public ::testing::Test
{
protected:
  void SetUp() override
  {
    driver_ = std::make_unique<DriverUnderTest>(privateParam("driver", "/driver"));
    driver_->connectRobot();
  }
  void TearDown() override
  {
    driver_->disconnectRobot();
  }
  std::unique_ptr<DriverUnderTest> driver_;
};

TEST_F(DriverInputs, AFreshConnectionOnlyGetsIdleKeepalives)
{
  const std::vector<ReverseFrame> frames = driver_->readFor(ros::WallDuration(0.3));
  ASSERT_GE(frames.size(), 3u) << "keepalives every 50 ms";
  for (const ReverseFrame& frame : frames)
  {
    EXPECT_EQ(frame, (ReverseFrame{ 200, 0, 0, 0, 0, 0, 0, 0 }));
  }
}

TEST_F(DriverInputs, JointPositionsGiveServojAtTheControlRate)
{
  // Message order: elbow, pan, lift, wrist 3, wrist 2, wrist 1.
  driver_->joint_publisher_.publish(jointState({ 0.3, 0.1, -0.2, 0.6, -0.5, 0.4 }));
  const auto frame = driver_->readMode(ControlMode::SERVOJ);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 20, wire(0.1), wire(-0.2), wire(0.3), wire(0.4), wire(-0.5), wire(0.6), 1 }));

  // Streamed every cycle (500 Hz) until the deadman, about 100 ms after the message: some 50 frames.
  int servoj_frames = 1;
  for (const ReverseFrame& next : driver_->readFor(ros::WallDuration(0.5)))
  {
    servoj_frames += next[7] == 1 ? 1 : 0;
  }
  EXPECT_GE(servoj_frames, 10) << "SERVOJ must be streamed every cycle, not once";
  EXPECT_LE(servoj_frames, 80) << "the deadman must end the stream after about 100 ms";
  EXPECT_EQ(driver_->last_frame_[7], 0) << "IDLE after the deadman";
}

TEST_F(DriverInputs, JointVelocitiesGiveSpeedjAndTheDeadmanStopsThem)
{
  driver_->joint_publisher_.publish(jointState({}, { 0.03, 0.01, 0.02, 0.06, 0.05, 0.04 }));
  const auto frame = driver_->readMode(ControlMode::SPEEDJ);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 20, 10000, 20000, 30000, 40000, 50000, 60000, 2 }));
  const auto stopped = driver_->readUntil([](const ReverseFrame& f) { return f[7] == 2 && f[1] == 0; });
  ASSERT_TRUE(stopped) << "the deadman must send zero velocity";
  EXPECT_EQ(*stopped, (ReverseFrame{ 20, 0, 0, 0, 0, 0, 0, 2 }));
  ReverseFrame next;
  ASSERT_EQ(driver_->reverse_.readFrame(next, FRAME_WAIT), ReadResult::OK);
  EXPECT_EQ(next, (ReverseFrame{ 200, 0, 0, 0, 0, 0, 0, 0 })) << "then IDLE";
}

TEST_F(DriverInputs, TwistGivesSpeedl)
{
  geometry_msgs::Twist twist;
  twist.linear.x = 0.05;
  twist.linear.z = -0.02;
  twist.angular.z = 0.1;
  driver_->twist_publisher_.publish(twist);
  const auto frame = driver_->readMode(ControlMode::SPEEDL);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 20, 50000, 0, -20000, 0, 0, 100000, 4 }));
}

TEST_F(DriverInputs, TwistStampedInARotatedFrameIsRotatedIntoTheBase)
{
  tf2_ros::StaticTransformBroadcaster broadcaster;
  geometry_msgs::TransformStamped transform;
  transform.header.stamp = ros::Time::now();
  transform.header.frame_id = "base";
  transform.child_frame_id = "rotated_tool";
  transform.transform.rotation.z = std::sqrt(0.5);  // +90 degrees about z
  transform.transform.rotation.w = std::sqrt(0.5);
  broadcaster.sendTransform(transform);

  geometry_msgs::TwistStamped twist;
  twist.header.frame_id = "rotated_tool";
  twist.twist.linear.x = 0.1;
  twist.twist.angular.x = 0.2;
  const auto rotated = [](const ReverseFrame& f) { return f[7] == 4 && std::abs(f[2] - 100000) <= 1; };
  std::optional<ReverseFrame> frame;
  // The transform reaches the driver asynchronously; until then the twist is refused and nothing is sent.
  ASSERT_TRUE(waitFor([&] {
    twist.header.stamp = ros::Time::now();
    driver_->twist_stamped_publisher_.publish(twist);
    frame = driver_->readUntil(rotated, ros::WallDuration(0.2));
    return frame.has_value();
  }));
  EXPECT_LE(std::abs((*frame)[1]), 1);
  EXPECT_EQ((*frame)[3], 0);
  EXPECT_LE(std::abs((*frame)[4]), 1);
  EXPECT_LE(std::abs((*frame)[5] - 200000), 1);
  EXPECT_EQ((*frame)[6], 0);
}

TEST_F(DriverInputs, TwistStampedInAnUnknownFrameIsRefused)
{
  geometry_msgs::TwistStamped twist;
  twist.header.frame_id = "no_such_frame";
  twist.twist.linear.x = 0.1;
  driver_->twist_stamped_publisher_.publish(twist);
  for (const ReverseFrame& frame : driver_->readFor(ros::WallDuration(0.3)))
  {
    EXPECT_EQ(frame[7], 0) << "an untransformable twist must not move the arm";
  }
}

TEST_F(DriverInputs, PoseGivesPoseWithARotationVector)
{
  geometry_msgs::PoseStamped pose;
  pose.header.frame_id = "base";
  pose.pose.position.x = 0.4;
  pose.pose.position.y = -0.1;
  pose.pose.position.z = 0.3;
  pose.pose.orientation.x = 1.0;  // 180 degrees about x
  driver_->pose_publisher_.publish(pose);
  const auto frame = driver_->readMode(ControlMode::POSE);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 20, 400000, -100000, 300000, wire(M_PI), 0, 0, 5 }));
}

TEST_F(DriverInputs, BadInputsProduceNoFrame)
{
  driver_->joint_publisher_.publish(jointState({ 0, 0, std::nan(""), 0, 0, 0 }));
  sensor_msgs::JointState unknown = jointState({ 0, 0, 0, 0, 0, 0 });
  unknown.name[0] = "gripper";
  driver_->joint_publisher_.publish(unknown);
  geometry_msgs::PoseStamped bad_pose;
  bad_pose.header.frame_id = "base";  // all-zero quaternion
  driver_->pose_publisher_.publish(bad_pose);
  trajectory_msgs::JointTrajectory empty;
  empty.joint_names = mapping::defaultJointNames();
  driver_->trajectory_publisher_.publish(empty);
  for (const ReverseFrame& frame : driver_->readFor(ros::WallDuration(0.5)))
  {
    EXPECT_EQ(frame, (ReverseFrame{ 200, 0, 0, 0, 0, 0, 0, 0 })) << "only keepalives may follow bad inputs";
  }
}

TEST_F(DriverInputs, JointTrajectoryIsAnnouncedSentAndReported)
{
  driver_->trajectory_publisher_.publish(twoPointTrajectory(true));
  const auto start = driver_->readMode(ControlMode::FORWARD);
  ASSERT_TRUE(start);
  EXPECT_EQ(*start, (ReverseFrame{ 200, 1, 2, 0, 0, 0, 0, 3 }));
  for (int k = 1; k <= 2; ++k)
  {
    std::vector<int32_t> fields(core::TRAJECTORY_POINT_FIELDS);
    const std::vector<uint8_t> bytes = driver_->readTrajectoryPoint();
    core::decodeFields(bytes.data(), fields.size(), fields.data());
    EXPECT_EQ(fields[0], wire(0.1 * k));
    EXPECT_EQ(fields[5], wire(0.6 * k));
    EXPECT_EQ(fields[11], k == 1 ? 100000 : 0);
    EXPECT_EQ(fields[18], 500000) << "each segment lasts 0.5 s";
    EXPECT_EQ(fields[19], 1) << "cubic spline";
    EXPECT_EQ(fields[20], 51);
  }
  const auto noop = driver_->readMode(ControlMode::FORWARD);
  ASSERT_TRUE(noop);
  EXPECT_EQ(*noop, (ReverseFrame{ 200, 0, 0, 0, 0, 0, 0, 3 })) << "NOOP keepalive while it runs";

  driver_->sendTrajectoryResult(core::TrajectoryResult::SUCCESS);
  ASSERT_TRUE(waitFor([&] { return !driver_->results().empty(); }));
  EXPECT_EQ(driver_->results(), std::vector<int32_t>{ 0 });
  EXPECT_EQ(driver_->reasons(), std::vector<std::string>{ "reported by the robot program" });
  const auto idle = driver_->readMode(ControlMode::IDLE);
  ASSERT_TRUE(idle);
}

TEST_F(DriverInputs, StreamingSettingsThatWouldMakeTheRobotHaltAreRefused)
{
  // 1 Hz against the 20 ms robot read timeout: the robot would time out between frames.
  dynamic_reconfigure::Reconfigure service;
  dynamic_reconfigure::DoubleParameter rate;
  rate.name = "control_rate";
  rate.value = 1.0;
  service.request.config.doubles.push_back(rate);
  ASSERT_TRUE(ros::service::waitForService(driver_->ns_ + "/set_parameters", ros::Duration(10.0)));
  ASSERT_TRUE(ros::service::call(driver_->ns_ + "/set_parameters", service));
  double result_rate = 0.0;
  for (const auto& entry : service.response.config.doubles)
  {
    if (entry.name == "control_rate")
    {
      result_rate = entry.value;
    }
  }
  EXPECT_EQ(result_rate, 500.0) << "the reconfigure result shows the rate that stays in effect";
  driver_->joint_publisher_.publish(jointState({ 0, 0, 0, 0, 0, 0 }));
  const std::vector<ReverseFrame> frames = driver_->readFor(ros::WallDuration(0.2));
  std::size_t servoj = 0;
  for (const ReverseFrame& frame : frames)
  {
    servoj += frame[7] == static_cast<int32_t>(ControlMode::SERVOJ) ? 1 : 0;
  }
  // About 50 (the 100 ms deadman at 500 Hz); at the refused 1 Hz there would be one at most.
  EXPECT_GT(servoj, 5u) << "still streaming at the control rate";
}

TEST_F(DriverInputs, ANaNRobotProgramSettingIsRefusedAndTheRobotStaysConnected)
{
  ASSERT_TRUE(ros::service::waitForService(driver_->ns_ + "/set_parameters", ros::Duration(10.0)));
  const auto resultOf = [](const dynamic_reconfigure::Reconfigure& service, const std::string& name) {
    for (const auto& entry : service.response.config.doubles)
    {
      if (entry.name == name)
      {
        return entry.value;
      }
    }
    return -1.0;
  };
  dynamic_reconfigure::Reconfigure current;
  ASSERT_TRUE(ros::service::call(driver_->ns_ + "/set_parameters", current));
  const double gain = resultOf(current, "servoj_gain");
  for (const std::string name :
       { "servoj_gain", "servoj_lookahead_time", "speedj_acceleration", "speedl_acceleration", "max_joint_speed" })
  {
    dynamic_reconfigure::Reconfigure service;
    dynamic_reconfigure::DoubleParameter value;
    value.name = name;
    value.value = std::nan("");
    service.request.config.doubles.push_back(value);
    ASSERT_TRUE(ros::service::call(driver_->ns_ + "/set_parameters", service));
    EXPECT_EQ(resultOf(service, name), resultOf(current, name)) << name << ": the result shows the value in effect";
  }
  EXPECT_EQ(resultOf(current, "servoj_gain"), gain);
  // The same connection still gets what the driver streams: the servers were not restarted for the refused values.
  driver_->joint_publisher_.publish(jointState({ 0, 0, 0, 0, 0, 0 }));
  EXPECT_TRUE(driver_->readMode(ControlMode::SERVOJ)) << "the robot was dropped for a refused value";
}

TEST_F(DriverInputs, ATrajectoryInProgressWhenTheRobotDisconnectsFailsWithTheReason)
{
  driver_->trajectory_publisher_.publish(twoPointTrajectory(true));
  ASSERT_TRUE(driver_->readMode(ControlMode::FORWARD));
  driver_->disconnectRobot();
  ASSERT_TRUE(waitFor([&] { return !driver_->results().empty(); })) << "nobody may wait for it forever";
  EXPECT_EQ(driver_->results(), std::vector<int32_t>{ 2 });
  EXPECT_NE(driver_->reasons().at(0).find("the robot program disconnected while the trajectory ran"), std::string::npos)
      << driver_->reasons().at(0);
  ASSERT_NO_FATAL_FAILURE(driver_->connectRobot());
}

TEST_F(DriverInputs, APositionsOnlyTrajectoryIsSentAsJointPoints)
{
  driver_->trajectory_publisher_.publish(twoPointTrajectory(false));
  ASSERT_TRUE(driver_->readMode(ControlMode::FORWARD));
  for (int k = 1; k <= 2; ++k)
  {
    std::vector<int32_t> fields(core::TRAJECTORY_POINT_FIELDS);
    const std::vector<uint8_t> bytes = driver_->readTrajectoryPoint();
    core::decodeFields(bytes.data(), fields.size(), fields.data());
    EXPECT_EQ(fields[20], 0) << "joint point";
    EXPECT_EQ(fields[2], wire(0.3 * k));
  }
  const auto cancel = driver_->call<std_srvs::Trigger>("cancel_trajectory");
  EXPECT_TRUE(cancel.success) << cancel.message;
  const auto frame = driver_->readUntil([](const ReverseFrame& f) { return f[7] == 3 && f[1] == -1; });
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 200, -1, 0, 0, 0, 0, 0, 3 }));
  driver_->sendTrajectoryResult(core::TrajectoryResult::CANCELED);
  ASSERT_TRUE(waitFor([&] { return !driver_->results().empty(); }));
  EXPECT_EQ(driver_->results(), std::vector<int32_t>{ 1 });
}

TEST_F(DriverInputs, CancelWithoutATrajectoryFails)
{
  const auto response = driver_->call<std_srvs::Trigger>("cancel_trajectory");
  EXPECT_FALSE(response.success);
  EXPECT_EQ(response.message, "no trajectory is running");
}

TEST_F(DriverInputs, FreedriveStartKeepaliveStop)
{
  std_srvs::SetBool::Request start;
  start.data = true;
  EXPECT_TRUE(driver_->call<std_srvs::SetBool>("set_freedrive", start).success);
  const auto started = driver_->readMode(ControlMode::FREEDRIVE);
  ASSERT_TRUE(started);
  EXPECT_EQ(*started, (ReverseFrame{ 200, 1, 0, 0, 0, 0, 0, 6 }));
  const auto noop = driver_->readMode(ControlMode::FREEDRIVE);
  ASSERT_TRUE(noop);
  EXPECT_EQ(*noop, (ReverseFrame{ 200, 0, 0, 0, 0, 0, 0, 6 }));
  std_srvs::SetBool::Request stop;
  stop.data = false;
  EXPECT_TRUE(driver_->call<std_srvs::SetBool>("set_freedrive", stop).success);
  const auto stopped = driver_->readUntil([](const ReverseFrame& f) { return f[7] == 6 && f[1] == -1; });
  ASSERT_TRUE(stopped);
  const auto idle = driver_->readMode(ControlMode::IDLE);
  ASSERT_TRUE(idle);
}

TEST_F(DriverInputs, StopAndStopProgram)
{
  driver_->joint_publisher_.publish(jointState({}, { 0, 0, 0, 0, 0, 0.1 }));
  ASSERT_TRUE(driver_->readMode(ControlMode::SPEEDJ));
  EXPECT_TRUE(driver_->call<std_srvs::Trigger>("stop").success);
  const auto idle = driver_->readMode(ControlMode::IDLE);
  ASSERT_TRUE(idle);
  EXPECT_TRUE(driver_->call<std_srvs::Trigger>("stop_program").success);
  const auto stopped = driver_->readMode(ControlMode::STOPPED);
  ASSERT_TRUE(stopped);
  EXPECT_EQ(*stopped, (ReverseFrame{ 100, 0, 0, 0, 0, 0, 0, -2 }));
}

TEST_F(DriverInputs, StatusTopicsShowWhatIsSent)
{
  struct Seen
  {
    std::mutex mutex;
    std::vector<ReverseFrameStamped> sent;
    std::vector<int32_t> modes;
  };
  // ROS keeps `seen` alive while a callback runs and skips the callbacks once it is gone (a tracked object).
  const auto seen = boost::make_shared<Seen>();
  std::mutex& mutex = seen->mutex;
  std::vector<ReverseFrameStamped>& sent = seen->sent;
  std::vector<int32_t>& modes = seen->modes;
  ros::NodeHandle nh(driver_->ns_);
  Seen* const raw = seen.get();
  ros::Subscriber sent_subscriber = nh.subscribe<ReverseFrameStamped>(
      "sent_frames", 1000,
      [raw](const ReverseFrameStamped::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(raw->mutex);
        raw->sent.push_back(*m);
      },
      seen);
  ros::Subscriber mode_subscriber = nh.subscribe<ControlModeState>(
      "control_mode", 10,
      [raw](const ControlModeState::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(raw->mutex);
        raw->modes.push_back(m->mode);
      },
      seen);
  ASSERT_TRUE(
      waitFor([&] { return sent_subscriber.getNumPublishers() > 0 && mode_subscriber.getNumPublishers() > 0; }));
  // The driver notices the subscriber at its next status tick; keep commanding until frames show up.
  ASSERT_TRUE(waitFor([&] {
    driver_->joint_publisher_.publish(jointState({ 0.3, 0.1, -0.2, 0.6, -0.5, 0.4 }));
    driver_->readFor(ros::WallDuration(0.02));
    std::lock_guard<std::mutex> lock(mutex);
    for (const ReverseFrameStamped& frame : sent)
    {
      if (frame.mode == 1)
      {
        return true;
      }
    }
    return false;
  }));
  std::lock_guard<std::mutex> lock(mutex);
  for (const ReverseFrameStamped& frame : sent)
  {
    if (frame.mode != 1)
    {
      continue;
    }
    EXPECT_EQ(frame.mode_name, "SERVOJ");
    EXPECT_EQ(frame.read_timeout_ms, 20);
    EXPECT_EQ(frame.fields[0], wire(0.1));
    EXPECT_DOUBLE_EQ(frame.values[2], 0.3);
    break;
  }
  ASSERT_FALSE(modes.empty()) << "control_mode is latched";
}

TEST_F(DriverInputs, RejectionsAreCountedInDiagnosticsByReason)
{
  struct Seen
  {
    std::mutex mutex;
    std::string non_finite_count;
  };
  const auto seen = boost::make_shared<Seen>();
  std::mutex& mutex = seen->mutex;
  std::string& non_finite_count = seen->non_finite_count;
  Seen* const raw = seen.get();
  const std::string driver_name = driver_->ns_.substr(1);
  ros::NodeHandle nh;
  ros::Subscriber subscriber = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10,
      [raw, driver_name](const diagnostic_msgs::DiagnosticArray::ConstPtr& message) {
        for (const auto& status : message->status)
        {
          if (status.name.find(driver_name) == std::string::npos)
          {
            continue;
          }
          for (const auto& entry : status.values)
          {
            if (entry.key == "rejected input: non_finite")
            {
              std::lock_guard<std::mutex> lock(raw->mutex);
              raw->non_finite_count = entry.value;
            }
          }
        }
      },
      seen);
  const auto count = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return non_finite_count.empty() ? -1 : std::stoi(non_finite_count);
  };
  ASSERT_TRUE(waitFor([&] { return count() >= 0; })) << "no diagnostics from the driver";
  const int before = count();
  driver_->joint_publisher_.publish(jointState({ 0, 0, 0, std::nan(""), 0, 0 }));
  EXPECT_TRUE(waitFor([&] { return count() == before + 1; })) << "the NaN command must be counted";
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_driver_inputs");
}
