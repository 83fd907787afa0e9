#include "ur_reverse_interface/core/driver/driver_settings.h"

#include <cmath>

#include "format_number.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
Status validateRobotStateSettings(const DriverSettings& settings)
{
  const RobotStateSettings& robot_state = settings.robot_state;
  if (!robot_state.enabled)
  {
    return Status::success();
  }
  if (settings.robot_ip.empty())
  {
    return Status::failure("reading the robot state needs robot_ip, the robot's address");
  }
  if (!std::isfinite(robot_state.frequency) || robot_state.frequency < 0.0)
  {
    return Status::failure("the robot state frequency must be 0 (the robot's rate) or positive, not " +
                           std::to_string(robot_state.frequency));
  }
  if (robot_state.data_timeout.count() <= 0 || robot_state.reconnect_interval.count() <= 0)
  {
    return Status::failure("the robot state data timeout and reconnect interval must be positive");
  }
  // Two states within the data timeout at least: slower, the stream would time out between two of them, end and
  // start again for ever.
  const double data_timeout_s = std::chrono::duration<double>(robot_state.data_timeout).count();
  const double slowest = 2.0 / data_timeout_s;
  if (robot_state.frequency > 0.0 && robot_state.frequency < slowest)
  {
    return Status::failure("the robot state frequency " + formatNumber(robot_state.frequency, 6) + " Hz is below " +
                           formatNumber(slowest, 6) + " Hz, two states within the data timeout (" +
                           std::to_string(robot_state.data_timeout.count()) +
                           " ms): the stream would time out between them; use 0 (the robot's rate) or at least " +
                           formatNumber(slowest, 6) + " Hz");
  }
  return Status::success();
}

Status validateConfirmationTimeout(const DriverSettings& settings)
{
  if (settings.confirmation_timeout < MIN_CONFIRMATION_TIMEOUT ||
      settings.confirmation_timeout > MAX_CONFIRMATION_TIMEOUT)
  {
    return Status::failure("the confirmation timeout must be within [" +
                           std::to_string(MIN_CONFIRMATION_TIMEOUT.count()) + ", " +
                           std::to_string(MAX_CONFIRMATION_TIMEOUT.count()) +
                           "] ms (the robot stops the arm before it answers a CANCEL), not " +
                           std::to_string(settings.confirmation_timeout.count()) + " ms");
  }
  return Status::success();
}

DriverSettings DriverSettings::onLoopback(std::chrono::milliseconds step_time)
{
  DriverSettings settings;
  settings.reverse_port = 0;
  settings.trajectory_port = 0;
  settings.script_sender_port = 0;
  settings.script_command_port = 0;
  settings.program.pc_address = "127.0.0.1";
  settings.streaming.control_rate = 1000.0 / static_cast<double>(step_time.count());
  settings.streaming.robot_receive_timeout = shippedRobotReceiveTimeout(step_time);
  return settings;
}

bool DriverSettings::needsNewServers(const DriverSettings& other) const
{
  const RobotProgramSettings& a = program;
  const RobotProgramSettings& b = other.program;
  return reverse_port != other.reverse_port || trajectory_port != other.trajectory_port ||
         script_sender_port != other.script_sender_port || script_command_port != other.script_command_port ||
         robot_ip != other.robot_ip || a.pc_address != b.pc_address || a.servoj_gain != b.servoj_gain ||
         a.servoj_lookahead_time != b.servoj_lookahead_time || a.speedj_acceleration != b.speedj_acceleration ||
         a.speedl_acceleration != b.speedl_acceleration || a.max_joint_speed != b.max_joint_speed ||
         a.robot_software_version != b.robot_software_version;
}

std::optional<SettingsRefusal> checkDriverSettings(const DriverSettings& settings, std::chrono::milliseconds step_time)
{
  const SettingsRefusal checks[] = {
    { "the streaming settings", validateStreamingConfig(settings.streaming, step_time),
      "refused the streaming settings: " },
    { "the robot program settings", validateRobotProgramTuning(settings.program),
      "script sender: the robot program is not usable: " },
    { "the robot state settings", validateRobotStateSettings(settings), "refused the robot state settings: " },
    { "the confirmation timeout", validateConfirmationTimeout(settings), "refused the confirmation timeout: " },
  };
  for (const SettingsRefusal& check : checks)
  {
    if (!check.status.ok())
    {
      SettingsRefusal refusal = check;
      refusal.stopped_because += check.status.reason();
      return refusal;
    }
  }
  return std::nullopt;
}

}  // namespace core
}  // namespace ur_reverse_interface
