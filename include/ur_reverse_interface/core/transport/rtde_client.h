/**
 * @file rtde_client.h
 * @brief The robot's state from its RTDE interface: a client that sets up an output recipe, streams data packages
 *        at the robot's rate, and connects again whenever the robot goes away. ROS-free.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings of an RtdeClient.
struct RtdeClientConfig
{
  /// The robot's address (IPv4 or IPv6); required.
  std::string robot_ip;
  uint16_t port = rtde::DEFAULT_RTDE_PORT;
  /// Data packages per second; 0: the robot's control rate (500 Hz on e-Series, 125 Hz on CB3).
  double frequency = 0.0;
  /// The variables to read; it must hold every rtde::requiredOutputs(). Variables the controller does not know are
  /// left out unless they are required: the client connects again at once without them (logged and counted; the
  /// guide allows one output recipe per connection) and keeps them out for its life, whatever version the robot
  /// reports later; so it connects again at once no more often than the recipe has variables.
  std::vector<rtde::OutputVariable> outputs = rtde::defaultOutputRecipe();
  std::chrono::milliseconds connect_timeout{ 1000 };
  /// Longest wait for the controller's answer to each setup request.
  std::chrono::milliseconds answer_timeout{ 1000 };
  /// No data package for this long while streaming: the robot is taken as gone, and the client connects again.
  std::chrono::milliseconds data_timeout{ 500 };
  /// Wait between a failed or lost connection and the next attempt.
  std::chrono::milliseconds reconnect_interval{ 1000 };
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The I/O thread to connect and read on, shared with the robot's servers (Driver); empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// Counters and state of an RtdeClient; the counters increase monotonically.
struct RtdeClientStatistics
{
  Counter connection_attempts;
  /// Attempts that ended before data streamed: no connection, refused protocol version or recipe, no answer.
  Counter failed_setups;
  /// Times data started streaming.
  Counter streams_started;
  /// Streams that ended while the client ran: the robot closed the connection, went quiet, or broke the stream.
  Counter streams_lost;
  Counter data_packages;
  /// Packages that did not decode (wrong size, wrong recipe id, a text message without its fields); ignored.
  Counter malformed_packages;
  /// Packages of a type not expected at that moment (an unknown type, a setup answer while streaming); ignored.
  Counter unexpected_packages;
  Counter text_messages;
  /// Data packages whose timestamp came more than 1.5 output periods after the one before (the robot skipped some).
  Counter timestamp_gaps;
  /// Variables of the configured recipe the controller did not know, left out from the next connection on.
  Counter variables_left_out;
  /// True while data packages stream.
  bool streaming = false;
  /// The output frequency of the current or last stream, Hz (0 before the first).
  double frequency = 0.0;
  /// The controller version of the current or last connection ("" before the first).
  std::string controller_version;
  /// Why the last connection failed or ended ("" when none did).
  std::string last_error;
};

/**
 * @brief Reads the robot's state over RTDE (protocol version 2) on an I/O thread (RtdeClientConfig::io_thread, or one
 *        of its own), without blocking it.
 *
 * Per connection: request protocol version 2, read the controller version, set up the output recipe at the
 * configured frequency, start. Then each data package is decoded into an rtde::RobotState and passed to on_state.
 * Every malformed or unexpected package is logged (throttled), counted and ignored; a stream whose package framing
 * breaks, a closed connection and a robot silent for data_timeout end the stream (on_streaming(false, reason)), and
 * the client connects again after reconnect_interval, for as long as it exists.
 */
class RtdeClient
{
public:
  /// Callbacks, each on the I/O thread; they must not destroy the client.
  struct Callbacks
  {
    /// Every decoded data package.
    std::function<void(const rtde::RobotState& state)> on_state;
    /// Every text message of the controller (also logged).
    std::function<void(const rtde::TextMessage& message)> on_text_message;
    /// true when data starts streaming; false with the reason when a stream ends (not at the client's destruction).
    std::function<void(bool streaming, const std::string& reason)> on_streaming;
  };

  /**
   * @brief Starts the client: it connects at once, on the I/O thread.
   * @throws std::invalid_argument for an empty robot_ip, a negative or non-finite frequency, a recipe without a
   *         required variable, or non-positive timeouts.
   */
  RtdeClient(RtdeClientConfig config, Callbacks callbacks);

  /// Closes the connection (on the I/O thread, waiting for it; see RobotServer) and, with a thread of its own, joins
  /// it; no callback runs after it returned.
  ~RtdeClient();

  RtdeClient(const RtdeClient&) = delete;
  RtdeClient& operator=(const RtdeClient&) = delete;

  /// @name Any thread: what they return is copied on the I/O thread, where it changes (they wait for it; at once on it),
  /// so not with a lock held that a callback takes.
  /// @{
  /// True while data packages stream.
  bool isStreaming() const;
  /// The newest robot state of the current stream; nothing while none streams.
  std::optional<rtde::RobotState> latestState() const;
  /// The output recipe of the current or last stream (the configured one less the variables the controller lacks).
  std::vector<rtde::OutputVariable> activeRecipe() const;
  /// A snapshot of the counters and state.
  RtdeClientStatistics statistics() const;
  /// @}

private:
  class Impl;
  std::shared_ptr<IoThread> io_thread_;
  std::shared_ptr<Impl> impl_;
};

}  // namespace core
}  // namespace ur_reverse_interface
