/**
 * @file robot_step_pacing.h
 * @brief Which arrivals of the robot's states tell the robot's step phase to the streaming loop.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief The rule by which the driver moves the streaming loop's cycle onto the robot's control step: a state that
 *        reached the PC one robot step after the one before, and at least half a step after the last state that
 *        paced the loop. No clock inside: the caller passes when each state arrived, so the rule is tested in
 *        virtual time.
 *
 * States of a lower RTDE rate, after skipped packages, and the first of a stream say nothing of the step's phase;
 * neither do states the PC read in a burst (it read them late), which arrive within a fraction of a step of each
 * other. Arrivals are given from one thread (the RTDE client's); recentlyPaced() may be asked from any.
 */
class RobotStepPacing
{
public:
  using Clock = std::chrono::steady_clock;

  /// @p step_time: the robot's control period.
  explicit RobotStepPacing(std::chrono::nanoseconds step_time) : step_time_(step_time)
  {
  }

  /**
   * Whether the state that arrived at @p arrived, @p since_last of the robot's time (s) after the usable state before
   * it (nothing for a stream's first), tells the step's phase. The caller paces the loop on a yes and reports with
   * paced() whether the loop took it.
   */
  bool tellsThePhase(std::optional<double> since_last, Clock::time_point arrived) const;

  /// The loop's cycle was moved onto the robot's step at @p at.
  void paced(Clock::time_point at)
  {
    last_paced_ns_ = nanosecondsOf(at);
  }

  /// Whether a state paced the loop within the last five robot steps before @p now.
  bool recentlyPaced(Clock::time_point now) const;

private:
  static int64_t nanosecondsOf(Clock::time_point at)
  {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(at.time_since_epoch()).count();
  }

  const std::chrono::nanoseconds step_time_;
  /// When the loop was last paced, ns since the clock's epoch; nothing paced it while 0.
  std::atomic<int64_t> last_paced_ns_{ 0 };
};

}  // namespace core
}  // namespace ur_reverse_interface
