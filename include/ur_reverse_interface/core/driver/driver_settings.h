/**
 * @file driver_settings.h
 * @brief What a core::Driver is made with (DriverConfig) and what it runs with (DriverSettings), and their checks.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "ur_reverse_interface/core/driver/confirmation_watch.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/streaming/streaming_config.h"
#include "ur_reverse_interface/core/transport/script_sender.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings fixed for the life of a Driver.
struct DriverConfig
{
  /// The robot's control period: 2 ms (e-Series) or 8 ms (CB3).
  std::chrono::milliseconds step_time = E_SERIES_STEP_TIME;
  /// The robot program with its placeholders (loadRobotProgramTemplate()); must not be empty.
  std::string program_template;
  /// Local address every server listens on; empty: all IPv4 interfaces.
  std::string bind_address;
  /// Send the program to robot_ip's secondary interface whenever the servers start (no URCap on the robot).
  bool headless_mode = false;
  uint16_t secondary_interface_port = DEFAULT_SECONDARY_INTERFACE_PORT;
  /// Bound of one attempt to send the program to the secondary interface.
  std::chrono::milliseconds secondary_interface_timeout{ 1000 };
  /// A server start that failed (port taken) and a headless program send that failed are retried this often.
  std::chrono::milliseconds retry_interval{ 1000 };
  /// Receives every log line; empty: stderr.
  LogHandler log_handler;
};

/// Reading the robot's state from its RTDE interface (Driver::configure()); a change restarts only the RTDE client.
struct RobotStateSettings
{
  /// Read the state from robot_ip's RTDE interface (robot_ip is then required).
  bool enabled = false;
  uint16_t port = rtde::DEFAULT_RTDE_PORT;
  /// Data packages per second; 0: the robot's control rate.
  double frequency = 0.0;
  /// A robot silent for this long is taken as gone; the client connects again every reconnect_interval.
  std::chrono::milliseconds data_timeout{ 500 };
  std::chrono::milliseconds reconnect_interval{ 1000 };
  /// Pace the streaming loop by the robot: while one state arrives per control step and the loop streams at the
  /// robot's control rate, its regular cycles follow the robot's steps (StreamingLoop::onRobotStep()); otherwise, and
  /// whenever the states stop, the PC's clock.
  bool pace_streaming = true;

  bool operator==(const RobotStateSettings& other) const
  {
    return enabled == other.enabled && port == other.port && frequency == other.frequency &&
           data_timeout == other.data_timeout && reconnect_interval == other.reconnect_interval &&
           pace_streaming == other.pace_streaming;
  }
  bool operator!=(const RobotStateSettings& other) const
  {
    return !(*this == other);
  }
};

/// Settings that may change while the driver runs (Driver::configure()).
struct DriverSettings
{
  /// Ports of the reverse interface, the trajectory point interface, the script sender and the script command
  /// interface; 0 picks a free port.
  uint16_t reverse_port = DEFAULT_REVERSE_PORT;
  uint16_t trajectory_port = DEFAULT_TRAJECTORY_PORT;
  uint16_t script_sender_port = DEFAULT_SCRIPT_SENDER_PORT;
  uint16_t script_command_port = DEFAULT_SCRIPT_COMMAND_PORT;
  /// The robot's address: only it may connect (empty: any address), and headless mode sends the program there.
  std::string robot_ip;
  /// What the script sender fills into the program. Its ports and step time are the driver's own (filled in). Its
  /// robot_software_version also decides which script commands the robot runs (checkScriptCommandSupported()).
  RobotProgramSettings program;
  /// The streaming loop's settings; they change without new servers.
  StreamingConfig streaming;
  /// The robot's state over RTDE; it changes without new servers.
  RobotStateSettings robot_state;
  /// How long the robot program may take to answer a trajectory CANCEL (each outstanding trajectory's result) or the
  /// END of tool contact. An answer overdue ends what waits for it on the driver's side, with the reason: every
  /// outstanding trajectory with FAILURE (abandoned: a CANCEL goes again, and results that still come are taken as
  /// theirs), the detection with CANCELED. It changes without new servers, from the next request on.
  std::chrono::milliseconds confirmation_timeout = DEFAULT_CONFIRMATION_TIMEOUT;

  /// Whether @p other needs new servers: any setting but the streaming and robot state ones differs.
  bool needsNewServers(const DriverSettings& other) const;

  /**
   * @brief Settings for a robot (or the URScript simulator) on this machine: every server on a free port (read them
   *        back from DriverStatistics), the program told to connect to 127.0.0.1, streaming at the robot's rate
   *        (one frame per control step of @p step_time) with the shipped read timeout.
   */
  static DriverSettings onLoopback(std::chrono::milliseconds step_time);
};

/**
 * @brief Checks the robot state settings: robot_ip set when enabled, a frequency of 0 (the robot's rate) or one that
 *        sends two states within the data timeout, a positive data timeout and reconnect interval.
 */
Status validateRobotStateSettings(const DriverSettings& settings);

/// Checks confirmation_timeout: within [MIN_CONFIRMATION_TIMEOUT, MAX_CONFIRMATION_TIMEOUT].
Status validateConfirmationTimeout(const DriverSettings& settings);

/// A part of DriverSettings refused (checkDriverSettings()).
struct SettingsRefusal
{
  /// Which part, for the log ("the streaming settings").
  const char* what = "";
  Status status;
  /// Why nothing runs, when the refused settings are the first (there are none in effect to keep).
  std::string stopped_because;
};

/**
 * @brief Every check of @p settings before any of them is applied: the streaming settings (for @p step_time), the
 *        robot program's tuning, the robot state settings, the confirmation timeout.
 * @return the first part refused; nothing when all of them are usable.
 */
std::optional<SettingsRefusal> checkDriverSettings(const DriverSettings& settings, std::chrono::milliseconds step_time);

/// The ports the servers bound (all 0: the servers stopped).
struct ServerPorts
{
  uint16_t reverse = 0;
  uint16_t trajectory = 0;
  uint16_t script_sender = 0;
  uint16_t script_command = 0;
};

}  // namespace core
}  // namespace ur_reverse_interface
