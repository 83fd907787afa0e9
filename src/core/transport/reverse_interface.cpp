#include "ur_reverse_interface/core/transport/reverse_interface.h"

#include <atomic>
#include <map>
#include <stdexcept>
#include <vector>

#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
class ReverseInterface::Impl
{
public:
  Impl(ReverseInterfaceConfig config, ProgramStateCallback program_state_callback)
    : config_(std::move(config)),
      program_state_callback_(std::move(program_state_callback)),
      in_flight_(config_.max_frames_in_flight)
  {
    if (config_.step_time.count() <= 0)
    {
      throw std::invalid_argument("reverse interface: step_time must be positive");
    }
    RobotServerConfig server_config = robotServerConfig("reverse interface", config_);
    server_config.send_buffer_bytes = config_.send_buffer_bytes;

    RobotServer::Callbacks callbacks;
    callbacks.on_connect = [this](const ConnectionInfo& connection) { onConnect(connection); };
    callbacks.on_disconnect = [this](const ConnectionInfo& connection, const std::string&) {
      onDisconnect(connection);
    };
    callbacks.on_data = [this](const ConnectionInfo& connection, const uint8_t* data, std::size_t size) {
      onData(connection, data, size);
    };
    server_ = std::make_unique<RobotServer>(std::move(server_config), std::move(callbacks));
  }

  ~Impl()
  {
    // Joins the internal thread first, so no callback can reach the members below any more.
    server_.reset();
  }

  Status sendMotion(const Vector6d* positions, ControlMode mode, std::chrono::milliseconds read_timeout)
  {
    int32_t timeout_ms = 0;
    const Status timeout_status = resolveReadTimeout(mode, read_timeout, config_.step_time, timeout_ms);
    if (!timeout_status.ok())
    {
      return reject(timeout_status.reason());
    }
    ReverseFrame frame;
    switch (mode)
    {
      case ControlMode::IDLE:
      case ControlMode::STOPPED:
        if (positions != nullptr)
        {
          return reject(std::string(toString(mode)) + " carries no values; pass nullptr as positions");
        }
        frame = mode == ControlMode::IDLE ? buildIdleFrame(timeout_ms) : buildStoppedFrame();
        break;
      case ControlMode::FORWARD:
        return reject("FORWARD frames are written with writeTrajectoryControlMessage()");
      case ControlMode::FREEDRIVE:
        return reject("FREEDRIVE frames are written with writeFreedriveControlMessage()");
      default: {
        if (positions == nullptr)
        {
          return reject(std::string(toString(mode)) + " needs six values, got nullptr");
        }
        const Status status = buildMotionFrame(mode, *positions, timeout_ms, frame);
        if (!status.ok())
        {
          return reject(std::string(toString(mode)) + ": " + status.reason());
        }
      }
    }
    return send(frame);
  }

  Status sendTrajectoryControl(TrajectoryControlMessage action, int32_t point_number,
                               std::chrono::milliseconds read_timeout)
  {
    int32_t timeout_ms = 0;
    Status status = resolveReadTimeout(ControlMode::FORWARD, read_timeout, config_.step_time, timeout_ms);
    ReverseFrame frame;
    if (status.ok())
    {
      status = buildTrajectoryControlFrame(action, point_number, timeout_ms, frame);
    }
    if (!status.ok())
    {
      return reject("trajectory control message: " + status.reason());
    }
    return send(frame);
  }

  Status sendFreedriveControl(FreedriveControlMessage action, std::chrono::milliseconds read_timeout)
  {
    int32_t timeout_ms = 0;
    Status status = resolveReadTimeout(ControlMode::FREEDRIVE, read_timeout, config_.step_time, timeout_ms);
    ReverseFrame frame;
    if (status.ok())
    {
      status = buildFreedriveFrame(action, timeout_ms, frame);
    }
    if (!status.ok())
    {
      return reject("freedrive control message: " + status.reason());
    }
    return send(frame);
  }

  /// @param describe false: a failure to send carries no reason and allocates nothing (writeFrame(), which the
  ///        streaming thread calls every cycle).
  Status sendFrame(const ReverseFrame& frame, uint64_t connection_id, bool describe = true)
  {
    const Status status = validateReverseFrame(frame, config_.step_time);
    if (!status.ok())
    {
      return reject("frame: " + status.reason());
    }
    return send(frame, connection_id, describe);
  }

  Status sendCheckedFrame(const CheckedFrame& frame, uint64_t connection_id, bool describe = true)
  {
    if (frame.stepTime() != config_.step_time)
    {
      if (!describe)
      {
        ++counters_.rejected_writes;
        return Status::failure(std::string());
      }
      return reject("frame: checked for a control period of " + std::to_string(frame.stepTime().count()) +
                    " ms, not this robot's " + std::to_string(config_.step_time.count()) + " ms");
    }
    return send(frame.fields(), connection_id, describe);
  }

  // The callbacks are the I/O thread's, where they run: changed there.
  uint32_t registerDisconnectionCallback(DisconnectionCallback callback)
  {
    uint32_t id = 0;
    server_->runOnIoThread([&] {
      id = ++last_callback_id_;
      disconnection_callbacks_.emplace(id, std::move(callback));
    });
    return id;
  }

  void unregisterDisconnectionCallback(uint32_t callback_id)
  {
    server_->runOnIoThread([&] { disconnection_callbacks_.erase(callback_id); });
  }

  ReverseInterfaceStatistics statistics() const
  {
    ReverseInterfaceStatistics statistics = counters_;
    statistics.robot_reports_reads = in_flight_.robotReports();
    statistics.robot_behind = holding_back_;
    statistics.frames_in_flight = in_flight_.inFlight();
    statistics.frames_sent_on_connection = in_flight_.framesSent();
    statistics.max_frames_in_flight_seen = max_in_flight_seen_;
    if (server_->isConnected())
    {
      statistics.ms_since_robot_read =
          std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - in_flight_.lastProgress()).count();
    }
    statistics.server = server_->statistics();
    return statistics;
  }

  /// See ReverseInterface::robotCanTakeFrame().
  bool robotCanTakeFrame()
  {
    if (in_flight_.mayWrite())
    {
      if (holding_back_.exchange(false))
      {
        const auto held = std::chrono::duration_cast<std::chrono::milliseconds>(
            Clock::now() - Clock::time_point(Clock::duration(held_since_.load())));
        caught_up_throttle_.log(config_.log_handler, LogLevel::INFO, [&] {
          return "reverse interface: the robot program reads its frames again after " + std::to_string(held.count()) +
                 " ms; sending the current command";
        });
      }
      return true;
    }
    ++counters_.held_back_frames;
    const auto now = Clock::now();
    if (!holding_back_.exchange(true))
    {
      held_since_ = now.time_since_epoch().count();
      ++counters_.robot_behind_episodes;
    }
    // A moment behind says nothing yet: a program that reads nothing for a while is paused or stalled, one that keeps
    // falling behind while it reads is too slow for control_rate.
    const auto silent = std::chrono::duration_cast<std::chrono::milliseconds>(now - in_flight_.lastProgress());
    if (silent > stallThreshold())
    {
      behind_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return "reverse interface: the robot program has read no frame for " + std::to_string(silent.count()) +
               " ms with " + std::to_string(in_flight_.inFlight()) +
               " frames unread: it is paused or stalled; holding back frames until it reads again";
      });
    }
    else if (counters_.robot_behind_episodes - slow_reader_mark_ >= SLOW_READER_EPISODES)
    {
      slow_reader_mark_ = counters_.robot_behind_episodes.value();
      behind_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return "reverse interface: the robot program reads frames more slowly than they are sent (behind " +
               std::to_string(SLOW_READER_EPISODES) + " times since the last report of this): check that " +
               "robot_generation matches the robot (step time " + std::to_string(config_.step_time.count()) +
               " ms here) and that control_rate is not above the robot's rate; sending only as fast as it reads";
      });
    }
    return false;
  }

  const ReverseInterfaceConfig config_;
  std::unique_ptr<RobotServer> server_;

private:
  using Clock = FramesInFlight::Clock;

  /// Times behind, while the robot program still reads, before it is reported as reading too slowly.
  static constexpr uint64_t SLOW_READER_EPISODES = 10;

  /// The robot program has not read a frame for this long while frames wait: it is paused or stalled, not slow.
  std::chrono::milliseconds stallThreshold() const
  {
    return config_.robot_stalled_after.count() > 0 ? config_.robot_stalled_after
                                                   : shippedRobotReceiveTimeout(config_.step_time);
  }

  Status reject(const std::string& reason)
  {
    ++counters_.rejected_writes;
    rejection_throttle_.log(config_.log_handler, LogLevel::ERROR,
                            [&] { return "reverse interface: refused to write: " + reason + "; nothing was sent"; });
    return Status::failure(reason);
  }

  /// Sends a frame that was checked against the protocol; success allocates nothing, nor does a failure when not
  /// @p describe.
  Status send(const ReverseFrame& frame, uint64_t connection_id = 0, bool describe = true)
  {
    const bool stopped = frame[FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(ControlMode::STOPPED);
    if (!stopped && !robotCanTakeFrame())
    {
      if (!describe)
      {
        return Status::failure(std::string());
      }
      return Status::failure("the robot program has " + std::to_string(in_flight_.inFlight()) +
                             " frames it has not read yet; nothing was sent");
    }
    const ReverseFrameBytes bytes = encodeReverseFrame(frame);
    std::string error;
    const uint64_t sent_on = connection_id != 0 ? connection_id : server_->connection().id;
    in_flight_.onFrameSending(sent_on);
    const SendResult result = server_->send(bytes.data(), bytes.size(), describe ? &error : nullptr, connection_id);
    if (result == SendResult::SENT)
    {
      ++counters_.frames_sent;
      noteFrameSent();
      return Status::success();
    }
    in_flight_.onFrameNotSent(sent_on);
    ++counters_.failed_writes;
    const char* mode = toString(static_cast<ControlMode>(frame[FRAME_CONTROL_MODE_INDEX]));
    const auto not_connected = [&] {
      return std::string("cannot write a ") + mode +
             (connection_id != 0 && server_->isConnected()
                  ? " frame: it was meant for a robot program connection that has ended"
                  : " frame: no robot program is connected");
    };
    if (result == SendResult::NOT_CONNECTED)
    {
      not_connected_throttle_.log(config_.log_handler, LogLevel::WARN,
                                  [&] { return "reverse interface: " + not_connected(); });
    }
    // TIMED_OUT and FAILED were logged by the server when it dropped the connection.
    if (!describe)
    {
      return Status::failure(std::string());
    }
    if (result == SendResult::NOT_CONNECTED)
    {
      return Status::failure(not_connected());
    }
    return Status::failure(std::string("writing a ") + mode + " frame failed (" + toString(result) + "): " + error +
                           "; the robot connection was dropped");
  }

  void noteFrameSent()
  {
    const uint32_t in_flight = in_flight_.inFlight();
    uint32_t seen = max_in_flight_seen_;
    while (in_flight > seen && !max_in_flight_seen_.compare_exchange_weak(seen, in_flight))
    {
    }
    if (!in_flight_.robotReports() && in_flight_.framesSent() == FRAMES_BEFORE_NOT_REPORTING)
    {
      // Once per connection, and a program that reconnects in a loop gets one line per second.
      not_reporting_throttle_.log(config_.log_handler, LogLevel::WARN, [] {
        return "reverse interface: the robot program reported no frame read after " +
               std::to_string(FRAMES_BEFORE_NOT_REPORTING) +
               " frames (not this driver's robot program?): frames are not held back for it, so a robot that reads "
               "slowly or is paused gets them late";
      });
    }
  }

  void onConnect(const ConnectionInfo& connection)
  {
    in_flight_.restart(connection.id, Clock::now());
    holding_back_ = false;
    if (program_state_callback_)
    {
      program_state_callback_(true, connection);
    }
  }

  void onDisconnect(const ConnectionInfo& connection)
  {
    // Nothing is unread at a robot that is gone: no cycle is held back for it.
    in_flight_.restart(0, Clock::now());
    holding_back_ = false;
    if (program_state_callback_)
    {
      program_state_callback_(false, connection);
    }
    // A copy: a callback may register or unregister one.
    std::vector<DisconnectionCallback> callbacks;
    for (const auto& entry : disconnection_callbacks_)
    {
      callbacks.push_back(entry.second);
    }
    for (const auto& callback : callbacks)
    {
      callback(connection);
    }
  }

  void onData(const ConnectionInfo& connection, const uint8_t* data, std::size_t size)
  {
    const bool reported_before = in_flight_.robotReports();
    const FrameReports reports = in_flight_.onBytes(connection.id, data, size, Clock::now());
    if (!reported_before && in_flight_.robotReports())
    {
      logTo(config_.log_handler, LogLevel::INFO,
            "reverse interface: the robot program reports the frames it read; at most " +
                std::to_string(in_flight_.maxInFlight()) + " are kept unread");
    }
    if (reports.invalid > 0)
    {
      counters_.invalid_reports += reports.invalid;
      counters_.ignored_bytes_received += reports.invalid * FRAMES_READ_REPORT_BYTES;
      ignored_data_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return "reverse interface: ignoring " + std::to_string(reports.invalid) +
               " reports from the robot of more frames read than were sent (or out of range)";
      });
    }
  }

  const ProgramStateCallback program_state_callback_;

  std::map<uint32_t, DisconnectionCallback> disconnection_callbacks_;
  uint32_t last_callback_id_ = 0;

  LogThrottle rejection_throttle_;
  LogThrottle not_connected_throttle_;
  LogThrottle ignored_data_throttle_;
  LogThrottle behind_throttle_;
  LogThrottle caught_up_throttle_;
  LogThrottle not_reporting_throttle_;

  FramesInFlight in_flight_;
  std::atomic<bool> holding_back_{ false };
  std::atomic<Clock::rep> held_since_{ 0 };
  std::atomic<uint32_t> max_in_flight_seen_{ 0 };
  std::atomic<uint64_t> slow_reader_mark_{ 0 };

  ReverseInterfaceStatistics counters_;
};

ReverseInterface::ReverseInterface(ReverseInterfaceConfig config, ProgramStateCallback program_state_callback)
  : impl_(std::make_unique<Impl>(std::move(config), std::move(program_state_callback)))
{
}

ReverseInterface::~ReverseInterface() = default;

const RobotServer& ReverseInterface::robotServer() const
{
  return *impl_->server_;
}

Status ReverseInterface::sendMotion(const Vector6d* positions, ControlMode control_mode,
                                    std::chrono::milliseconds read_timeout)
{
  return impl_->sendMotion(positions, control_mode, read_timeout);
}

Status ReverseInterface::sendTrajectoryControl(TrajectoryControlMessage trajectory_action, int32_t point_number,
                                               std::chrono::milliseconds read_timeout)
{
  return impl_->sendTrajectoryControl(trajectory_action, point_number, read_timeout);
}

Status ReverseInterface::sendFreedriveControl(FreedriveControlMessage freedrive_action,
                                              std::chrono::milliseconds read_timeout)
{
  return impl_->sendFreedriveControl(freedrive_action, read_timeout);
}

Status ReverseInterface::sendFrame(const ReverseFrame& frame, uint64_t connection_id)
{
  return impl_->sendFrame(frame, connection_id);
}

bool ReverseInterface::write(const Vector6d* positions, ControlMode control_mode,
                             std::chrono::milliseconds read_timeout)
{
  return sendMotion(positions, control_mode, read_timeout).ok();
}

bool ReverseInterface::writeTrajectoryControlMessage(TrajectoryControlMessage trajectory_action, int32_t point_number,
                                                     std::chrono::milliseconds read_timeout)
{
  return sendTrajectoryControl(trajectory_action, point_number, read_timeout).ok();
}

bool ReverseInterface::writeFreedriveControlMessage(FreedriveControlMessage freedrive_action,
                                                    std::chrono::milliseconds read_timeout)
{
  return sendFreedriveControl(freedrive_action, read_timeout).ok();
}

Status ReverseInterface::sendFrame(const CheckedFrame& frame, uint64_t connection_id)
{
  return impl_->sendCheckedFrame(frame, connection_id);
}

bool ReverseInterface::writeFrame(const CheckedFrame& frame, uint64_t connection_id)
{
  return impl_->sendCheckedFrame(frame, connection_id, false).ok();
}

bool ReverseInterface::writeFrame(const ReverseFrame& frame, uint64_t connection_id)
{
  return impl_->sendFrame(frame, connection_id, false).ok();
}

uint32_t ReverseInterface::registerDisconnectionCallback(DisconnectionCallback callback)
{
  return impl_->registerDisconnectionCallback(std::move(callback));
}

void ReverseInterface::unregisterDisconnectionCallback(uint32_t callback_id)
{
  impl_->unregisterDisconnectionCallback(callback_id);
}

bool ReverseInterface::robotCanTakeFrame()
{
  return impl_->robotCanTakeFrame();
}

ReverseInterfaceStatistics ReverseInterface::statistics() const
{
  return impl_->statistics();
}

std::chrono::milliseconds ReverseInterface::stepTime() const
{
  return impl_->config_.step_time;
}

}  // namespace core
}  // namespace ur_reverse_interface
