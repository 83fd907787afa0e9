/**
 * @file robot_socket.h
 * @brief The robot's end of a connection: a blocking TCP client that reads whole messages with a timeout,
 *        as the robot program's socket_read_binary_integer() does. ROS-free; a protocol probe for the core demo, the
 *        benchmarks and the tests that need a bare or deliberately broken peer (the robot itself is the URScript
 *        simulator, urscript_sim).
 */
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "ur_reverse_interface/core/protocol/frame_codec.h"

namespace ur_reverse_interface
{
namespace robot_client
{
using core::ReverseFrame;
using core::ReverseFrameBytes;

/// Outcome of RobotSocket::readExact().
enum class ReadResult
{
  OK,         ///< All requested bytes were read.
  TIMED_OUT,  ///< Not all bytes arrived in time; the bytes read so far are lost.
  CLOSED,     ///< The peer closed or reset the connection.
  ERROR,      ///< Not connected, or a socket error.
};

/// Name of a read result ("OK", ...).
const char* toString(ReadResult result);

/**
 * @brief A TCP client socket. Not thread-safe: use one instance from one thread (interrupt() excepted).
 */
class RobotSocket
{
public:
  RobotSocket() = default;
  ~RobotSocket();

  RobotSocket(const RobotSocket&) = delete;
  RobotSocket& operator=(const RobotSocket&) = delete;

  /**
   * @brief Connects to @p host (an IPv4 or IPv6 address) at @p port.
   * @param local_address when not empty, the source address to bind first (e.g. "127.0.0.2" to appear as another
   *        robot on loopback).
   * @param receive_buffer_bytes when positive, SO_RCVBUF set before connecting.
   * @return false, with @p error set, when the address is invalid or the connection fails within @p timeout.
   */
  bool connect(const std::string& host, uint16_t port, std::chrono::milliseconds timeout, std::string* error = nullptr,
               const std::string& local_address = "", int receive_buffer_bytes = 0);

  /// True between a successful connect() and close() or a CLOSED/ERROR read.
  bool isOpen() const;

  /**
   * @brief Reads exactly @p size bytes.
   * @param timeout longest wait for all of them; zero or negative waits without limit.
   */
  ReadResult readExact(uint8_t* data, std::size_t size, std::chrono::milliseconds timeout);

  /**
   * @brief Reads whatever arrives, up to @p capacity bytes, waiting at most @p timeout for the first byte.
   * @return OK with @p received > 0, TIMED_OUT with @p received = 0, or CLOSED / ERROR.
   */
  ReadResult readSome(uint8_t* data, std::size_t capacity, std::size_t& received, std::chrono::milliseconds timeout);

  /// Waits until data (or the end of the stream) can be read; false on timeout or when not connected.
  bool waitReadable(std::chrono::milliseconds timeout);

  /// Shuts the connection down so that a read blocked in another thread returns CLOSED. Safe from any thread.
  void interrupt();

  /// Reads one reverse frame (32 bytes) and decodes it.
  ReadResult readFrame(ReverseFrame& frame, std::chrono::milliseconds timeout, ReverseFrameBytes* raw = nullptr);

  /// Sends all @p size bytes. Returns false on error or when the peer accepts nothing for 1 s (no SIGPIPE).
  bool writeAll(const uint8_t* data, std::size_t size);

  /// Closes the connection. Idempotent.
  void close();

  /// The local port of the connection, 0 when not connected.
  uint16_t localPort() const;

private:
  std::atomic<int> fd_{ -1 };
};

}  // namespace robot_client
}  // namespace ur_reverse_interface
