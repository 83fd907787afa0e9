/**
 * @file server_generation.h
 * @brief One generation of the servers a robot program connects to (reverse, trajectory, script command, script
 *        sender) and the streaming loop that writes to the reverse socket, made for one set of settings. ROS-free.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/driver/driver_settings.h"
#include "ur_reverse_interface/core/driver/driver_statistics.h"
#include "ur_reverse_interface/core/driver/tool_contact.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/streaming/streaming_loop.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"
#include "ur_reverse_interface/core/transport/script_sender.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

namespace ur_reverse_interface
{
namespace core
{
class ServerGeneration;

/// What a generation's servers tell, on the I/O thread (onFrameSent(): on the streaming thread).
class ServerGenerationEvents
{
public:
  /// The robot program connected to the reverse socket (@p connected) or left it; @p connection_id: which connection.
  /// The loop streams to it once told so (StreamingLoop::setRobotConnected(), which also says what it lost).
  virtual void onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id) = 0;
  /// The robot reported a trajectory's result.
  virtual void onTrajectoryResult(ServerGeneration& generation, TrajectoryResult result) = 0;
  /// The trajectory socket closed: no result can come on it any more.
  virtual void onTrajectorySocketClosed(ServerGeneration& generation) = 0;
  /// The robot reported a tool contact result.
  virtual void onToolContactResult(ServerGeneration& generation, ToolContactResult result) = 0;
  /// The script command socket closed.
  virtual void onScriptCommandSocketClosed(ServerGeneration& generation) = 0;
  /// A frame was written to the robot; must not block.
  virtual void onFrameSent(const ReverseFrame& frame) = 0;

protected:
  ~ServerGenerationEvents() = default;
};

/// What a generation is made with.
struct ServerGenerationSettings
{
  /// The ports, robot_ip, the program's settings and the streaming settings.
  DriverSettings settings;
  std::chrono::milliseconds step_time = E_SERIES_STEP_TIME;
  std::string bind_address;
  /// The robot program with its placeholders.
  std::string program_template;
  /// Not null: motion is held for a safety stop from the start, with this reason (a string that lives for ever).
  const char* safety_stop_reason = nullptr;
  /// The robot's I/O thread: every server runs on it.
  std::shared_ptr<IoThread> io_thread;
  LogHandler log_handler;
};

/**
 * @brief The servers of one set of settings and the loop that streams to them.
 *
 * start() binds every server (on free ports where the settings say 0) and starts the loop; the script sender serves
 * the program filled with the ports actually bound. Its events go to the ServerGenerationEvents given, which must
 * outlive it. As the robot reaches the tool contact commands and the loop's hold through it, it is the
 * ToolContactRobot of its generation.
 */
class ServerGeneration : public ToolContactRobot
{
public:
  ServerGeneration(ServerGenerationSettings settings, ServerGenerationEvents& events);
  /// Stops the loop, then closes every server (on the I/O thread, waiting for it: no lock a handler there takes may be
  /// held); the ports are free when it returns.
  ~ServerGeneration() override;

  ServerGeneration(const ServerGeneration&) = delete;
  ServerGeneration& operator=(const ServerGeneration&) = delete;

  /**
   * @brief Binds the servers and starts the loop; once.
   * @throws std::exception with the reason (a port in use, an address that is not one); what had started stays until
   *         the destructor closes it.
   */
  void start();

  /// @name The parts; start() made them (the loop first: a failed start may have made it alone).
  /// @{
  StreamingLoop& loop();
  ReverseInterface& reverseInterface();
  TrajectoryPointInterface& trajectoryInterface();
  ScriptCommandInterface& scriptCommands();
  ScriptSender& scriptSender();
  /// @}
  /// A robot program is on the reverse socket (false before the loop exists).
  bool robotConnected() const;
  /// The program the script sender fills in (the bound ports included), for the secondary interface too.
  const RobotProgramSettings& program() const;
  const std::string& robotIp() const;
  ServerPorts ports() const;
  /// Fills in what these servers and their loop report: ports, connections, the active mode and their counters.
  void reportTo(DriverStatistics& statistics);

  /// A process-wide number of this generation, never given to another (a pointer may be).
  uint64_t serial() const
  {
    return serial_;
  }
  /// START_TOOL_CONTACT or END_TOOL_CONTACT, only to the script command connection @p connection_id (failure with the
  /// reason, nothing sent, when that connection is no longer the current one).
  Status sendToolContactStart(uint64_t connection_id);
  Status sendToolContactEnd(uint64_t connection_id);
  void holdForToolContact(const char* reason) override;
  void releaseToolContactHold() override;

private:
  const ServerGenerationSettings settings_;
  ServerGenerationEvents& events_;
  const uint64_t serial_;
  RobotProgramSettings program_;
  // The loop first, destroyed last: the servers' callbacks use it.
  std::unique_ptr<StreamingLoop> loop_;
  std::unique_ptr<ReverseInterface> reverse_interface_;
  std::unique_ptr<TrajectoryPointInterface> trajectory_interface_;
  std::unique_ptr<ScriptCommandInterface> script_commands_;
  std::unique_ptr<ScriptSender> script_sender_;
};

}  // namespace core
}  // namespace ur_reverse_interface
