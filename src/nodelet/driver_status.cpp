#include "ur_reverse_interface/nodelet/driver_status.h"

#include <std_msgs/Bool.h>

#include <chrono>
#include <utility>

#include "ur_reverse_interface/ControlModeState.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"

namespace ur_reverse_interface
{
DriverStatus::DriverStatus(ros::NodeHandle& nh, ros::NodeHandle& private_nh, std::string nodelet_name,
                           std::string hardware_id)
  : private_nh_(private_nh), nodelet_name_(std::move(nodelet_name)), hardware_id_(std::move(hardware_id))
{
  robot_program_running_publisher_ = private_nh.advertise<std_msgs::Bool>("robot_program_running", 1, true);
  control_mode_publisher_ = private_nh.advertise<ControlModeState>("control_mode", 1, true);
  sent_frames_publisher_ = private_nh.advertise<ReverseFrameStamped>("sent_frames", 1000);
  onRobotProgramState(false);
  diagnostics_ = std::make_unique<diagnostic_updater::Updater>(nh, private_nh, nodelet_name_);
  diagnostics_->setHardwareID(hardwareId(""));
  diagnostics_->add("reverse interface", this, &DriverStatus::updateDiagnostics);
}

void DriverStatus::start(core::Driver* driver, const std::string& no_driver_reason, NodeletFigures figures)
{
  driver_ = driver;
  no_driver_reason_ = no_driver_reason;
  figures_ = std::move(figures);
}

void DriverStatus::onRobotProgramState(bool running)
{
  std_msgs::Bool message;
  message.data = running;
  robot_program_running_publisher_.publish(message);
}

void DriverStatus::onFrameSent(const core::ReverseFrame& frame)
{
  if (!monitor_frames_)
  {
    return;
  }
  const int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  // One producer at a time: the driver reports one frame at a time.
  if (!sent_frames_.push(MonitoredFrame{ frame, now_ns }))
  {
    ++monitor_overflows_;
  }
}

void DriverStatus::onServersChanged(const core::ServerPorts& ports)
{
  // Called under the driver's lock: the parameter server call (a round trip to the master) waits for publish().
  std::lock_guard<std::mutex> lock(bound_ports_mutex_);
  bound_ports_ = ports;
  bound_ports_changed_ = true;
}

void DriverStatus::setRobotIp(const std::string& robot_ip)
{
  diagnostics_->setHardwareID(hardwareId(robot_ip));
}

std::string DriverStatus::hardwareId(const std::string& robot_ip) const
{
  if (!hardware_id_.empty())
  {
    return hardware_id_;
  }
  return robot_ip.empty() ? "UR arm of " + nodelet_name_ : "UR arm at " + robot_ip;
}

void DriverStatus::publish()
{
  publishBoundPorts();
  publishSentFrames();
  const int32_t mode = static_cast<int32_t>(driver_ ? driver_->activeMode() : core::ControlMode::UNINITIALIZED);
  if (mode != published_mode_)
  {
    published_mode_ = mode;
    ControlModeState message;
    message.header.stamp = ros::Time::now();
    message.mode = mode;
    message.name = core::toString(static_cast<core::ControlMode>(mode));
    control_mode_publisher_.publish(message);
  }
  diagnostics_->update();
}

void DriverStatus::publishBoundPorts()
{
  core::ServerPorts ports;
  {
    std::lock_guard<std::mutex> lock(bound_ports_mutex_);
    if (!bound_ports_changed_)
    {
      return;
    }
    bound_ports_changed_ = false;
    ports = bound_ports_;
  }
  if (ports.reverse == 0)
  {
    private_nh_.deleteParam("bound_ports");
    return;
  }
  // One struct in one call: a reader never sees the new reverse port next to the old trajectory port.
  XmlRpc::XmlRpcValue bound_ports;
  bound_ports["reverse"] = static_cast<int>(ports.reverse);
  bound_ports["trajectory"] = static_cast<int>(ports.trajectory);
  bound_ports["script_sender"] = static_cast<int>(ports.script_sender);
  bound_ports["script_command"] = static_cast<int>(ports.script_command);
  private_nh_.setParam("bound_ports", bound_ports);
}

void DriverStatus::publishSentFrames()
{
  monitor_frames_ = sent_frames_publisher_.getNumSubscribers() > 0;
  MonitoredFrame sent;
  while (sent_frames_.pop(sent))
  {
    if (!monitor_frames_)
    {
      continue;  // nobody listens any more; empty the queue
    }
    ReverseFrameStamped message;
    message.header.stamp.fromNSec(static_cast<uint64_t>(sent.sent_ns));
    message.mode = sent.frame[core::FRAME_CONTROL_MODE_INDEX];
    core::ControlMode mode = core::ControlMode::UNINITIALIZED;
    message.mode_name = core::controlModeFromWire(message.mode, mode) ? core::toString(mode) : "INVALID";
    message.read_timeout_ms = sent.frame[core::FRAME_READ_TIMEOUT_INDEX];
    for (std::size_t i = 0; i < 6; ++i)
    {
      message.fields[i] = sent.frame[core::FRAME_FIRST_VALUE_INDEX + i];
      message.values[i] = core::scaleFromWire(message.fields[i]);
    }
    sent_frames_publisher_.publish(message);
  }
}

void DriverStatus::updateDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  if (!driver_)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, no_driver_reason_);
    return;
  }
  const core::DriverStatistics driver = driver_->statistics();
  mapping::NodeletStatistics nodelet;
  if (figures_)
  {
    figures_(nodelet);
  }
  nodelet.sent_frames_overflows = monitor_overflows_;
  const ros::WallTime now = ros::WallTime::now();
  const double send_rate = last_diagnostics_.isZero()
                               ? 0.0
                               : mapping::sendRate(frames_at_last_diagnostics_, driver.reverse.frames_sent,
                                                   (now - last_diagnostics_).toSec());
  last_diagnostics_ = now;
  frames_at_last_diagnostics_ = driver.reverse.frames_sent;
  mapping::fillDriverDiagnostics(driver, nodelet, send_rate, status);
}

}  // namespace ur_reverse_interface
