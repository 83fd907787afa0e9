/**
 * @file driver_status.h
 * @brief What one driver tells ROS of itself: robot_program_running, control_mode, sent_frames, the bound_ports
 *        parameter and /diagnostics.
 */
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/ros/driver_diagnostics.h"
#include "ur_reverse_interface/ros/spsc_ring.h"

namespace ur_reverse_interface
{
/**
 * @brief Publishes the driver's status. The driver's callbacks (onRobotProgramState(), onFrameSent(),
 *        onServersChanged()) only record or publish without blocking; publish() does the rest every status period.
 */
class DriverStatus
{
public:
  /// Fills in the nodelet's own figures for the diagnostics (command thread, refusals, the action's counts).
  using NodeletFigures = std::function<void(mapping::NodeletStatistics& figures)>;

  /// Advertises in @p private_nh's namespace (/diagnostics in @p nh's). @p hardware_id: the hardware_id parameter
  /// (empty: the robot's address, else the nodelet's name @p nodelet_name, so that drivers in one manager differ).
  DriverStatus(ros::NodeHandle& nh, ros::NodeHandle& private_nh, std::string nodelet_name, std::string hardware_id);

  /// @p driver null: the diagnostics say @p no_driver_reason; else it must outlive this.
  void start(core::Driver* driver, const std::string& no_driver_reason, NodeletFigures figures);

  /// @name The driver's callbacks.
  /// @{
  void onRobotProgramState(bool running);
  /// On the streaming thread: queued for sent_frames while somebody listens.
  void onFrameSent(const core::ReverseFrame& frame);
  /// Under the driver's lock: the parameter server call waits for publish().
  void onServersChanged(const core::ServerPorts& ports);
  /// @}

  /// The robot's address changed (the diagnostics' hardware id follows it).
  void setRobotIp(const std::string& robot_ip);
  /// Every status period, on one thread: bound_ports, sent_frames, control_mode, diagnostics.
  void publish();
  /// Sets (or deletes) the bound_ports parameter after a change.
  void publishBoundPorts();

private:
  /// A frame as the streaming thread sent it, queued for the sent_frames topic.
  struct MonitoredFrame
  {
    core::ReverseFrame frame{};
    int64_t sent_ns = 0;
  };

  std::string hardwareId(const std::string& robot_ip) const;
  void publishSentFrames();
  void updateDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle private_nh_;
  const std::string nodelet_name_;
  const std::string hardware_id_;
  core::Driver* driver_ = nullptr;
  std::string no_driver_reason_;
  NodeletFigures figures_;
  ros::Publisher robot_program_running_publisher_;
  ros::Publisher control_mode_publisher_;
  ros::Publisher sent_frames_publisher_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;

  std::mutex bound_ports_mutex_;  // guards bound_ports_ and bound_ports_changed_
  core::ServerPorts bound_ports_;
  bool bound_ports_changed_ = false;

  // Monitoring of sent frames: the streaming thread produces, publish() consumes.
  std::atomic<bool> monitor_frames_{ false };
  mapping::SpscRing<MonitoredFrame, 4096> sent_frames_;
  std::atomic<uint64_t> monitor_overflows_{ 0 };
  int32_t published_mode_ = -100;
  uint64_t frames_at_last_diagnostics_ = 0;
  ros::WallTime last_diagnostics_;
};

}  // namespace ur_reverse_interface
