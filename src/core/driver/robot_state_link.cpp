#include "ur_reverse_interface/core/driver/robot_state_link.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "format_number.h"

namespace ur_reverse_interface
{
namespace core
{
RobotStateLink::RobotStateLink(std::shared_ptr<IoThread> io_thread, std::chrono::milliseconds step_time,
                               LogHandler log_handler, Callbacks callbacks)
  : io_thread_(std::move(io_thread)),
    step_time_(step_time),
    log_handler_(std::move(log_handler)),
    callbacks_(std::move(callbacks)),
    pacing_(step_time)
{
}

RobotStateLink::~RobotStateLink()
{
  io_thread_->runAndWait([this] { client_.reset(); });
}

Status RobotStateLink::apply(const RobotStateSettings& settings, const std::string& robot_ip, bool forget_safety_stop)
{
  Status applied = Status::success();
  io_thread_->runAndWait([&] { applied = applyHere(settings, robot_ip, forget_safety_stop); });
  return applied;
}

Status RobotStateLink::applyHere(const RobotStateSettings& settings, const std::string& robot_ip,
                                 bool forget_safety_stop)
{
  pace_ = settings.pace_streaming;  // takes effect without a new client
  RobotStateSettings wanted = settings;
  wanted.pace_streaming = true;
  RobotStateSettings running = settings_;
  running.pace_streaming = true;
  if (wanted == running && robot_ip == robot_ip_ && (client_ != nullptr) == settings.enabled)
  {
    return Status::success();
  }
  settings_ = settings;
  robot_ip_ = robot_ip;
  client_.reset();  // closes at once here, on its I/O thread
  latest_.reset();  // the previous client's (maybe another robot's)
  // A safety stop's end waits for 20 ms of states that allow motion (RobotStateScreen says why): 10 at 500 Hz.
  const double state_rate =
      settings.frequency > 0.0 ? settings.frequency : 1.0 / std::chrono::duration<double>(step_time_).count();
  screen_ = RobotStateScreen(static_cast<uint32_t>(std::max(1.0, std::round(0.02 * state_rate))), safety_stopped_);
  if (!settings.enabled)
  {
    if (forget_safety_stop && safety_stopped_.exchange(false) && callbacks_.on_safety_stop_forgotten)
    {
      callbacks_.on_safety_stop_forgotten();
    }
    return Status::success();
  }
  RtdeClientConfig config;
  config.robot_ip = robot_ip;
  config.port = settings.port;
  config.frequency = settings.frequency;
  config.data_timeout = settings.data_timeout;
  config.reconnect_interval = settings.reconnect_interval;
  config.log_handler = log_handler_;
  config.io_thread = io_thread_;
  RtdeClient::Callbacks client_callbacks;
  client_callbacks.on_state = [this](const rtde::RobotState& state) { onState(state); };
  client_callbacks.on_streaming = [this](bool streaming, const std::string& reason) {
    if (streaming)
    {
      screen_.onNewStream();
    }
    latest_.reset();  // neither an ended stream's last state nor the next stream's view of it
    if (callbacks_.on_stream)
    {
      callbacks_.on_stream(streaming, reason);
    }
  };
  try
  {
    client_ = std::make_unique<RtdeClient>(config, client_callbacks);
  }
  catch (const std::exception& error)
  {
    // The settings were validated: what is left is the system.
    logTo(log_handler_, LogLevel::ERROR, std::string("cannot start reading the robot state: ") + error.what());
    return Status::failure(std::string("cannot start reading the robot state: ") + error.what());
  }
  return Status::success();
}

void RobotStateLink::onState(const rtde::RobotState& state)
{
  const ScreenedState screened = screen_.onState(state);
  if (screened.safety != SafetyChange::NONE)
  {
    const bool stopped = screened.safety == SafetyChange::STOPPED;
    if (safety_stopped_.exchange(stopped) != stopped)
    {
      logSafetyChange(stopped, state.safety_mode);
      if (callbacks_.on_safety_change)
      {
        callbacks_.on_safety_change(stopped, state.safety_mode);
      }
    }
  }
  if (!screened.usable())
  {
    Counter& refused = screened.refusal == StateRefusal::NON_FINITE ? non_finite_ : out_of_order_;
    ++refused;
    refused_state_throttle_.log(log_handler_, LogLevel::ERROR, [&] {
      return std::string("ignoring a robot state from RTDE: ") +
             (screened.refusal == StateRefusal::NON_FINITE
                  ? "it holds a NaN or infinite value"
                  : "its timestamp " + formatNumber(state.timestamp) + " s is not after the last one's") +
             " (not published, followed or paced by)";
    });
    return;
  }
  latest_ = state;
  const auto now = Clock::now();
  if (pace_ && pacing_.tellsThePhase(screened.since_last, now) && callbacks_.on_robot_step &&
      callbacks_.on_robot_step(now))
  {
    pacing_.paced(now);
  }
  if (callbacks_.on_state)
  {
    callbacks_.on_state(state, safety_stopped_.load());
  }
}

void RobotStateLink::logSafetyChange(bool stopped, int32_t mode)
{
  const std::string mode_name = rtde::safetyModeName(mode);
  if (!stopped)
  {
    safety_release_log_throttle_.log(log_handler_, LogLevel::INFO, [&] {
      return "the robot's safety mode is " + mode_name + " again: motion commands are accepted";
    });
    return;
  }
  ++safety_stops_;
  safety_stop_log_throttle_.log(log_handler_, LogLevel::ERROR, [&] {
    return "the robot's safety system stopped it (safety mode " + mode_name +
           "): the running command is dropped and motion commands are refused until it is NORMAL or REDUCED again";
  });
}

std::optional<rtde::RobotState> RobotStateLink::state() const
{
  std::optional<rtde::RobotState> state;
  io_thread_->runAndWait([&] {
    if (client_ && client_->isStreaming())
    {
      state = latest_;
    }
  });
  return state;
}

bool RobotStateLink::safetyStopped() const
{
  return safety_stopped_.load();
}

RobotStateLinkStatistics RobotStateLink::statistics() const
{
  RobotStateLinkStatistics statistics;
  io_thread_->runAndWait([&] {
    statistics.safety_stopped = safety_stopped_.load();
    statistics.paced = pacing_.recentlyPaced(Clock::now());
    statistics.non_finite = non_finite_;
    statistics.out_of_order = out_of_order_;
    statistics.safety_stops = safety_stops_;
    statistics.enabled = client_ != nullptr;
    if (client_)
    {
      statistics.client = client_->statistics();
      if (client_->isStreaming())
      {
        statistics.latest = latest_;
      }
    }
  });
  return statistics;
}

}  // namespace core
}  // namespace ur_reverse_interface
