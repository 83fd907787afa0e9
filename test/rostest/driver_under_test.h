/**
 * @file driver_under_test.h
 * @brief What the driver rostests share: the robot side of one driver (its two sockets, topics and services), a
 *        streaming publisher, and message builders. Parameters (private): driver (the driver's namespace, default
 *        /driver), manager (the nodelet manager, for unload/reload).
 */
#pragma once

#include <diagnostic_msgs/DiagnosticArray.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <gtest/gtest.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/JointState.h>
#include <spawn.h>
#include <std_msgs/Bool.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <sys/wait.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <trajectory_msgs/JointTrajectory.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/make_shared.hpp>
#include <cmath>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "rostest_helpers.h"
#include "ur_reverse_interface/ControlModeState.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/TrajectoryExecutionResult.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/transport/robot_server.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace driver_test
{
using namespace std::chrono_literals;
using core::ControlMode;
using core::ReverseFrame;
using robot_client::ReadResult;
using robot_client::RobotSocket;

constexpr std::chrono::milliseconds FRAME_WAIT{ 3000 };
inline const ros::WallDuration CONDITION_WAIT(10.0);

using rostest_helpers::diagnosticsOf;
using rostest_helpers::LineRecorder;
using rostest_helpers::Lines;
using rostest_helpers::loadDriver;
using rostest_helpers::waitFor;
using rostest_helpers::wire;

/// The robot side of one driver: the two sockets the robot program opens, and the driver's topics and services.
class DriverUnderTest
{
public:
  explicit DriverUnderTest(const std::string& ns) : ns_(ns), nh_(ns)
  {
    // The callbacks only touch shared_, which ROS keeps alive while one runs (a tracked object).
    Shared* const shared = shared_.get();
    running_subscriber_ = nh_.subscribe<std_msgs::Bool>(
        "robot_program_running", 10,
        [shared](const std_msgs::Bool::ConstPtr& message) { shared->running = message->data; }, shared_);
    result_subscriber_ = nh_.subscribe<TrajectoryExecutionResult>(
        "trajectory_result", 10,
        [shared](const TrajectoryExecutionResult::ConstPtr& message) {
          std::lock_guard<std::mutex> lock(shared->mutex);
          shared->results.push_back(message->result);
          shared->reasons.push_back(message->reason);
        },
        shared_);
    joint_publisher_ = nh_.advertise<sensor_msgs::JointState>("joint_command", 10);
    twist_publisher_ = nh_.advertise<geometry_msgs::Twist>("twist_command", 10);
    twist_stamped_publisher_ = nh_.advertise<geometry_msgs::TwistStamped>("twist_stamped_command", 10);
    pose_publisher_ = nh_.advertise<geometry_msgs::PoseStamped>("pose_command", 10);
    trajectory_publisher_ = nh_.advertise<trajectory_msgs::JointTrajectory>("joint_trajectory", 10);
  }

  int boundPort(const std::string& which)
  {
    int port = 0;
    waitFor([&] { return nh_.getParam("bound_ports/" + which, port) && port > 0; });
    return port;
  }

  /// Connects like the robot program (trajectory socket first) and waits until the driver reports it running.
  /// @param reverse_receive_buffer when positive, SO_RCVBUF of the reverse socket (a small one fills fast).
  void connectRobot(int reverse_receive_buffer = 0)
  {
    std::string error;
    ASSERT_TRUE(trajectory_.connect("127.0.0.1", static_cast<uint16_t>(boundPort("trajectory")), 2s, &error)) << error;
    ASSERT_TRUE(reverse_.connect("127.0.0.1", static_cast<uint16_t>(boundPort("reverse")), 2s, &error, "",
                                 reverse_receive_buffer))
        << error;
    ASSERT_TRUE(waitFor([&] { return running_.load(); })) << ns_ << ": robot_program_running never became true";
    // Both directions connected: the driver hears the commands, and this side hears the results (not latched: one
    // published before the subscription is linked up is lost, as a loaded machine showed).
    ASSERT_TRUE(waitFor([&] {
      return joint_publisher_.getNumSubscribers() > 0 && twist_publisher_.getNumSubscribers() > 0 &&
             twist_stamped_publisher_.getNumSubscribers() > 0 && pose_publisher_.getNumSubscribers() > 0 &&
             trajectory_publisher_.getNumSubscribers() > 0 && result_subscriber_.getNumPublishers() > 0;
    }));
  }

  void disconnectRobot()
  {
    reverse_.close();
    trajectory_.close();
    waitFor([&] { return !running_.load(); });
  }

  /// Reads frames until one satisfies @p wanted (keepalives in between are skipped); nullopt on timeout.
  std::optional<ReverseFrame> readUntil(const std::function<bool(const ReverseFrame&)>& wanted,
                                        ros::WallDuration timeout = CONDITION_WAIT)
  {
    const ros::WallTime deadline = ros::WallTime::now() + timeout;
    while (ros::WallTime::now() < deadline)
    {
      ReverseFrame frame;
      const ReadResult result = reverse_.readFrame(frame, FRAME_WAIT);
      if (result != ReadResult::OK)
      {
        ADD_FAILURE() << ns_ << ": reading a frame failed: " << robot_client::toString(result);
        return std::nullopt;
      }
      last_frame_ = frame;
      if (wanted(frame))
      {
        return frame;
      }
    }
    return std::nullopt;
  }

  std::optional<ReverseFrame> readMode(ControlMode mode)
  {
    return readUntil([mode](const ReverseFrame& frame) { return frame[7] == static_cast<int32_t>(mode); });
  }

  /// Reads frames for @p duration and returns them all.
  std::vector<ReverseFrame> readFor(ros::WallDuration duration)
  {
    std::vector<ReverseFrame> frames;
    const ros::WallTime deadline = ros::WallTime::now() + duration;
    while (ros::WallTime::now() < deadline)
    {
      ReverseFrame frame;
      if (reverse_.readFrame(frame, FRAME_WAIT) != ReadResult::OK)
      {
        ADD_FAILURE() << ns_ << ": the driver stopped sending";
        break;
      }
      frames.push_back(frame);
      last_frame_ = frame;
    }
    return frames;
  }

  std::vector<uint8_t> readTrajectoryPoint()
  {
    std::vector<uint8_t> bytes(core::TRAJECTORY_POINT_BYTES);
    EXPECT_EQ(trajectory_.readExact(bytes.data(), bytes.size(), FRAME_WAIT), ReadResult::OK);
    return bytes;
  }

  void sendTrajectoryResult(core::TrajectoryResult result)
  {
    uint8_t bytes[4];
    const int32_t value = static_cast<int32_t>(result);
    core::encodeFields(&value, 1, bytes);
    ASSERT_TRUE(trajectory_.writeAll(bytes, sizeof(bytes)));
  }

  std::vector<int32_t> results()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return results_;
  }
  std::vector<std::string> reasons()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return shared_->reasons;
  }

  template <typename Service>
  typename Service::Response call(const std::string& name, const typename Service::Request& request = {})
  {
    return rostest_helpers::callService<Service>(ns_, name, request);
  }

  bool reconfigure(const std::string& parameter, int value)
  {
    dynamic_reconfigure::Reconfigure service;
    dynamic_reconfigure::IntParameter entry;
    entry.name = parameter;
    entry.value = value;
    service.request.config.ints.push_back(entry);
    return ros::service::waitForService(ns_ + "/set_parameters", ros::Duration(10.0)) &&
           ros::service::call(ns_ + "/set_parameters", service);
  }

  const std::string ns_;
  ros::NodeHandle nh_;
  ros::Subscriber running_subscriber_;
  ros::Subscriber result_subscriber_;
  ros::Publisher joint_publisher_;
  ros::Publisher twist_publisher_;
  ros::Publisher twist_stamped_publisher_;
  ros::Publisher pose_publisher_;
  ros::Publisher trajectory_publisher_;
  struct Shared
  {
    std::atomic<bool> running{ false };
    std::mutex mutex;
    std::vector<int32_t> results;
    std::vector<std::string> reasons;
  };
  boost::shared_ptr<Shared> shared_ = boost::make_shared<Shared>();
  std::atomic<bool>& running_ = shared_->running;
  std::mutex& mutex_ = shared_->mutex;
  std::vector<int32_t>& results_ = shared_->results;
  RobotSocket reverse_;
  RobotSocket trajectory_;
  ReverseFrame last_frame_{};
};

inline std::string privateParam(const std::string& name, const std::string& fallback)
{
  return ros::NodeHandle("~").param<std::string>(name, fallback);
}

inline sensor_msgs::JointState jointState(const std::vector<double>& positions,
                                          const std::vector<double>& velocities = {})
{
  sensor_msgs::JointState message;
  // Deliberately not in the driver's order.
  const std::vector<std::string> names = mapping::defaultJointNames();
  message.name = { names[2], names[0], names[1], names[5], names[4], names[3] };
  message.position = positions;
  message.velocity = velocities;
  return message;
}

/// Publishes a joint position command every 5 ms from its own thread, as a motion source does, until destroyed.
class StreamingPublisher
{
public:
  explicit StreamingPublisher(ros::Publisher publisher) : publisher_(std::move(publisher))
  {
    thread_ = std::thread([this] {
      const sensor_msgs::JointState command = jointState({ 1, 2, 3, 4, 5, 6 });
      while (!stop_)
      {
        publisher_.publish(command);
        ++published_;
        std::this_thread::sleep_for(5ms);
      }
    });
  }
  ~StreamingPublisher()
  {
    stop_ = true;
    thread_.join();
  }
  uint64_t published() const
  {
    return published_;
  }

private:
  ros::Publisher publisher_;
  std::atomic<bool> stop_{ false };
  std::atomic<uint64_t> published_{ 0 };
  std::thread thread_;
};

/// Two points of all six joints, half a second apart; with velocities when @p with_velocities.
inline trajectory_msgs::JointTrajectory twoPointTrajectory(bool with_velocities)
{
  trajectory_msgs::JointTrajectory trajectory;
  trajectory.joint_names = mapping::defaultJointNames();
  for (int k = 1; k <= 2; ++k)
  {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions = { 0.1 * k, 0.2 * k, 0.3 * k, 0.4 * k, 0.5 * k, 0.6 * k };
    if (with_velocities)
    {
      point.velocities = { 0.0, 0.0, 0.0, 0.0, 0.0, k == 2 ? 0.0 : 0.1 };
    }
    point.time_from_start = ros::Duration(0.5 * k);
    trajectory.points.push_back(point);
  }
  return trajectory;
}

}  // namespace driver_test
}  // namespace ur_reverse_interface
