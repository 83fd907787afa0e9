/**
 * @file trajectory_point_interface.h
 * @brief The trajectory socket: trajectory points (21 x int32) to the robot, results (1 x int32) back.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings of a TrajectoryPointInterface.
struct TrajectoryPointInterfaceConfig
{
  /// TCP port to listen on; 0 picks a free port (see TrajectoryPointInterface::port()).
  uint16_t port = DEFAULT_TRAJECTORY_PORT;
  /// Local address to listen on; empty means all IPv4 interfaces.
  std::string bind_address;
  /// When not empty, only this address may connect.
  std::string robot_ip;
  /// Longest time a write may wait for room in the send buffer. The robot reads points as it executes them, so a
  /// long trajectory can fill the buffer; then the write fails and the robot is disconnected.
  std::chrono::milliseconds write_timeout{ 1000 };
  /// SO_SNDBUF of the robot connection; 0 keeps the kernel default, which grows with the traffic.
  int send_buffer_bytes = 0;
  /// A result message split over several receives is reassembled if its bytes arrive within this window; bytes
  /// older than that are discarded as malformed when the next ones arrive.
  std::chrono::milliseconds result_reassembly_window{ 100 };
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The robot's I/O thread, shared with its other servers (Driver); empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// Counters of a TrajectoryPointInterface; all monotonically increasing.
struct TrajectoryPointInterfaceStatistics
{
  Counter points_sent;
  /// Writes refused because of their content: an invalid point (see encodeTrajectoryPoint()) or no point at all.
  Counter rejected_writes;
  /// Writes with valid points that failed: no robot, or the send failed or timed out.
  Counter failed_writes;
  /// Results with a known value passed to the callback.
  Counter results_received;
  /// Complete 4-byte results with an unknown value; ignored.
  Counter unknown_results;
  /// Bytes of incomplete results that were discarded; ignored.
  Counter malformed_result_bytes;
  RobotServerStatistics server;
};

/**
 * @brief The PC side of the trajectory socket. One robot at a time (see RobotServer).
 *
 * Writes may come from any thread; results and connection events arrive on the I/O thread (the config's io_thread, or
 * one of its own). The robot sends one int32 per finished trajectory; the byte stream is read as 4-byte messages, so a
 * result split over TCP segments still decodes. A complete message with an unknown value, and bytes of a message that
 * stays incomplete, are logged and ignored.
 */
class TrajectoryPointInterface final : public ServesOneRobot
{
public:
  /// Called on the I/O thread with each trajectory result.
  using ResultCallback = std::function<void(TrajectoryResult result)>;
  /// Called on the I/O thread with true when a robot connected and false when it disconnected.
  using ConnectionCallback = std::function<void(bool connected)>;

  /// Starts listening. @throws std::runtime_error naming the port when it cannot be bound.
  explicit TrajectoryPointInterface(TrajectoryPointInterfaceConfig config, ResultCallback result_callback = {},
                                    ConnectionCallback connection_callback = {});

  /// Closes the connection (on the I/O thread; see RobotServer). No callback runs after it started.
  ~TrajectoryPointInterface();

  TrajectoryPointInterface(const TrajectoryPointInterface&) = delete;
  TrajectoryPointInterface& operator=(const TrajectoryPointInterface&) = delete;

  /**
   * @brief Validates all @p points and sends them in one go (84 bytes each).
   * @param connection_id when not 0, only to the connection with this ConnectionInfo::id: a failure, sending nothing,
   *        when the robot has reconnected since.
   * @return failure with the reason, sending nothing, when @p points is empty, any point is invalid (the reason names
   *         its index) or no robot is connected; failure when the send fails or times out (the connection is then
   *         dropped). Refusals are logged (throttled) and counted. Any thread.
   */
  Status sendTrajectoryPoints(const std::vector<TrajectoryPoint>& points, uint64_t connection_id = 0);
  /// sendTrajectoryPoints() for one point.
  Status sendTrajectoryPoint(const TrajectoryPoint& point);

  /// The reference API's writer: sendTrajectoryPoint(), true on success (the log says why not).
  bool writeTrajectoryPoint(const TrajectoryPoint& point);
  /// The reference API's writer: sendTrajectoryPoints(), true on success (the log says why not).
  bool writeTrajectoryPoints(const std::vector<TrajectoryPoint>& points);
  /// Drops the connection @p connection_id if it is still the current one, with whatever it has not delivered (points
  /// whose START will never come must not wait there for the next trajectory). @return false when it is not.
  bool dropConnection(uint64_t connection_id, const std::string& reason);

  /// A snapshot of the counters. Any thread.
  TrajectoryPointInterfaceStatistics statistics() const;

private:
  const RobotServer& robotServer() const override;

  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace core
}  // namespace ur_reverse_interface
