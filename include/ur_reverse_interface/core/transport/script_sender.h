/**
 * @file script_sender.h
 * @brief Hands the robot program to the robot: on request over the script-sender line protocol, or pushed to the
 *        robot's secondary interface.
 */
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/// The request line the robot's External Control program node sends, without its newline.
constexpr const char* PROGRAM_REQUEST = "request_program";
/// Default port of the robot's secondary interface, which runs programs sent to it.
constexpr uint16_t DEFAULT_SECONDARY_INTERFACE_PORT = 30002;

/// Settings of a ScriptSender.
struct ScriptSenderConfig
{
  /// TCP port to listen on; 0 picks a free port (see ScriptSender::port()).
  uint16_t port = DEFAULT_SCRIPT_SENDER_PORT;
  /// Local address to listen on; empty means all IPv4 interfaces.
  std::string bind_address;
  /// When not empty, only this address is served; other connections are closed at once and logged.
  std::string robot_ip;
  /// Longest request line; a client that sends more without a newline is disconnected.
  std::size_t max_request_bytes = 1024;
  /// A client must complete each request line within this time of connecting, or of its previous answer, however
  /// slowly it trickles bytes; else it is disconnected.
  std::chrono::milliseconds request_timeout{ 5000 };
  /// A client must take the whole program within this time; else it is disconnected.
  std::chrono::milliseconds write_timeout{ 2000 };
  /// Most clients served at once; a client beyond it takes the place of the longest-connected one (logged), so that
  /// clients that hold their connections cannot keep the robot from fetching its program.
  std::size_t max_clients = 16;
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The robot's I/O thread, shared with its other servers (Driver); empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// Counters of a ScriptSender; all monotonically increasing.
struct ScriptSenderStatistics
{
  Counter accepted_connections;
  /// Connections closed at once: wrong address (robot_ip).
  Counter refused_connections;
  /// request_program lines answered with the program.
  Counter programs_sent;
  /// Complete request lines that were not request_program; they get no answer.
  Counter ignored_requests;
  /// Clients disconnected for an overlong request line, a request or a program write past its deadline, or to make
  /// room for a newer client.
  Counter dropped_clients;
};

/**
 * @brief A TCP server that answers "request_program\n" with the filled robot program followed by "\n".
 *
 * Any number of clients (up to max_clients) at once, each within its request and write deadlines; any other request
 * line gets no answer and is logged. The program is filled per connection, with the PC address the robot used to reach
 * this server unless settings.pc_address is set. Runs on ScriptSenderConfig::io_thread, or on a thread of its own.
 */
class ScriptSender
{
public:
  /**
   * @brief Checks that @p program_template fills completely with @p settings, then starts listening.
   * @throws std::runtime_error with the reason when a placeholder is unknown or unterminated, the settings are invalid,
   *         or the port cannot be bound (named in the message).
   */
  ScriptSender(ScriptSenderConfig config, std::string program_template, RobotProgramSettings settings);

  /// Closes the listening socket and every client (on the I/O thread, waiting for it) and, with a thread of its own,
  /// joins it.
  ~ScriptSender();

  ScriptSender(const ScriptSender&) = delete;
  ScriptSender& operator=(const ScriptSender&) = delete;

  /// The port actually bound. Any thread.
  uint16_t port() const;

  /// A snapshot of the counters. Any thread.
  ScriptSenderStatistics statistics() const;

private:
  class Impl;
  std::shared_ptr<IoThread> io_thread_;
  std::shared_ptr<Impl> impl_;
};

/**
 * @brief Fills @p program_template and sends it, wrapped as a complete program, to the robot's secondary interface,
 *        which starts it at once. For cells without the External Control program node.
 *
 * When @p settings.pc_address is empty, the local address of the connection to the robot is used.
 * @return failure with the reason when the program does not fill, the robot cannot be reached within @p timeout, the
 *         peer did not send the first 79 bytes of its state within @p timeout (a robot's interface does at once; they
 *         are read before anything is sent, so such a peer gets nothing), or the send fails. Blocks the caller at most
 *         about three times @p timeout.
 */
Status sendProgramToSecondaryInterface(const std::string& robot_ip, const std::string& program_template,
                                       RobotProgramSettings settings, uint16_t port = DEFAULT_SECONDARY_INTERFACE_PORT,
                                       std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));

/// A send started by startProgramSendToSecondaryInterface(); empty when it could not start.
class ProgramSend
{
public:
  struct Impl;
  ProgramSend() = default;
  explicit ProgramSend(std::shared_ptr<Impl> impl);
  /// Ends the send with failure @p why, unless it has ended; its callback runs now. On its I/O thread only.
  void cancel(const std::string& why);

private:
  std::shared_ptr<Impl> impl_;
};

/**
 * @brief sendProgramToSecondaryInterface() without blocking: the connection, the read of the robot's greeting and the
 *        send run on @p io_thread, each step within @p timeout, and @p done runs there once with the outcome (on the
 *        caller's thread, at once, for a @p robot_ip that is not an IP address).
 */
ProgramSend startProgramSendToSecondaryInterface(IoThread& io_thread, const std::string& robot_ip,
                                                 const std::string& program_template, RobotProgramSettings settings,
                                                 uint16_t port, std::chrono::milliseconds timeout,
                                                 std::function<void(const Status&)> done);

}  // namespace core
}  // namespace ur_reverse_interface
