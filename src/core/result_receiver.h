// Internal: what the trajectory and script command interfaces do with the results the robot sends them.
#pragma once

#include <chrono>
#include <functional>
#include <string>
#include <utility>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/result_stream_reader.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Feeds the bytes a robot connection receives to a ResultStreamReader: each result is counted, logged
 *        (throttled) and passed on; an unknown value and the bytes of a result that stays incomplete are counted,
 * logged (throttled) and ignored. Only the server's internal thread calls it.
 */
template <typename Result, bool (*FROM_WIRE)(int32_t, Result&)>
class ResultReceiver
{
public:
  /// Where the counts go; they outlive the receiver (the owner's statistics).
  struct Counters
  {
    Counter& results;
    Counter& unknown_results;
    Counter& malformed_result_bytes;
  };

  /// @param owner the interface ("trajectory point interface"), @p what the results ("trajectory result").
  ResultReceiver(std::string owner, std::string what, std::chrono::milliseconds reassembly_window,
                 LogHandler log_handler, Counters counters, std::function<void(Result)> on_result)
    : owner_(std::move(owner)),
      what_(std::move(what)),
      reassembly_window_(reassembly_window),
      log_handler_(std::move(log_handler)),
      counters_(counters),
      on_result_(std::move(on_result)),
      reader_(reassembly_window)
  {
    events_.on_result = [this](Result result) {
      ++counters_.results;
      result_throttle_.log(log_handler_, LogLevel::INFO,
                           [&] { return owner_ + ": the robot reports " + what_ + " " + toString(result); });
      if (on_result_)
      {
        on_result_(result);
      }
    };
    events_.on_unknown = [this](int32_t value) {
      ++counters_.unknown_results;
      unknown_throttle_.log(log_handler_, LogLevel::WARN,
                            [&] { return owner_ + ": ignoring unknown " + what_ + " " + std::to_string(value); });
    };
    events_.on_discarded = [this](std::size_t bytes) {
      counters_.malformed_result_bytes += bytes;
      const std::string why = discard_reason_.empty() ? "the rest did not arrive within " +
                                                            std::to_string(reassembly_window_.count()) + " ms"
                                                      : discard_reason_;
      discard_reason_.clear();
      partial_throttle_.log(log_handler_, LogLevel::WARN, [&] {
        return owner_ + ": ignoring " + std::to_string(bytes) + " bytes of an incomplete " + what_ + ": " + why;
      });
    };
  }

  ResultReceiver(const ResultReceiver&) = delete;
  ResultReceiver& operator=(const ResultReceiver&) = delete;

  /// The callbacks of the RobotServer whose connection sends the results: its bytes go to feed(), its end to
  /// connectionEnded(), and @p on_connection (may be empty) hears of both with true and false.
  RobotServer::Callbacks serverCallbacks(std::function<void(bool connected)> on_connection)
  {
    RobotServer::Callbacks callbacks;
    callbacks.on_connect = [on_connection](const ConnectionInfo&) {
      if (on_connection)
      {
        on_connection(true);
      }
    };
    callbacks.on_disconnect = [this, on_connection](const ConnectionInfo&, const std::string&) {
      connectionEnded();
      if (on_connection)
      {
        on_connection(false);
      }
    };
    callbacks.on_data = [this](const ConnectionInfo&, const uint8_t* data, std::size_t size) { feed(data, size); };
    return callbacks;
  }

  void feed(const uint8_t* data, std::size_t size)
  {
    reader_.feed(data, size, std::chrono::steady_clock::now(), events_);
  }

  /// The connection ended: a result it left incomplete is discarded, saying so.
  void connectionEnded()
  {
    if (reader_.pendingBytes() > 0)
    {
      discard_reason_ = "the connection ended";
      reader_.reset(events_);
    }
  }

private:
  const std::string owner_;
  const std::string what_;
  const std::chrono::milliseconds reassembly_window_;
  const LogHandler log_handler_;
  Counters counters_;
  const std::function<void(Result)> on_result_;
  ResultStreamReader<Result, FROM_WIRE> reader_;
  typename ResultStreamReader<Result, FROM_WIRE>::Events events_;
  std::string discard_reason_;
  LogThrottle result_throttle_;
  LogThrottle unknown_throttle_;
  LogThrottle partial_throttle_;
};

}  // namespace core
}  // namespace ur_reverse_interface
