#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

#include <atomic>
#include <stdexcept>

#include "result_receiver.h"

namespace ur_reverse_interface
{
namespace core
{
class TrajectoryPointInterface::Impl
{
public:
  Impl(TrajectoryPointInterfaceConfig config, ResultCallback result_callback, ConnectionCallback connection_callback)
    : config_(std::move(config)),
      results_("trajectory point interface", "trajectory result", config_.result_reassembly_window, config_.log_handler,
               { counters_.results_received, counters_.unknown_results, counters_.malformed_result_bytes },
               std::move(result_callback))
  {
    RobotServerConfig server_config = robotServerConfig("trajectory point interface", config_);
    server_config.send_buffer_bytes = config_.send_buffer_bytes;

    server_ = std::make_unique<RobotServer>(std::move(server_config),
                                            results_.serverCallbacks(std::move(connection_callback)));
  }

  ~Impl()
  {
    server_.reset();
  }

  Status sendPoints(const TrajectoryPoint* points, std::size_t count, uint64_t connection_id)
  {
    if (count == 0)
    {
      ++counters_.rejected_writes;
      logTo(config_.log_handler, LogLevel::ERROR, "trajectory point interface: refused an empty trajectory");
      return Status::failure("refused an empty trajectory");
    }
    const auto subject = [&] {
      return count == 1 ? std::string("a trajectory point") : "a trajectory of " + std::to_string(count) + " points";
    };
    const auto what = [&](std::size_t index) {
      return count == 1 ? subject() : subject() + " because of point " + std::to_string(index);
    };
    std::vector<uint8_t> bytes;
    try
    {
      bytes.resize(count * TRAJECTORY_POINT_BYTES);
    }
    catch (const std::exception& error)
    {
      return reject(subject() + ": no memory to encode it (" + error.what() + ")");
    }
    for (std::size_t i = 0; i < count; ++i)
    {
      TrajectoryPointFields fields;
      const Status status = encodeTrajectoryPoint(points[i], fields);
      if (!status.ok())
      {
        return reject(what(i) + ": " + status.reason());
      }
      encodeFields(fields.data(), fields.size(), bytes.data() + i * TRAJECTORY_POINT_BYTES);
    }
    std::string error;
    const SendResult result = server_->send(bytes.data(), bytes.size(), &error, connection_id);
    if (result == SendResult::SENT)
    {
      counters_.points_sent += count;
      return Status::success();
    }
    ++counters_.failed_writes;
    if (result == SendResult::NOT_CONNECTED)
    {
      const std::string reason = "cannot send " + std::to_string(count) +
                                 " trajectory points: no robot is connected (or it reconnected since)";
      not_connected_throttle_.log(config_.log_handler, LogLevel::WARN,
                                  [&] { return "trajectory point interface: " + reason; });
      return Status::failure(reason);
    }
    // TIMED_OUT and FAILED were logged by the server when it dropped the connection.
    return Status::failure("sending " + std::to_string(count) + " trajectory points failed (" + toString(result) +
                           "): " + error + "; the trajectory connection was dropped");
  }

  bool dropConnection(uint64_t connection_id, const std::string& reason)
  {
    return server_->drop(connection_id, reason);
  }

  TrajectoryPointInterfaceStatistics statistics() const
  {
    TrajectoryPointInterfaceStatistics statistics = counters_;
    statistics.server = server_->statistics();
    return statistics;
  }

  std::unique_ptr<RobotServer> server_;

private:
  Status reject(const std::string& what)
  {
    ++counters_.rejected_writes;
    rejection_throttle_.log(config_.log_handler, LogLevel::ERROR,
                            [&] { return "trajectory point interface: refused " + what + "; nothing was sent"; });
    return Status::failure("refused " + what);
  }

  const TrajectoryPointInterfaceConfig config_;

  LogThrottle rejection_throttle_;
  LogThrottle not_connected_throttle_;

  TrajectoryPointInterfaceStatistics counters_;
  ResultReceiver<TrajectoryResult, trajectoryResultFromWire> results_;  // internal thread only
};

TrajectoryPointInterface::TrajectoryPointInterface(TrajectoryPointInterfaceConfig config,
                                                   ResultCallback result_callback,
                                                   ConnectionCallback connection_callback)
  : impl_(std::make_unique<Impl>(std::move(config), std::move(result_callback), std::move(connection_callback)))
{
}

TrajectoryPointInterface::~TrajectoryPointInterface() = default;

const RobotServer& TrajectoryPointInterface::robotServer() const
{
  return *impl_->server_;
}

Status TrajectoryPointInterface::sendTrajectoryPoint(const TrajectoryPoint& point)
{
  return impl_->sendPoints(&point, 1, 0);
}

Status TrajectoryPointInterface::sendTrajectoryPoints(const std::vector<TrajectoryPoint>& points,
                                                      uint64_t connection_id)
{
  return impl_->sendPoints(points.data(), points.size(), connection_id);
}

bool TrajectoryPointInterface::writeTrajectoryPoint(const TrajectoryPoint& point)
{
  return sendTrajectoryPoint(point).ok();
}

bool TrajectoryPointInterface::writeTrajectoryPoints(const std::vector<TrajectoryPoint>& points)
{
  return sendTrajectoryPoints(points).ok();
}

bool TrajectoryPointInterface::dropConnection(uint64_t connection_id, const std::string& reason)
{
  return impl_->dropConnection(connection_id, reason);
}

TrajectoryPointInterfaceStatistics TrajectoryPointInterface::statistics() const
{
  return impl_->statistics();
}

}  // namespace core
}  // namespace ur_reverse_interface
