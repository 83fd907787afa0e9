/**
 * @file robot_state_link.h
 * @brief One driver's link to the robot's state over RTDE: the client, the states it acts on, the safety stop it sees
 *        and the robot steps it paces the streaming loop by. ROS-free.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/driver_settings.h"
#include "ur_reverse_interface/core/driver/robot_state_screen.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/streaming/robot_step_pacing.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/rtde_client.h"

namespace ur_reverse_interface
{
namespace core
{
/// A snapshot of a RobotStateLink (RobotStateLink::statistics()).
struct RobotStateLinkStatistics
{
  /// A client runs (the robot state is read).
  bool enabled = false;
  RtdeClientStatistics client;
  /// The newest usable state while the client streams.
  std::optional<rtde::RobotState> latest;
  bool safety_stopped = false;
  /// A robot step aligned the streaming loop within the last five steps.
  bool paced = false;
  /// States not acted on: a NaN or infinite value, a timestamp not after the last usable one.
  Counter non_finite;
  Counter out_of_order;
  /// Times the robot entered a safety stop.
  Counter safety_stops;
};

/**
 * @brief Reads the robot's state for one driver and says what it means for the driver.
 *
 * Each state the RTDE client delivers goes through a RobotStateScreen: a state with a NaN or infinite value, or one
 * not after the last usable one, is counted, logged (throttled) and not acted on. A usable state is kept as the newest
 * one, may mark a robot step for the streaming loop (RobotStepPacing; only with pacing on) and is passed on. A change
 * of the safety stop the screen reports (safety mode other than NORMAL or REDUCED, its end debounced over 20 ms of
 * states) is kept, logged, counted and passed on first.
 *
 * Threads: its state lives on the I/O thread, without a lock: everything it calls back runs there, in the order the
 * robot sent it, and every safety change is made there (also the one apply() makes), so they come one after another.
 * apply(), state() and statistics() run their work there and wait for it (at once on that thread): not to be called
 * with a lock held that a handler there takes. safetyStopped() reads an atomic.
 */
class RobotStateLink
{
public:
  using Clock = std::chrono::steady_clock;

  /// What the link tells its driver, each on the I/O thread; none may call apply() or destroy the link.
  struct Callbacks
  {
    /// The robot's safety system stopped it (@p stopped) or let it go again, in safety mode @p mode.
    std::function<void(bool stopped, int32_t mode)> on_safety_change;
    /// The robot state is no longer read while a safety stop was seen last: it no longer holds motion.
    std::function<void()> on_safety_stop_forgotten;
    /// A usable state marks a robot step at @p now; true when the streaming loop followed it.
    std::function<bool(Clock::time_point now)> on_robot_step;
    /// Every usable state, with whether a safety stop holds motion.
    std::function<void(const rtde::RobotState& state, bool safety_stopped)> on_state;
    /// The state stream started (true) or ended (false, with the reason).
    std::function<void(bool streaming, const std::string& reason)> on_stream;
  };

  /// Reads nothing until apply() enables it. @p step_time: the robot's control period.
  RobotStateLink(std::shared_ptr<IoThread> io_thread, std::chrono::milliseconds step_time, LogHandler log_handler,
                 Callbacks callbacks);
  /// Closes the client (see apply() for what may be held).
  ~RobotStateLink();

  RobotStateLink(const RobotStateLink&) = delete;
  RobotStateLink& operator=(const RobotStateLink&) = delete;

  /**
   * @brief Starts, restarts or stops the client for @p settings and @p robot_ip; nothing when neither changed what the
   *        client does (pace_streaming takes effect without a new client).
   *
   * With the client off, @p forget_safety_stop drops a safety stop seen last (on_safety_stop_forgotten), else it is
   * kept for the next client, which starts from it. Calls from several threads are applied one after another.
   * @return failure when the client could not start.
   */
  Status apply(const RobotStateSettings& settings, const std::string& robot_ip, bool forget_safety_stop);

  /// The newest usable state of the stream that runs; nothing otherwise (disabled, not connected, lost, none yet).
  std::optional<rtde::RobotState> state() const;
  /// A safety stop the robot reported holds motion.
  bool safetyStopped() const;
  RobotStateLinkStatistics statistics() const;

private:
  /// apply(), on the I/O thread.
  Status applyHere(const RobotStateSettings& settings, const std::string& robot_ip, bool forget_safety_stop);
  void onState(const rtde::RobotState& state);
  /// Logs (and counts) a safety stop or its end.
  void logSafetyChange(bool stopped, int32_t mode);

  const std::shared_ptr<IoThread> io_thread_;
  const std::chrono::milliseconds step_time_;
  const LogHandler log_handler_;
  const Callbacks callbacks_;

  /// The I/O thread's, like everything below but the atomics and the counters.
  std::unique_ptr<RtdeClient> client_;
  RobotStateSettings settings_;
  std::string robot_ip_;
  std::optional<rtde::RobotState> latest_;

  std::atomic<bool> safety_stopped_{ false };
  std::atomic<bool> pace_{ true };
  RobotStateScreen screen_{ 1 };
  RobotStepPacing pacing_;
  Counter non_finite_;
  Counter out_of_order_;
  LogThrottle refused_state_throttle_;
  Counter safety_stops_;
  /// Safety stops and their ends, each on its own: every one gets through, unless a peer flips them more than twice a
  /// second (a stop's line is never held back by a release's).
  LogThrottle safety_stop_log_throttle_{ std::chrono::seconds(1), 2 };
  LogThrottle safety_release_log_throttle_{ std::chrono::seconds(1), 2 };
};

}  // namespace core
}  // namespace ur_reverse_interface
