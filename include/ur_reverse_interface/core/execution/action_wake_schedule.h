/**
 * @file action_wake_schedule.h
 * @brief When a trajectory action's thread wakes by itself: for a goal's start time and its feedback, never while idle.
 */
#pragma once

#include <algorithm>
#include <chrono>
#include <optional>

namespace ur_reverse_interface
{
namespace core
{
/// Where the goal a trajectory action follows stands, as far as its thread's own wake-ups go.
enum class ActionGoalPhase
{
  NONE,               ///< no goal is active
  WAITING_FOR_START,  ///< a goal waits for the start time its header.stamp asked for
  RUNNING,            ///< a goal's trajectory runs on the robot: feedback is due at the feedback rate
};

/**
 * @brief The timed wake-ups of a trajectory action's thread. Everything else that thread does (a new goal, a cancel,
 *        a robot state, a result) comes with a notification; these are the only times it wakes without one. No clock
 *        inside: the caller passes the times.
 *
 * Idle, it has no deadline: a thread that waited for a feedback time while no goal ran would find that time in the
 * past at every wake-up and spin a core. Waiting for a goal's start, it wakes at the start; running, at the next
 * feedback time, which moves a period on with each feedback (takeFeedback()).
 */
class ActionWakeSchedule
{
public:
  using Clock = std::chrono::steady_clock;

  explicit ActionWakeSchedule(Clock::duration feedback_period) : feedback_period_(feedback_period)
  {
  }

  /**
   * @brief When to wake without a notification, at @p now, in @p phase; @p until_start is how long a waiting goal
   *        still waits (ignored otherwise; none left at or below zero).
   * @return The time, or nothing: wait for a notification.
   */
  std::optional<Clock::time_point> nextWake(ActionGoalPhase phase, Clock::time_point now,
                                            Clock::duration until_start = Clock::duration::zero()) const
  {
    switch (phase)
    {
      case ActionGoalPhase::WAITING_FOR_START:
        return now + std::max(until_start, Clock::duration::zero());
      case ActionGoalPhase::RUNNING:
        return next_feedback_;
      case ActionGoalPhase::NONE:
        break;
    }
    return std::nullopt;
  }

  /// Whether feedback is due at @p now for a running goal; when it is, the next one is due a period from @p now.
  bool takeFeedback(Clock::time_point now)
  {
    if (now < next_feedback_)
    {
      return false;
    }
    next_feedback_ = now + feedback_period_;
    return true;
  }

private:
  Clock::duration feedback_period_;
  Clock::time_point next_feedback_ = Clock::time_point::min();
};

}  // namespace core
}  // namespace ur_reverse_interface
