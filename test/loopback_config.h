// Server settings for tests and benchmarks: a free port on the loopback address. Without gtest, so that the
// benchmarks can use it too.
#pragma once

#include <chrono>
#include <cstdint>
#include <utility>

#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"

namespace ur_reverse_interface
{
namespace loopback
{
/// @p config of a server (ReverseInterfaceConfig, TrajectoryPointInterfaceConfig, ScriptCommandInterfaceConfig,
/// ScriptSenderConfig) on a free port, on loopback unless it names another bind address, logging to @p log.
template <typename ServerConfig>
ServerConfig onFreeLoopbackPort(ServerConfig config, core::LogHandler log)
{
  config.port = 0;
  if (config.bind_address.empty())
  {
    config.bind_address = "127.0.0.1";
  }
  config.log_handler = std::move(log);
  return config;
}

/// The robot program's settings for servers on loopback: the PC's address, the servers' ports and the step time.
inline core::RobotProgramSettings programOnLoopback(uint16_t reverse_port, uint16_t trajectory_port,
                                                    uint16_t script_command_port, std::chrono::milliseconds step_time)
{
  core::RobotProgramSettings settings;
  settings.pc_address = "127.0.0.1";
  settings.reverse_port = reverse_port;
  settings.trajectory_port = trajectory_port;
  settings.script_command_port = script_command_port;
  settings.step_time = step_time;
  return settings;
}

}  // namespace loopback
}  // namespace ur_reverse_interface
