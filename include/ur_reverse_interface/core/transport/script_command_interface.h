/**
 * @file script_command_interface.h
 * @brief The script command socket: one-shot commands (28 x int32) to the robot program's script command thread,
 *        tool contact results (1 x int32) back.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/script_command_codec.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings of a ScriptCommandInterface.
struct ScriptCommandInterfaceConfig
{
  /// TCP port to listen on; 0 picks a free port (see ScriptCommandInterface::port()).
  uint16_t port = DEFAULT_SCRIPT_COMMAND_PORT;
  /// Local address to listen on; empty means all IPv4 interfaces.
  std::string bind_address;
  /// When not empty, only this address may connect.
  std::string robot_ip;
  /// Longest time a command may wait for room in the send buffer; then the robot is disconnected.
  std::chrono::milliseconds write_timeout{ 1000 };
  /// A result split over several receives is reassembled if its bytes arrive within this window.
  std::chrono::milliseconds result_reassembly_window{ 100 };
  /// The robot's PolyScope version ("5.11.4"); empty: unknown, and the commands that need a version are refused.
  std::string robot_software_version;
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The robot's I/O thread, shared with its other servers (Driver); empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// Counters of a ScriptCommandInterface; all monotonically increasing.
struct ScriptCommandInterfaceStatistics
{
  Counter commands_sent;
  /// Commands refused before anything was sent: invalid arguments, or a robot too old for them.
  Counter refused_commands;
  /// Valid commands that could not be sent: no robot, or the send failed or timed out.
  Counter failed_commands;
  /// Tool contact results with a known value passed to the callback.
  Counter tool_contact_results;
  /// Complete 4-byte results with an unknown value; ignored.
  Counter unknown_results;
  /// Bytes of incomplete results that were discarded; ignored.
  Counter malformed_result_bytes;
  RobotServerStatistics server;
};

/**
 * @brief The PC side of the script command socket. One robot at a time (see RobotServer).
 *
 * Each call checks its arguments and whether the robot's PolyScope runs the command, then sends the 112 bytes at once
 * (nothing is queued, so a robot that reconnects never gets a command given before). A refused or failed call returns
 * failure with the reason, is logged (throttled) and counted, and sends nothing. Calls may come from any thread; tool
 * contact results and connection events arrive on the I/O thread (the config's io_thread, or one of its own). The
 * result stream is read as 4-byte messages: a result split over TCP segments still decodes; unknown values and bytes of
 * a message that stays incomplete are logged and ignored.
 */
class ScriptCommandInterface final : public ServesOneRobot
{
public:
  /// Called on the I/O thread with each tool contact result.
  using ToolContactCallback = std::function<void(ToolContactResult result)>;
  /// Called on the I/O thread with true when a robot connected and false when it disconnected.
  using ConnectionCallback = std::function<void(bool connected)>;

  /**
   * @brief Starts listening.
   * @throws std::invalid_argument for a robot_software_version that is no PolyScope version; std::runtime_error naming
   *         the port when it cannot be bound.
   */
  explicit ScriptCommandInterface(ScriptCommandInterfaceConfig config, ToolContactCallback tool_contact_callback = {},
                                  ConnectionCallback connection_callback = {});

  /// Closes the connection (on the I/O thread; see RobotServer). No callback runs after it started.
  ~ScriptCommandInterface();

  ScriptCommandInterface(const ScriptCommandInterface&) = delete;
  ScriptCommandInterface& operator=(const ScriptCommandInterface&) = delete;

  /// @name The commands (doc/protocol.md, section 7); the arguments as in script_command_codec.h.
  /// @{
  Status zeroFtSensor();
  Status setPayload(double mass, const Vector3d& center_of_gravity);
  Status setToolVoltage(int32_t volts);
  Status startForceMode(const ForceModeParameters& parameters);
  Status endForceMode();
  /// @p expected_connection_id not 0: sent only while that connection is the current one (else failure, nothing sent).
  Status startToolContact(uint64_t expected_connection_id = 0);
  Status endToolContact(uint64_t expected_connection_id = 0);
  Status setFrictionCompensation(bool enabled);
  Status ftRtdeInputEnable(const FtRtdeInput& input);
  Status setGravity(const Vector3d& gravity);
  Status setTcpOffset(const Vector6d& tcp_offset);
  Status setFrictionScales(const Vector6d& viscous, const Vector6d& coulomb);
  Status setTargetPayload(const TargetPayload& payload);
  /// @}

  /// A snapshot of the counters. Any thread.
  ScriptCommandInterfaceStatistics statistics() const;

private:
  const RobotServer& robotServer() const override;

  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace core
}  // namespace ur_reverse_interface
