// rostest checker with the simulated URScript controller: the driver and the simulator run as in a cell (the
// controller fetches the served program from the script sender, checks it and runs it against a simulated UR5e); the
// test publishes inputs and asserts, field by field, on the frames the program read (received_frames), including the
// timeout field and the frame rate, and on what the arm did (joint_states, tcp_pose) and how the program ended
// (program_state, textmsg).
//
// Parameters (private): driver (default /driver), robot (default /robot), driver_process (the name of the process
// that runs the driver, for pausing it; default driver_manager).

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <signal.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <atomic>
#include <boost/make_shared.hpp>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

#include "rostest_helpers.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/TrajectoryExecutionResult.h"
#include "ur_reverse_interface/URScriptProgramState.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace
{
using Frame = ReverseFrameStamped;

using rostest_helpers::jointCommandOf;
using rostest_helpers::wire;

/// waitFor() with the timeout in seconds.
bool waitFor(const std::function<bool()>& condition, double seconds = 10.0)
{
  return rostest_helpers::waitFor(condition, ros::WallDuration(seconds));
}

std::vector<int32_t> fieldsOf(const Frame& frame)
{
  return { frame.read_timeout_ms, frame.fields[0], frame.fields[1], frame.fields[2],
           frame.fields[3],       frame.fields[4], frame.fields[5], frame.mode };
}

class SimulatorFrames : public rostest_helpers::CellTest
{
protected:
  void SetUp() override
  {
    // The callbacks only touch record_, which ROS keeps alive while one runs (a tracked object), so none can reach
    // a finished test's state.
    Record* const record = record_.get();
    frames_subscriber_ = rostest_helpers::subscribeLocked<Frame>(
        nh_, robot_ + "/received_frames", 10000, record_, [](Record& r, const Frame& m) { r.frames.push_back(m); });
    connected_subscriber_ = nh_.subscribe<std_msgs::Bool>(
        robot_ + "/connected", 10, [record](const std_msgs::Bool::ConstPtr& m) { record->robot_connected = m->data; },
        record_);
    running_subscriber_ = nh_.subscribe<std_msgs::Bool>(
        driver_ + "/robot_program_running", 10,
        [record](const std_msgs::Bool::ConstPtr& m) { record->program_running = m->data; }, record_);
    result_subscriber_ = rostest_helpers::subscribeLocked<TrajectoryExecutionResult>(
        nh_, driver_ + "/trajectory_result", 10, record_,
        [](Record& r, const TrajectoryExecutionResult& m) { r.results.push_back(m.name); });
    joint_state_subscriber_ = rostest_helpers::subscribeLocked<sensor_msgs::JointState>(
        nh_, robot_ + "/joint_states", 10, record_, [](Record& r, const sensor_msgs::JointState& m) {
          r.joints = m;
          ++r.joint_states_received;
        });
    tcp_subscriber_ = rostest_helpers::subscribeLocked<geometry_msgs::PoseStamped>(
        nh_, robot_ + "/tcp_pose", 10, record_, [](Record& r, const geometry_msgs::PoseStamped& m) { r.tcp = m; });
    state_subscriber_ = rostest_helpers::subscribeLocked<URScriptProgramState>(
        nh_, robot_ + "/program_state", 100, record_,
        [](Record& r, const URScriptProgramState& m) { r.states.push_back(m); });
    textmsg_subscriber_ = rostest_helpers::subscribeLocked<std_msgs::String>(
        nh_, robot_ + "/textmsg", 1000, record_,
        [](Record& r, const std_msgs::String& m) { r.messages.push_back(m.data); });
    joints_ = nh_.advertise<sensor_msgs::JointState>(driver_ + "/joint_command", 10);
    twists_ = nh_.advertise<geometry_msgs::TwistStamped>(driver_ + "/twist_stamped_command", 10);
    plain_twists_ = nh_.advertise<geometry_msgs::Twist>(driver_ + "/twist_command", 10);
    poses_ = nh_.advertise<geometry_msgs::PoseStamped>(driver_ + "/pose_command", 10);
    trajectories_ = nh_.advertise<trajectory_msgs::JointTrajectory>(driver_ + "/joint_trajectory", 10);
    ASSERT_TRUE(waitFor([&] { return robot_connected_.load() && program_running_.load(); }, 30.0))
        << "the simulated robot did not connect to the driver";
    ASSERT_TRUE(waitFor([&] {
      std::lock_guard<std::mutex> lock(mutex_);
      return record_->joints.position.size() == 6 && !record_->tcp.header.frame_id.empty();
    })) << "no joint_states or tcp_pose from the simulated robot";
    ASSERT_TRUE(waitFor([&] {
      return frames_subscriber_.getNumPublishers() > 0 && joints_.getNumSubscribers() > 0 &&
             twists_.getNumSubscribers() > 0 && plain_twists_.getNumSubscribers() > 0 &&
             poses_.getNumSubscribers() > 0 && trajectories_.getNumSubscribers() > 0;
    }));
    // Start from IDLE with the deadman long expired, and a record that has begun.
    ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 0; }));
    clear();
  }

  void clear()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    frames_.clear();
    results_.clear();
    record_->states.clear();
    record_->messages.clear();
  }

  std::vector<double> jointPositions()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return record_->joints.position;
  }

  std::vector<double> jointVelocities()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return record_->joints.velocity;
  }

  geometry_msgs::Pose tcpPose()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return record_->tcp.pose;
  }

  /// Waits until the arm stands still: every joint below 1e-6 rad/s in a joint_states message published after now
  /// (the second one from now: the first may have been on its way already).
  bool waitForRest(double seconds = 5.0)
  {
    uint64_t received_before = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      received_before = record_->joint_states_received;
    }
    return waitFor(
        [&] {
          std::lock_guard<std::mutex> lock(mutex_);
          const std::vector<double>& velocities = record_->joints.velocity;
          return record_->joint_states_received >= received_before + 2 && velocities.size() == 6 &&
                 std::all_of(velocities.begin(), velocities.end(), [](double v) { return std::fabs(v) < 1e-6; });
        },
        seconds);
  }

  /// Waits for an IDLE frame the robot read after the first frame of @p motion_mode (an IDLE keepalive from before
  /// the motion does not count).
  bool waitForIdleAfter(int32_t motion_mode, double seconds = 10.0)
  {
    return waitFor(
        [&] {
          bool motion_seen = false;
          for (const Frame& frame : frames())
          {
            motion_seen = motion_seen || frame.mode == motion_mode;
            if (motion_seen && frame.mode == 0)
            {
              return true;
            }
          }
          return false;
        },
        seconds);
  }

  bool hasState(const std::string& state)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& message : record_->states)
    {
      if (message.state == state)
      {
        return true;
      }
    }
    return false;
  }

  std::string statesSeen()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string seen;
    for (const auto& message : record_->states)
    {
      seen += message.state + (message.reason.empty() ? "" : " (" + message.reason + ")") + "; ";
    }
    return seen;
  }

  bool hasMessage(const std::string& text)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& message : record_->messages)
    {
      if (message.find(text) != std::string::npos)
      {
        return true;
      }
    }
    return false;
  }

  /// No program stop so far: the robot program kept running through the test.
  void expectNoProgramEnd()
  {
    for (const char* state : { "HALTED", "RUNTIME_ERROR", "PROTECTIVE_STOP", "FINISHED" })
    {
      EXPECT_FALSE(hasState(state)) << statesSeen();
    }
  }

  std::vector<Frame> frames()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_;
  }

  bool waitForFrame(const std::function<bool(const Frame&)>& wanted, double seconds = 10.0)
  {
    return waitFor(
        [&] {
          for (const Frame& frame : frames())
          {
            if (wanted(frame))
            {
              return true;
            }
          }
          return false;
        },
        seconds);
  }

  std::vector<Frame> framesOfMode(int32_t mode)
  {
    std::vector<Frame> selected;
    for (const Frame& frame : frames())
    {
      if (frame.mode == mode)
      {
        selected.push_back(frame);
      }
    }
    return selected;
  }

  bool waitForResult(const std::string& name, double seconds = 10.0)
  {
    return waitFor(
        [&] {
          std::lock_guard<std::mutex> lock(mutex_);
          return !results_.empty() && results_.back() == name;
        },
        seconds);
  }

  static sensor_msgs::JointState jointCommand(const std::vector<double>& positions,
                                              const std::vector<double>& velocities = {})
  {
    sensor_msgs::JointState message;
    message.name = mapping::defaultJointNames();
    message.position = positions;
    message.velocity = velocities;
    return message;
  }

  template <typename Service>
  typename Service::Response call(const std::string& name, const typename Service::Request& request = {})
  {
    return rostest_helpers::callService<Service>(driver_, name, request);
  }

  ros::NodeHandle nh_;
  ros::Subscriber frames_subscriber_;
  ros::Subscriber connected_subscriber_;
  ros::Subscriber running_subscriber_;
  ros::Subscriber result_subscriber_;
  ros::Subscriber joint_state_subscriber_;
  ros::Subscriber tcp_subscriber_;
  ros::Subscriber state_subscriber_;
  ros::Subscriber textmsg_subscriber_;
  ros::Publisher joints_;
  ros::Publisher twists_;
  ros::Publisher plain_twists_;
  ros::Publisher poses_;
  ros::Publisher trajectories_;
  struct Record
  {
    std::atomic<bool> robot_connected{ false };
    std::atomic<bool> program_running{ false };
    std::mutex mutex;
    std::vector<Frame> frames;
    std::vector<std::string> results;
    sensor_msgs::JointState joints;
    uint64_t joint_states_received = 0;
    geometry_msgs::PoseStamped tcp;
    std::vector<URScriptProgramState> states;
    std::vector<std::string> messages;
  };
  boost::shared_ptr<Record> record_ = boost::make_shared<Record>();
  std::atomic<bool>& robot_connected_ = record_->robot_connected;
  std::atomic<bool>& program_running_ = record_->program_running;
  std::mutex& mutex_ = record_->mutex;
  std::vector<Frame>& frames_ = record_->frames;
  std::vector<std::string>& results_ = record_->results;
};

TEST_F(SimulatorFrames, IdleKeepalivesKeepTheRobotAlive)
{
  const std::vector<double> before = jointPositions();
  ASSERT_TRUE(waitFor([&] { return frames().size() >= 5; })) << "a keepalive every 50 ms";
  const std::vector<Frame> received = frames();
  for (const Frame& frame : received)
  {
    EXPECT_EQ(fieldsOf(frame), (std::vector<int32_t>{ 200, 0, 0, 0, 0, 0, 0, 0 }));
  }
  EXPECT_EQ(jointPositions(), before) << "IDLE holds the arm";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, JointPositionsAreStreamedAsServojAndTheArmTracksThem)
{
  const std::vector<double> start = jointPositions();
  const std::vector<double> target{ 0.1, -1.4, 1.5, -1.6, -1.5, 0.2 };
  // At the control rate, as a ROS controller streams: two seconds from where the arm is to the target (at most
  // 0.1 rad/s), then half a second holding it. Slow enough that a stalled publisher's next target stays within the
  // jump guard's budget (the joint speed limit over the periods since the last target, at most five).
  ros::WallRate rate(500.0);
  for (int i = 1; i <= 1250; ++i)
  {
    const double fraction = std::min(1.0, i / 1000.0);
    std::vector<double> q(6);
    for (std::size_t j = 0; j < 6; ++j)
    {
      q[j] = start[j] + (target[j] - start[j]) * fraction;
    }
    joints_.publish(jointCommand(i >= 1000 ? target : q));
    rate.sleep();
  }
  EXPECT_TRUE(waitForIdleAfter(1)) << "IDLE after the deadman";
  const std::vector<Frame> servoj = framesOfMode(1);
  // 1250 published over 2.5 s, a frame every 2 ms cycle while they come: on an idle machine about 1250 read. The
  // simulated controller drops steps it cannot catch up with on a loaded one (and the stamps are its read times), so
  // only a rate far below the control rate is a failure here; the schedule's rate is held exactly in virtual time
  // (SendSchedule, StreamingLoopTest). Never above it: the controller's clock does not run ahead of the PC's.
  ASSERT_GE(servoj.size(), 500u);
  EXPECT_EQ(fieldsOf(servoj.back()),
            (std::vector<int32_t>{ 20, wire(0.1), wire(-1.4), wire(1.5), wire(-1.6), wire(-1.5), wire(0.2), 1 }));
  const double span = (servoj.back().header.stamp - servoj.front().header.stamp).toSec();
  const double frame_rate = static_cast<double>(servoj.size() - 1) / span;
  EXPECT_GT(frame_rate, 200.0) << "SERVOJ must arrive at the 500 Hz control rate";
  EXPECT_LT(frame_rate, 550.0) << "SERVOJ must arrive at the 500 Hz control rate";
  ASSERT_TRUE(waitForRest());
  const std::vector<double> reached = jointPositions();
  for (std::size_t j = 0; j < 6; ++j)
  {
    EXPECT_NEAR(reached[j], target[j], 1e-3) << "joint " << j;
  }
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, TheDeadmanStopsSpeedjWithinItsTimeoutAndTheArmMoved)
{
  const std::vector<double> start = jointPositions();
  joints_.publish(jointCommand({}, { 0.05, 0, 0, 0, 0, -0.05 }));
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 2 && f.fields[0] == 0; }));
  ASSERT_TRUE(waitFor([&] {
    const auto received = frames();
    return !received.empty() && received.back().mode == 0;
  }));
  const std::vector<Frame> received = frames();
  std::size_t first_speedj = received.size();
  std::size_t zero_speedj = received.size();
  for (std::size_t i = 0; i < received.size(); ++i)
  {
    if (received[i].mode == 2 && first_speedj == received.size())
    {
      first_speedj = i;
      EXPECT_EQ(fieldsOf(received[i]), (std::vector<int32_t>{ 20, 50000, 0, 0, 0, 0, -50000, 2 }));
    }
    if (received[i].mode == 2 && received[i].fields[0] == 0)
    {
      zero_speedj = i;
      EXPECT_EQ(fieldsOf(received[i]), (std::vector<int32_t>{ 20, 0, 0, 0, 0, 0, 0, 2 }));
      break;
    }
  }
  ASSERT_LT(first_speedj, zero_speedj);
  // The one message streams until the 100 ms command timeout: 50 cycles at 500 Hz, so no more than that many SPEEDJ
  // frames before the zero one, however slow the machine (a loaded one has the driver hold some back, never send
  // more). A deadman ten times too late would give hundreds.
  EXPECT_LE(zero_speedj - first_speedj, 60u) << "SPEEDJ frames before the deadman's zero velocity";
  ASSERT_LT(zero_speedj + 1, received.size());
  EXPECT_EQ(received[zero_speedj + 1].mode, 0) << "IDLE right after the zero velocity";
  // The stamps are the simulated controller's read times: about the 100 ms command timeout apart on an idle machine;
  // the timeout itself is held in virtual time (FrameChooser). Here: the zero velocity did not come at once, and came.
  const double stopped_after = (received[zero_speedj].header.stamp - received[first_speedj].header.stamp).toSec();
  EXPECT_GT(stopped_after, 0.02) << "command_timeout is 100 ms";
  EXPECT_LT(stopped_after, 5.0) << "command_timeout is 100 ms";
  ASSERT_TRUE(waitForRest());
  const std::vector<double> end = jointPositions();
  // 0.05 rad/s for about the 100 ms command timeout: 5 mrad on an idle machine. Never faster than commanded, for no
  // longer than the reads were apart (plus the steps a late controller catches up on and its stop).
  EXPECT_GT(end[0] - start[0], 5e-4) << "the arm moved";
  EXPECT_LT(end[0] - start[0], 0.05 * (stopped_after + 0.05));
  EXPECT_NEAR(end[5] - start[5], -(end[0] - start[0]), 1e-6);
  EXPECT_NEAR(end[2], start[2], 1e-9);
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, ATwistBecomesSpeedlAndMovesTheTcpAlongIt)
{
  const geometry_msgs::Pose start = tcpPose();
  geometry_msgs::Twist twist;
  twist.linear.x = -0.03;
  twist.angular.z = 0.2;
  plain_twists_.publish(twist);
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 4; }));
  EXPECT_EQ(fieldsOf(framesOfMode(4).front()), (std::vector<int32_t>{ 20, -30000, 0, 0, 0, 0, 200000, 4 }));
  ASSERT_TRUE(waitForIdleAfter(4));
  ASSERT_TRUE(waitForRest());
  const geometry_msgs::Pose end = tcpPose();
  // About 100 ms at -0.03 m/s along base x before the deadman: 3 mm on an idle machine (how long is FrameChooser's,
  // in virtual time), and nothing along y or z. The deadman's stop is waitForRest() above.
  EXPECT_LT(end.position.x - start.position.x, -3e-4);
  EXPECT_GT(end.position.x - start.position.x, -0.03);
  EXPECT_NEAR(end.position.y, start.position.y, 3e-4);
  EXPECT_NEAR(end.position.z, start.position.z, 3e-4);
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, ARotatedTwistIsRotatedIntoTheBase)
{
  const geometry_msgs::Pose start = tcpPose();
  tf2_ros::StaticTransformBroadcaster broadcaster;
  geometry_msgs::TransformStamped transform;
  transform.header.stamp = ros::Time::now();
  transform.header.frame_id = "base";
  transform.child_frame_id = "camera";
  transform.transform.rotation.x = 1.0;  // 180 degrees about x: y and z flip
  broadcaster.sendTransform(transform);
  geometry_msgs::TwistStamped twist;
  twist.header.frame_id = "camera";
  twist.twist.linear.y = 0.02;
  twist.twist.angular.z = 0.1;
  ASSERT_TRUE(waitFor([&] {
    twists_.publish(twist);
    ros::WallDuration(0.05).sleep();
    return !framesOfMode(4).empty();
  }));
  EXPECT_EQ(fieldsOf(framesOfMode(4).front()), (std::vector<int32_t>{ 20, 0, -20000, 0, 0, 0, -100000, 4 }));
  ASSERT_TRUE(waitForIdleAfter(4));
  ASSERT_TRUE(waitForRest());
  EXPECT_LT(tcpPose().position.y - start.position.y, -2e-4) << "the TCP moved along -y of the base";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, APoseBecomesPoseAndTheArmReachesIt)
{
  const geometry_msgs::Pose start = tcpPose();
  geometry_msgs::PoseStamped pose;
  pose.header.frame_id = "base";
  pose.pose = start;
  ros::WallRate rate(100.0);
  // 2 cm along base x in one second, then hold.
  for (int i = 1; i <= 130; ++i)
  {
    pose.pose.position.x = start.position.x + 0.02 * std::min(1.0, i / 100.0);
    poses_.publish(pose);
    rate.sleep();
  }
  ASSERT_TRUE(waitForIdleAfter(5));
  // 1.3 s of poses, a frame every 2 ms cycle while they come: about 650 read on an idle machine; fewer where a loaded
  // machine makes the controller drop steps.
  const std::vector<Frame> frames_of_pose = framesOfMode(5);
  ASSERT_GE(frames_of_pose.size(), 150u);
  const Frame& last = frames_of_pose.back();
  EXPECT_EQ(last.read_timeout_ms, 20);
  EXPECT_EQ(last.fields[0], wire(start.position.x + 0.02));
  EXPECT_EQ(last.fields[1], wire(start.position.y));
  EXPECT_EQ(last.fields[2], wire(start.position.z));
  ASSERT_TRUE(waitForRest());
  const geometry_msgs::Pose end = tcpPose();
  EXPECT_NEAR(end.position.x, start.position.x + 0.02, 1e-4);
  EXPECT_NEAR(end.position.y, start.position.y, 1e-4);
  EXPECT_NEAR(end.position.z, start.position.z, 1e-4);
  EXPECT_NEAR(std::fabs(end.orientation.x * start.orientation.x + end.orientation.y * start.orientation.y +
                        end.orientation.z * start.orientation.z + end.orientation.w * start.orientation.w),
              1.0, 1e-6)
      << "orientation kept";
  expectNoProgramEnd();
}

trajectory_msgs::JointTrajectory trajectory(int points, double seconds_per_point)
{
  trajectory_msgs::JointTrajectory message;
  message.joint_names = mapping::defaultJointNames();
  for (int k = 1; k <= points; ++k)
  {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions = { 0.05 * k, -1.5, 1.5, -1.5, -1.5, 0.0 };
    point.time_from_start = ros::Duration(seconds_per_point * k);
    message.points.push_back(point);
  }
  return message;
}

TEST_F(SimulatorFrames, ATrajectoryIsAnnouncedExecutedInItsTimeAndReported)
{
  trajectories_.publish(trajectory(3, 0.2));
  ASSERT_TRUE(waitForResult("SUCCESS"));
  const ros::Time finished = ros::Time::now();
  const std::vector<Frame> forward = framesOfMode(3);
  ASSERT_GE(forward.size(), 2u);
  EXPECT_EQ(fieldsOf(forward.front()), (std::vector<int32_t>{ 200, 1, 3, 0, 0, 0, 0, 3 }));
  EXPECT_EQ(fieldsOf(forward[1]), (std::vector<int32_t>{ 200, 0, 0, 0, 0, 0, 0, 3 })) << "NOOP while it runs";
  // Wall time, at least the robot's (its clock never runs ahead); exact in robot steps in ServedProgramTest. The upper
  // bound leaves room for a loaded machine's dropped controller steps and only catches a result that waits for
  // something else (a timeout, the next trajectory).
  const double took = (finished - forward.front().header.stamp).toSec();
  EXPECT_GT(took, 0.55) << "three segments of 0.2 s";
  EXPECT_LT(took, 3 * 0.6) << "three segments of 0.2 s";
  EXPECT_TRUE(waitForIdleAfter(3)) << "IDLE after the result";
  ASSERT_TRUE(waitForRest());
  const std::vector<double> end = jointPositions();
  const std::vector<double> last{ 0.15, -1.5, 1.5, -1.5, -1.5, 0.0 };
  for (std::size_t j = 0; j < 6; ++j)
  {
    EXPECT_NEAR(end[j], last[j], 1e-5) << "joint " << j;
  }
  EXPECT_TRUE(hasMessage("trajectory finished with result 0"));
  expectNoProgramEnd();
}

/// A trajectory from where the arm is, with velocities (cubic) or velocities and accelerations (quintic).
trajectory_msgs::JointTrajectory splineTrajectory(const std::vector<double>& start, bool quintic)
{
  trajectory_msgs::JointTrajectory message;
  message.joint_names = mapping::defaultJointNames();
  for (int k = 1; k <= 4; ++k)
  {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions = start;
    point.positions[0] += 0.04 * k;
    point.positions[4] -= 0.02 * k;
    point.velocities.assign(6, 0.0);
    if (k < 4)
    {
      point.velocities[0] = 0.16;
      point.velocities[4] = -0.08;
    }
    if (quintic)
    {
      point.accelerations.assign(6, 0.0);
    }
    point.time_from_start = ros::Duration(0.25 * k);
    message.points.push_back(point);
  }
  return message;
}

TEST_F(SimulatorFrames, CubicAndQuinticTrajectoriesEndWithSuccessAtTheirEndTime)
{
  for (bool quintic : { false, true })
  {
    SCOPED_TRACE(quintic ? "quintic" : "cubic");
    clear();
    const std::vector<double> start = jointPositions();
    const trajectory_msgs::JointTrajectory message = splineTrajectory(start, quintic);
    trajectories_.publish(message);
    ASSERT_TRUE(waitForResult("SUCCESS")) << statesSeen();
    const ros::Time finished = ros::Time::now();
    const std::vector<Frame> forward = framesOfMode(3);
    ASSERT_FALSE(forward.empty());
    EXPECT_EQ(fieldsOf(forward.front()), (std::vector<int32_t>{ 200, 1, 4, 0, 0, 0, 0, 3 }));
    const double took = (finished - forward.front().header.stamp).toSec();  // as for the joint trajectory above
    EXPECT_GT(took, 0.95) << "four segments of 0.25 s";
    EXPECT_LT(took, 3 * 1.0) << "four segments of 0.25 s";
    ASSERT_TRUE(waitForRest());
    const std::vector<double> end = jointPositions();
    // Within the program's end-of-trajectory settle: the arm trails servoj's target, and is stopped once it is slow
    // there (tens of microradians away).
    EXPECT_NEAR(end[0], message.points.back().positions[0], 1e-4);
    EXPECT_NEAR(end[4], message.points.back().positions[4], 1e-4);
    expectNoProgramEnd();
  }
}

TEST_F(SimulatorFrames, PauseAndResumeKeepTheProgramAndItsConnections)
{
  const auto paused = rostest_helpers::callService<std_srvs::Trigger>(robot_, "pause", {});
  EXPECT_TRUE(paused.success) << paused.message;
  ASSERT_TRUE(waitFor([&] { return hasState("PAUSED"); })) << statesSeen();
  ros::WallDuration(0.1).sleep();
  EXPECT_TRUE(program_running_.load()) << "the sockets stay open while paused";
  const auto resumed = rostest_helpers::callService<std_srvs::Trigger>(robot_, "resume", {});
  EXPECT_TRUE(resumed.success) << resumed.message;
  clear();
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 0; })) << "the program reads again";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, APausedProgramGetsNoPileOfFramesAndGoesOnWithTheCurrentCommand)
{
  // Shared with the callback, which may still run while the subscriber shuts down.
  auto behind_reported = std::make_shared<std::atomic<bool>>(false);
  ros::Subscriber diagnostics = nh_.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [behind_reported](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
        for (const auto& status : m->status)
        {
          if (status.level == diagnostic_msgs::DiagnosticStatus::WARN &&
              status.message.find("robot program behind") != std::string::npos)
          {
            *behind_reported = true;
          }
        }
      });
  constexpr double BEFORE = 0.05;
  constexpr double AFTER = -0.05;
  // A publisher at 500 Hz, as a servo node would keep sending while the program is paused on the pendant.
  const auto publish_for = [&](double velocity, double seconds) {
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
    ros::WallRate rate(500.0);
    while (ros::WallTime::now() < end)
    {
      joints_.publish(jointCommand({}, { velocity, 0, 0, 0, 0, 0 }));
      rate.sleep();
    }
  };
  publish_for(BEFORE, 0.3);
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 2; })) << "streaming SPEEDJ";
  const auto paused = rostest_helpers::callService<std_srvs::Trigger>(robot_, "pause", {});
  ASSERT_TRUE(paused.success) << paused.message;
  ASSERT_TRUE(waitFor([&] { return hasState("PAUSED"); })) << statesSeen();
  // Frames read before the pause may still be on their way here (another topic than the state): those read after it
  // are the ones stamped from now on.
  const ros::Time paused_seen = ros::Time::now();
  clear();  // from here on: what the program reads after the resume
  publish_for(BEFORE, 1.5);
  publish_for(AFTER, 0.1);
  for (const Frame& frame : frames())
  {
    EXPECT_LT(frame.header.stamp, paused_seen) << "the program read while paused";
  }
  EXPECT_TRUE(waitFor([&] { return behind_reported->load(); }))
      << "no diagnostics WARN for a robot program that does not read";
  const auto resumed = rostest_helpers::callService<std_srvs::Trigger>(robot_, "resume", {});
  ASSERT_TRUE(resumed.success) << resumed.message;
  publish_for(AFTER, 0.3);
  const int32_t after_wire = static_cast<int32_t>(std::lround(AFTER * 1e6));
  ASSERT_TRUE(waitForFrame([&](const Frame& f) { return f.mode == 2 && f.fields[0] == after_wire; }));

  // 750 frames were published during the pause; the program finds no more than the few in flight from before it.
  int waiting_frames = 0;
  for (const Frame& frame : frames())
  {
    if (frame.header.stamp < paused_seen)
    {
      continue;  // read before the pause
    }
    if (frame.mode == 2 && frame.fields[0] == after_wire)
    {
      break;
    }
    ++waiting_frames;
  }
  EXPECT_LE(waiting_frames, 4) << "frames from before the resume read after it";
  EXPECT_TRUE(waitFor([&] { return jointVelocities().size() == 6 && jointVelocities()[0] < -0.04; }))
      << "the arm follows the command given during the pause";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, CancelStopsATrajectoryWhereItIs)
{
  const double start = jointPositions()[0];
  const double first_target = 0.05;
  trajectories_.publish(trajectory(3, 2.0));
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 3; }));
  ASSERT_TRUE(waitFor([&] { return std::fabs(jointPositions()[0] - start) > 0.01; })) << "the arm started moving";
  const auto response = call<std_srvs::Trigger>("cancel_trajectory");
  EXPECT_TRUE(response.success) << response.message;
  ASSERT_TRUE(waitForResult("CANCELED", 3.0));
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 3 && f.fields[0] == -1; }));
  ASSERT_TRUE(waitForRest());
  const double stopped_at = jointPositions()[0];
  EXPECT_GT(std::fabs(stopped_at - start), 0.01) << "it moved";
  EXPECT_GT(std::fabs(stopped_at - first_target), 0.01) << "stopped short of the first point's target";
  EXPECT_LT(std::fabs(stopped_at - start), std::fabs(first_target - start)) << "on the way, not past it";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, FreedriveStartNoopStop)
{
  std_srvs::SetBool::Request request;
  request.data = true;
  EXPECT_TRUE(call<std_srvs::SetBool>("set_freedrive", request).success);
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 6 && f.fields[0] == 0; }));
  request.data = false;
  EXPECT_TRUE(call<std_srvs::SetBool>("set_freedrive", request).success);
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 6 && f.fields[0] == -1; }));
  const std::vector<Frame> freedrive = framesOfMode(6);
  EXPECT_EQ(fieldsOf(freedrive.front()), (std::vector<int32_t>{ 200, 1, 0, 0, 0, 0, 0, 6 }));
  EXPECT_EQ(fieldsOf(freedrive[1]), (std::vector<int32_t>{ 200, 0, 0, 0, 0, 0, 0, 6 }));
  EXPECT_EQ(fieldsOf(freedrive.back()), (std::vector<int32_t>{ 200, -1, 0, 0, 0, 0, 0, 6 }));
  EXPECT_TRUE(hasMessage("control mode 6")) << "the program switched to FREEDRIVE";
  expectNoProgramEnd();
}

TEST_F(SimulatorFrames, BadInputsProduceNoFrame)
{
  joints_.publish(jointCommand({ 0, 0, std::nan(""), 0, 0, 0 }));
  sensor_msgs::JointState misnamed = jointCommand({ 0, 0, 0, 0, 0, 0 });
  misnamed.name[5] = "tool_joint";
  joints_.publish(misnamed);
  geometry_msgs::TwistStamped unknown_frame;
  unknown_frame.header.frame_id = "nowhere";
  unknown_frame.twist.linear.x = 0.1;
  twists_.publish(unknown_frame);
  ros::WallDuration(0.5).sleep();
  for (const Frame& frame : frames())
  {
    EXPECT_EQ(frame.mode, 0) << "only IDLE keepalives may follow bad inputs";
  }
}

TEST_F(SimulatorFrames, ASecondRobotFromAnotherAddressIsRejected)
{
  int reverse_port = 0;
  ASSERT_TRUE(ros::param::get(driver_ + "/bound_ports/reverse", reverse_port));
  robot_client::RobotSocket intruder;
  std::string error;
  if (intruder.connect("127.0.0.1", static_cast<uint16_t>(reverse_port), std::chrono::milliseconds(2000), &error,
                       "127.0.0.2"))
  {
    uint8_t byte = 0;
    EXPECT_EQ(intruder.readExact(&byte, 1, std::chrono::milliseconds(3000)), robot_client::ReadResult::CLOSED);
  }
  const std::size_t before = frames().size();
  EXPECT_TRUE(waitFor([&] { return frames().size() > before + 3; })) << "the first robot keeps receiving";
  EXPECT_TRUE(robot_connected_.load());
}

TEST_F(SimulatorFrames, TheRobotHaltsWhenTheDriverStallsAndTheDriverRecovers)
{
  // The pid of this test's driver process, asked before it is stopped (a stopped node cannot answer).
  const std::string process = ros::NodeHandle("~").param<std::string>("driver_process", "driver_manager");
  const int pid = rostest_helpers::nodePid("/" + process);
  ASSERT_GT(pid, 0) << "cannot find the process of " << process;
  ASSERT_EQ(kill(pid, SIGSTOP), 0) << "cannot pause " << process;
  // Five times the 200 ms IDLE read timeout: the robot program stops the arm and halts.
  ros::WallDuration(1.0).sleep();
  ASSERT_EQ(kill(pid, SIGCONT), 0);
  EXPECT_TRUE(waitFor([&] { return !robot_connected_.load(); }, 5.0)) << "the robot program did not halt";
  EXPECT_TRUE(waitFor([&] { return hasState("HALTED"); })) << statesSeen();
  EXPECT_TRUE(hasMessage("no command from the PC in time"));
  ASSERT_TRUE(waitFor([&] { return robot_connected_.load() && program_running_.load(); }, 15.0))
      << "the robot did not come back";
  clear();
  joints_.publish(jointCommand({}, { 0.01, 0, 0, 0, 0, 0 }));
  ASSERT_TRUE(waitForFrame([](const Frame& f) { return f.mode == 2; })) << "the driver serves the restarted program";
  EXPECT_EQ(fieldsOf(framesOfMode(2).front()), (std::vector<int32_t>{ 20, 10000, 0, 0, 0, 0, 0, 2 }));
}

TEST_F(SimulatorFrames, StopProgramEndsTheRobotProgramCleanly)
{
  const auto response = call<std_srvs::Trigger>("stop_program");
  EXPECT_TRUE(response.success) << response.message;
  ASSERT_TRUE(waitFor([&] { return hasState("FINISHED"); })) << statesSeen();
  EXPECT_TRUE(hasMessage("STOPPED received; leaving external control"));
  for (const char* state : { "HALTED", "RUNTIME_ERROR", "PROTECTIVE_STOP" })
  {
    EXPECT_FALSE(hasState(state)) << statesSeen();
  }
  EXPECT_TRUE(waitFor([&] { return !program_running_.load(); }, 5.0)) << "the driver saw the program go";
  // The simulator presses play again (restart_after_finish), and the driver serves the new program.
  ASSERT_TRUE(waitFor([&] { return robot_connected_.load() && program_running_.load(); }, 15.0));
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_simulator_frames");
}
