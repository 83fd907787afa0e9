/**
 * @file robot_server.h
 * @brief A TCP server for exactly one robot at a time, the transport under the ReverseInterface and the
 *        TrajectoryPointInterface.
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
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/// Identifies one accepted robot connection.
struct ConnectionInfo
{
  /// Unique per server instance, increasing with every accepted connection, never 0.
  uint64_t id = 0;
  /// The robot's address (IPv4-mapped IPv6 addresses are shown as IPv4).
  std::string address;
  /// The robot's source port.
  uint16_t port = 0;
};

/// Settings of a RobotServer.
struct RobotServerConfig
{
  /// Name used in log messages, e.g. "reverse interface".
  std::string name = "robot server";
  /// TCP port to listen on; 0 picks a free port (see RobotServer::port()).
  uint16_t port = 0;
  /// Local address to listen on; empty means all IPv4 interfaces. "::" listens on all IPv6 and IPv4 interfaces.
  std::string bind_address;
  /// When not empty, only this address may connect; every other connection is closed at once and logged.
  std::string robot_ip;
  /// Longest time send() may wait for room in the socket's send buffer before it drops the connection.
  std::chrono::milliseconds write_timeout{ 10 };
  /// SO_SNDBUF of accepted connections; 0 keeps the kernel's default. Small values bound how much stale data queues.
  int send_buffer_bytes = 0;
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The I/O thread to accept, read and close on, shared with the robot's other servers; empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// The RobotServerConfig named @p name of a server whose own settings have port, bind_address, robot_ip,
/// write_timeout, log_handler and io_thread (the send buffer stays the kernel's unless the caller sets it).
template <typename ServerSettings>
RobotServerConfig robotServerConfig(const std::string& name, const ServerSettings& settings)
{
  RobotServerConfig config;
  config.name = name;
  config.port = settings.port;
  config.bind_address = settings.bind_address;
  config.robot_ip = settings.robot_ip;
  config.write_timeout = settings.write_timeout;
  config.log_handler = settings.log_handler;
  config.io_thread = settings.io_thread;
  return config;
}

/// Counters of a RobotServer; all monotonically increasing.
struct RobotServerStatistics
{
  Counter accepted_connections;
  /// Connections closed at once: from an address other than robot_ip, or while another address was connected.
  Counter refused_connections;
  /// Connections closed because the same address connected again.
  Counter replaced_connections;
  Counter disconnections;
  Counter bytes_sent;
  Counter bytes_received;
  /// send() calls that failed: no robot, send error, or the robot not draining its socket within write_timeout.
  Counter failed_sends;
};

/// Outcome of RobotServer::send().
enum class SendResult
{
  SENT,           ///< Every byte was handed to the kernel.
  NOT_CONNECTED,  ///< No robot (or not the expected connection) is connected; nothing was sent.
  TIMED_OUT,      ///< The robot did not drain its socket within write_timeout; the connection was dropped.
  FAILED,         ///< The send failed (e.g. connection reset); the connection was dropped.
};

/**
 * @brief A TCP server that serves exactly one robot at a time.
 *
 * Rules (doc/protocol.md, section 2): while a robot is connected, a new connection from the same address replaces the
 * old one (a restarted robot program is never locked out); a connection from any other address is closed at once and
 * logged. With robot_ip set, no other address may connect at all. After a disconnect the server keeps listening.
 *
 * Connections are accepted and read on an I/O thread (Boost.Asio): RobotServerConfig::io_thread, or one of its own.
 * The callbacks run there. send() runs on the caller's thread and may be called from any thread. Accepted sockets use
 * TCP_NODELAY; sends never raise SIGPIPE.
 */
class RobotServer
{
public:
  /// Called on the I/O thread when a robot connected.
  using ConnectCallback = std::function<void(const ConnectionInfo& connection)>;
  /// Called on the I/O thread when a robot's connection ended, with the reason.
  using DisconnectCallback = std::function<void(const ConnectionInfo& connection, const std::string& reason)>;
  /// Called on the I/O thread with bytes received from the robot. The bytes are valid during the call only.
  using DataCallback = std::function<void(const ConnectionInfo& connection, const uint8_t* data, std::size_t size)>;

  /// The callbacks of a server; each may be empty. None is called once the destructor has started.
  struct Callbacks
  {
    ConnectCallback on_connect;
    DisconnectCallback on_disconnect;
    DataCallback on_data;
  };

  /**
   * @brief Binds, listens and starts accepting on the I/O thread (starting one of its own when none is given).
   * @throws std::runtime_error naming the address and port when the socket cannot be bound or listened on, or when
   *         bind_address or robot_ip is not an IP address.
   */
  RobotServer(RobotServerConfig config, Callbacks callbacks);

  /// Closes the listening socket and any connection (on the I/O thread, waiting for it; at once on it) and, with a
  /// thread of its own, joins it. Runs no callback. Must not be called with a lock held that a callback of any server
  /// on the same I/O thread may wait for.
  ~RobotServer();

  RobotServer(const RobotServer&) = delete;
  RobotServer& operator=(const RobotServer&) = delete;

  /// The port actually bound (the chosen one when the config said 0). Any thread.
  uint16_t port() const;

  /// True while a robot is connected. Any thread.
  bool isConnected() const;

  /// The connected robot, or an id of 0 when none is. Any thread.
  ConnectionInfo connection() const;

  /**
   * @brief Sends @p size bytes to the connected robot. Any thread; concurrent calls are serialized.
   *
   * Blocks at most write_timeout (plus scheduling), however the robot behaves. On TIMED_OUT or FAILED the connection is
   * dropped (on_disconnect follows on the I/O thread) and @p error says why. A dropped connection may have
   * received part of the data. Does not allocate on success.
   * @param expected_connection_id when not 0, send only if the connected robot still has this ConnectionInfo::id;
   *        otherwise NOT_CONNECTED. Keeps data computed for one connection away from its successor.
   */
  SendResult send(const uint8_t* data, std::size_t size, std::string* error = nullptr,
                  uint64_t expected_connection_id = 0);

  /**
   * @brief Drops the connection @p connection_id if it is still the current one, discarding whatever it has not
   *        delivered yet (reset); on_disconnect follows on the I/O thread. Any thread.
   * @return false when that connection is no longer the current one.
   */
  bool drop(uint64_t connection_id, const std::string& reason);

  /// A snapshot of the counters. Any thread.
  RobotServerStatistics statistics() const;

  /// Runs @p work on the server's I/O thread, where its callbacks run, and waits for it (IoThread::runAndWait()).
  void runOnIoThread(const std::function<void()>& work);

private:
  class Impl;
  std::shared_ptr<IoThread> io_thread_;
  std::shared_ptr<Impl> impl_;
};

/// Name of a send result ("SENT", ...).
const char* toString(SendResult result);

/**
 * @brief The three questions every server of one robot (reverse, trajectory, script command) answers about its robot
 *        connection, each answered by its RobotServer. Any thread.
 */
class ServesOneRobot
{
public:
  /// The port actually bound.
  uint16_t port() const
  {
    return robotServer().port();
  }
  /// True while a robot is connected.
  bool isRobotConnected() const
  {
    return robotServer().isConnected();
  }
  /// The connected robot, or an id of 0 when none is.
  ConnectionInfo robotConnection() const
  {
    return robotServer().connection();
  }

protected:
  ServesOneRobot() = default;
  ~ServesOneRobot() = default;
  ServesOneRobot(const ServesOneRobot&) = delete;
  ServesOneRobot& operator=(const ServesOneRobot&) = delete;

private:
  virtual const RobotServer& robotServer() const = 0;
};

}  // namespace core
}  // namespace ur_reverse_interface
