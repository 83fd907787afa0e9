// Nodelet ur_reverse_interface/FakeRobotNodelet: the fake robot (fake_robot.h) with ROS outputs, the robot of the demo
// and the rostests. Parameters (private): driver (namespace of the driver whose bound_ports to use) or explicit
// script_sender_port / reverse_port / trajectory_port, request_program, pc_address, step_time_ms, restart_pause,
// restart_after_stopped, joint_names / tf_prefix. Publishes joint_states, received_frames and connected.

#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>

#include <atomic>
#include <memory>
#include <pluginlib/class_list_macros.hpp>
#include <thread>

#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/fake_robot/fake_robot.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
class FakeRobotNodelet : public nodelet::Nodelet
{
public:
  ~FakeRobotNodelet() override
  {
    stopping_ = true;
    if (starter_.joinable())
    {
      starter_.join();
    }
    timer_.stop();
    if (robot_)
    {
      robot_->stop();
    }
  }

private:
  void onInit() override
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    joint_names_ = nh.param<std::vector<std::string>>(
        "joint_names", mapping::defaultJointNames(nh.param<std::string>("tf_prefix", "")));
    joint_state_publisher_ = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    frame_publisher_ = nh.advertise<ReverseFrameStamped>("received_frames", 1000);
    connected_publisher_ = nh.advertise<std_msgs::Bool>("connected", 1, true);
    // Waiting for the driver's ports must not block the manager.
    starter_ = std::thread([this] { startWhenPortsAreKnown(); });
    timer_ = nh.createWallTimer(ros::WallDuration(0.02), [this](const ros::WallTimerEvent&) { publishState(); });
  }

  bool readPort(const std::string& name, const std::string& driver_key, int& port)
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    if (nh.getParam(name, port) && port > 0)
    {
      return true;
    }
    const std::string driver = nh.param<std::string>("driver", "");
    return !driver.empty() && ros::param::get(driver + "/bound_ports/" + driver_key, port) && port > 0;
  }

  void startWhenPortsAreKnown()
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    fake_robot::FakeRobotConfig config;
    config.pc_address = nh.param<std::string>("pc_address", "127.0.0.1");
    config.step_time = std::chrono::milliseconds(nh.param<int>("step_time_ms", 2));
    config.restart_pause = std::chrono::milliseconds(static_cast<int>(1000 * nh.param<double>("restart_pause", 1.0)));
    config.restart_after_stopped = nh.param<bool>("restart_after_stopped", false);
    const bool request_program = nh.param<bool>("request_program", true);
    config.log_handler = [this](core::LogLevel level, const std::string& message) {
      if (level == core::LogLevel::ERROR)
      {
        NODELET_ERROR_STREAM(message);
      }
      else if (level == core::LogLevel::WARN)
      {
        NODELET_WARN_STREAM(message);
      }
      else
      {
        NODELET_INFO_STREAM(message);
      }
    };
    int sender = 0;
    int reverse = 0;
    int trajectory = 0;
    while (!stopping_)
    {
      const bool known = request_program ? readPort("script_sender_port", "script_sender", sender)
                                         : readPort("reverse_port", "reverse", reverse) &&
                                               readPort("trajectory_port", "trajectory", trajectory);
      if (known)
      {
        break;
      }
      NODELET_INFO_THROTTLE(5.0, "waiting for the driver's ports (parameter driver or the port parameters)");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (stopping_)
    {
      return;
    }
    config.script_sender_port = request_program ? static_cast<uint16_t>(sender) : 0;
    config.reverse_port = static_cast<uint16_t>(reverse);
    config.trajectory_port = static_cast<uint16_t>(trajectory);
    auto robot = std::make_shared<fake_robot::FakeRobot>(
        config, [this](const core::ReverseFrame& frame, std::chrono::system_clock::time_point received) {
          publishFrame(frame, received);
        });
    std::atomic_store(&robot_, robot);
    robot->start();
  }

  void publishFrame(const core::ReverseFrame& frame, std::chrono::system_clock::time_point received)
  {
    if (frame_publisher_.getNumSubscribers() == 0)
    {
      return;
    }
    ReverseFrameStamped message;
    message.header.stamp.fromNSec(static_cast<uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(received.time_since_epoch()).count()));
    message.mode = frame[core::FRAME_CONTROL_MODE_INDEX];
    core::ControlMode mode = core::ControlMode::UNINITIALIZED;
    message.mode_name = core::controlModeFromWire(message.mode, mode) ? core::toString(mode) : "INVALID";
    message.read_timeout_ms = frame[core::FRAME_READ_TIMEOUT_INDEX];
    for (std::size_t i = 0; i < 6; ++i)
    {
      message.fields[i] = frame[core::FRAME_FIRST_VALUE_INDEX + i];
      message.values[i] = core::scaleFromWire(message.fields[i]);
    }
    frame_publisher_.publish(message);
  }

  void publishState()
  {
    const std::shared_ptr<fake_robot::FakeRobot> robot = std::atomic_load(&robot_);
    if (!robot)
    {
      return;
    }
    const fake_robot::FakeRobotState state = robot->state();
    sensor_msgs::JointState joints;
    joints.header.stamp = ros::Time::now();
    joints.name = joint_names_;
    joints.position.assign(state.joint_positions.begin(), state.joint_positions.end());
    joints.velocity.assign(state.joint_velocities.begin(), state.joint_velocities.end());
    joint_state_publisher_.publish(joints);
    if (!connected_published_ || state.connected != last_connected_)
    {
      std_msgs::Bool connected;
      connected.data = state.connected;
      connected_publisher_.publish(connected);
      connected_published_ = true;
      last_connected_ = state.connected;
    }
  }

  std::vector<std::string> joint_names_;
  ros::Publisher joint_state_publisher_;
  ros::Publisher frame_publisher_;
  ros::Publisher connected_publisher_;
  ros::WallTimer timer_;
  std::thread starter_;
  std::atomic<bool> stopping_{ false };
  std::shared_ptr<fake_robot::FakeRobot> robot_;
  bool connected_published_ = false;
  bool last_connected_ = false;
};

}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::FakeRobotNodelet, nodelet::Nodelet)
