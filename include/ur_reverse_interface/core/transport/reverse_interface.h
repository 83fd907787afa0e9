/**
 * @file reverse_interface.h
 * @brief The reverse interface: streams 8 x int32 motion frames to the robot program.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/frames_in_flight.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings of a ReverseInterface.
struct ReverseInterfaceConfig
{
  /// TCP port to listen on; 0 picks a free port (see ReverseInterface::port()).
  uint16_t port = DEFAULT_REVERSE_PORT;
  /// Local address to listen on; empty means all IPv4 interfaces.
  std::string bind_address;
  /// When not empty, only this address may connect.
  std::string robot_ip;
  /// The robot's control period, used by the read-timeout policy: E_SERIES_STEP_TIME or CB3_STEP_TIME.
  std::chrono::milliseconds step_time = E_SERIES_STEP_TIME;
  /// Longest time a write may block when the robot stops reading; then the robot is disconnected.
  std::chrono::milliseconds write_timeout{ 10 };
  /// SO_SNDBUF of the robot connection, bounding how many frames can queue up unread; 0 keeps the kernel default.
  int send_buffer_bytes = 64 * 1024;
  /// Frames a robot program that reports what it read may have unread; further frames (but STOPPED) are held back.
  uint32_t max_frames_in_flight = DEFAULT_MAX_FRAMES_IN_FLIGHT;
  /// A reporting robot program that read no frame for longer than this while frames wait is reported as paused or
  /// stalled; one that keeps falling behind while it reads, as reading too slowly. 0: 20 ms or five steps.
  std::chrono::milliseconds robot_stalled_after{ 0 };
  /// Receives all log messages; empty means stderr.
  LogHandler log_handler;
  /// The robot's I/O thread, shared with its other servers (Driver); empty: one of its own.
  std::shared_ptr<IoThread> io_thread;
};

/// Counters of a ReverseInterface; all monotonically increasing.
struct ReverseInterfaceStatistics
{
  /// Frames handed completely to the kernel.
  Counter frames_sent;
  /// Writes refused because of their input (non-finite or out-of-range value, wrong mode, bad timeout).
  Counter rejected_writes;
  /// Writes that failed with valid input: no robot connected, or the send failed or timed out.
  Counter failed_writes;
  /// Bytes the robot sent on the reverse socket that were no valid report of frames read; they are ignored.
  Counter ignored_bytes_received;
  /// Reports of frames read that counted more frames than were sent, or out of range; ignored.
  Counter invalid_reports;
  /// Frames not sent (or cycles skipped) because the robot program had max_frames_in_flight frames unread.
  Counter held_back_frames;
  /// Times the robot program fell behind: it had max_frames_in_flight frames unread after it had caught up.
  Counter robot_behind_episodes;
  /// The current robot program reports the frames it read (this driver's program does; another driver's may not).
  bool robot_reports_reads = false;
  /// The current robot program is behind now: frames are held back until it reads.
  bool robot_behind = false;
  /// Frames sent to the current robot program (modulo FRAMES_READ_MODULUS).
  uint32_t frames_sent_on_connection = 0;
  /// Frames the current robot program has not reported read; 0 while it does not report.
  uint32_t frames_in_flight = 0;
  /// Most frames unread at once on any connection so far.
  uint32_t max_frames_in_flight_seen = 0;
  /// Milliseconds since the current robot program last reported reading a frame (or connected); -1 without one.
  int64_t ms_since_robot_read = -1;
  /// Counters of the underlying server (connections, bytes).
  RobotServerStatistics server;
};

/**
 * @brief The PC side of the reverse socket: a TCP server that the robot program connects to and that sends it frames
 *        of 8 int32 (read timeout, six values, control mode).
 *
 * One robot at a time (see RobotServer for who may connect). Writes may come from any thread and are serialized;
 * connection events arrive on the I/O thread (the config's io_thread, or one of its own). A write never blocks longer
 * than write_timeout: a robot that does not drain its socket is disconnected and reported. Every refused or failed
 * write returns false and logs why (the first of a series at once, repeats at most once per second) and sends nothing.
 *
 * The robot program reports after each frame it read how many it has read (FRAMES_READ_REPORT_BYTES, see protocol.h);
 * while it has max_frames_in_flight frames unread, no frame but STOPPED is sent, so no frame waits long at a robot that
 * reads slowly or is paused. A program that does not report (another driver's) is warned about and served as before.
 */
class ReverseInterface final : public ServesOneRobot
{
public:
  /// Called on the I/O thread with true when the robot program connected and false when it disconnected, and
  /// the connection concerned.
  using ProgramStateCallback = std::function<void(bool program_running, const ConnectionInfo& connection)>;
  /// Called on the I/O thread when the robot's connection ended.
  using DisconnectionCallback = std::function<void(const ConnectionInfo& connection)>;

  /**
   * @brief Starts listening.
   * @throws std::runtime_error naming the port when it cannot be bound; std::invalid_argument for a non-positive
   *         step_time or write_timeout.
   */
  explicit ReverseInterface(ReverseInterfaceConfig config, ProgramStateCallback program_state_callback = {});

  /// Stops listening and closes the connection (on the I/O thread; see RobotServer). No callback runs after it started.
  ~ReverseInterface();

  ReverseInterface(const ReverseInterface&) = delete;
  ReverseInterface& operator=(const ReverseInterface&) = delete;

  /**
   * @brief Sends a motion target, or an IDLE or STOPPED frame.
   *
   * @param positions the six values for SERVOJ, SPEEDJ, SPEEDL and POSE; must be nullptr for IDLE and STOPPED (their
   *        fields 1-6 are sent as 0).
   * @param control_mode any mode but FORWARD and FREEDRIVE (use the dedicated writers) and the status-only modes.
   * @param read_timeout the robot's timeout for its next read, resolved by resolveReadTimeout() (STOPPED always
   *        sends 100 ms).
   * @return failure with the reason, sending nothing, when no robot is connected or the input is invalid; failure
   *         when the send fails or times out (the connection is then dropped). Refusals are logged (throttled) and
   *         counted. Any thread. Does not allocate on success.
   */
  Status sendMotion(const Vector6d* positions, ControlMode control_mode = ControlMode::IDLE,
                    std::chrono::milliseconds read_timeout = DEFAULT_REALTIME_READ_TIMEOUT);

  /**
   * @brief Sends a FORWARD frame: a trajectory action and the number of points that follow on the trajectory socket.
   * @param point_number points announced with START; must be >= 0.
   * @return as sendMotion(). Any thread.
   */
  Status sendTrajectoryControl(TrajectoryControlMessage trajectory_action, int32_t point_number = 0,
                               std::chrono::milliseconds read_timeout = DEFAULT_NON_REALTIME_READ_TIMEOUT);

  /**
   * @brief Sends a FREEDRIVE frame (START, STOP, or NOOP as keepalive).
   * @return as sendMotion(). Any thread.
   */
  Status sendFreedriveControl(FreedriveControlMessage freedrive_action,
                              std::chrono::milliseconds read_timeout = DEFAULT_NON_REALTIME_READ_TIMEOUT);

  /**
   * @brief Sends an already built frame after checking its mode and timeout against the protocol.
   * @param connection_id when not 0, send only while the robot connection with this ConnectionInfo::id is the current
   *        one: a frame computed for a robot program that has since reconnected is not sent.
   * @return as sendMotion(). Any thread.
   */
  Status sendFrame(const ReverseFrame& frame, uint64_t connection_id = 0);
  /// sendFrame() for a frame checked already (the streaming loop's): not checked again, only that it was checked for
  /// this interface's step time.
  Status sendFrame(const CheckedFrame& frame, uint64_t connection_id = 0);

  /// @name The reference API's writers: the send functions above, true on success (the log says why not).
  /// @{
  bool write(const Vector6d* positions, ControlMode control_mode = ControlMode::IDLE,
             std::chrono::milliseconds read_timeout = DEFAULT_REALTIME_READ_TIMEOUT);
  bool writeTrajectoryControlMessage(TrajectoryControlMessage trajectory_action, int32_t point_number = 0,
                                     std::chrono::milliseconds read_timeout = DEFAULT_NON_REALTIME_READ_TIMEOUT);
  bool writeFreedriveControlMessage(FreedriveControlMessage freedrive_action,
                                    std::chrono::milliseconds read_timeout = DEFAULT_NON_REALTIME_READ_TIMEOUT);
  bool writeFrame(const ReverseFrame& frame, uint64_t connection_id = 0);
  bool writeFrame(const CheckedFrame& frame, uint64_t connection_id = 0);
  /// @}

  /**
   * @brief Registers a callback for the end of a robot connection. Any thread (it waits for the I/O thread: not with
   *        a lock held that a callback takes).
   * @return an id for unregisterDisconnectionCallback().
   */
  uint32_t registerDisconnectionCallback(DisconnectionCallback callback);

  /// Removes a disconnection callback; unknown ids are ignored. Any thread, as registerDisconnectionCallback().
  void unregisterDisconnectionCallback(uint32_t callback_id);

  /**
   * @brief Whether a frame may go to the robot program now: false while a program that reports the frames it read has
   *        max_frames_in_flight of them unread (then it is counted as held back, and why is logged, throttled).
   *
   * The send functions ask it themselves for every frame but STOPPED; a sender that must not lose what it would send
   * (the streaming loop's queued actions) asks before it takes it. Any thread; allocates only to log.
   */
  bool robotCanTakeFrame();

  /// A snapshot of the counters. Any thread.
  ReverseInterfaceStatistics statistics() const;

  /// The robot control period this interface was configured with.
  std::chrono::milliseconds stepTime() const;

private:
  const RobotServer& robotServer() const override;

  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace core
}  // namespace ur_reverse_interface
