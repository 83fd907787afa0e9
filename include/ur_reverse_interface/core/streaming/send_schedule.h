/**
 * @file send_schedule.h
 * @brief When the streaming loop may send: the regular cycles and the early ones for new input.
 */
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief When the streaming loop may send: at most one frame per period in the long run (the robot reads one per
 *        control step, so more would queue up stale frames), yet new input goes out at once.
 *
 * A regular cycle (a repeat of the setpoint, a keepalive) runs at nextRegular(). New input may run a cycle early, from
 * earliestForNewInput() on, one period before the next regular one; that cycle takes the regular one's place. So the
 * robot never gets more than two frames within one period and the long-run rate is the control rate exactly, while a
 * command that arrives at or below the control rate is sent without waiting for the next tick. No clock inside: the
 * caller passes the times.
 */
class SendSchedule
{
public:
  using Clock = std::chrono::steady_clock;

  explicit SendSchedule(Clock::time_point first_cycle) : next_regular_(first_cycle)
  {
  }
  /// When the next regular cycle is due.
  Clock::time_point nextRegular() const
  {
    return next_regular_;
  }
  /// The earliest time a cycle may run for new input.
  Clock::time_point earliestForNewInput(std::chrono::nanoseconds period) const
  {
    return next_regular_ - period + lead_;
  }
  /// The earliest time any cycle may run so that no three run within one period as the clock saw them: a late
  /// regular cycle followed at once by one for new input would otherwise leave the next regular one as the third.
  Clock::time_point thirdCycleNotBefore(std::chrono::nanoseconds period) const
  {
    return ran_before_last_ == Clock::time_point::min() ? ran_before_last_ : ran_before_last_ + period;
  }
  /**
   * @brief Robot pacing: the robot's control step ended at @p robot_step (its state arrived).
   *
   * The regular cycles move onto the robot's steps, @p lead before its next step reads (@p robot_step plus a period),
   * so that the frame is there when it does: of the times robot_step + period - lead + n periods, the one nearest to
   * where the next regular cycle was. The first step's error is taken at once, later ones a fifth at a time: that
   * follows a drifting robot clock and averages out the jitter of the states' arrival (a state the PC handles late
   * moves the cycles by a fifth of its lateness, not all of it). While paced, new input may go early only from the
   * robot's step on (earliestForNewInput()), so that no robot step gets two frames; an early cycle's taking the next
   * regular one's place is kept. Pacing ends when no robot step came for two periods (ranAt()).
   */
  void alignTo(Clock::time_point robot_step, std::chrono::nanoseconds period, std::chrono::nanoseconds lead)
  {
    const Clock::time_point phase = robot_step + period - lead;
    const double offset = static_cast<double>((next_regular_ - phase).count());
    const auto periods = static_cast<int64_t>(std::llround(offset / static_cast<double>(period.count())));
    const Clock::time_point target = phase + std::chrono::duration_cast<Clock::duration>(periods * period);
    const Clock::duration error = target - next_regular_;
    next_regular_ += paced() ? error / 5 : error;
    lead_ = lead;
    paced_until_ = robot_step + 2 * period;
  }
  /// Whether robot steps pace the schedule (alignTo() within the last two periods, as of the last ranAt()).
  bool paced() const
  {
    return paced_until_ != Clock::time_point::min();
  }

  /// Records a cycle that ran at @p now. After a stall of more than a period it starts again from @p now rather than
  /// catching up with a burst.
  void ranAt(Clock::time_point now, std::chrono::nanoseconds period)
  {
    if (paced_until_ != Clock::time_point::min() && now > paced_until_)
    {
      lead_ = Clock::duration::zero();  // the robot's steps stopped coming: the PC clock alone
      paced_until_ = Clock::time_point::min();
    }
    next_regular_ = now - next_regular_ > period ? now + period : next_regular_ + period;
    ran_before_last_ = last_ran_;
    last_ran_ = now;
  }

private:
  Clock::time_point next_regular_;
  Clock::time_point last_ran_ = Clock::time_point::min();
  Clock::time_point ran_before_last_ = Clock::time_point::min();
  /// While paced: how long before the robot's step the regular cycles run; zero otherwise.
  Clock::duration lead_ = Clock::duration::zero();
  Clock::time_point paced_until_ = Clock::time_point::min();
};

}  // namespace core
}  // namespace ur_reverse_interface
