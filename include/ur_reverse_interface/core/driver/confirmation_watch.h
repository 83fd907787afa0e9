/**
 * @file confirmation_watch.h
 * @brief When the robot's answer to a request it must answer (a trajectory CANCEL, the END of tool contact) is
 *        overdue. No clock inside: the caller passes the times.
 */
#pragma once

#include <algorithm>
#include <chrono>
#include <optional>

namespace ur_reverse_interface
{
namespace core
{
/// How long the robot program may take to answer a trajectory CANCEL or the END of tool contact, by default: it stops
/// the arm first (stopj at 4 rad/s^2: under a second from full speed), then answers.
constexpr std::chrono::milliseconds DEFAULT_CONFIRMATION_TIMEOUT{ 5000 };
/// The range DriverSettings::confirmation_timeout is taken in.
constexpr std::chrono::milliseconds MIN_CONFIRMATION_TIMEOUT{ 500 };
constexpr std::chrono::milliseconds MAX_CONFIRMATION_TIMEOUT{ 60000 };

/**
 * @brief One kind of request the robot program answers (a CANCEL with its trajectories' results, an END of tool
 *        contact with the detection's result), and by when its answers are due.
 *
 * A request owes a number of answers (a CANCEL: one per trajectory outstanding when it was sent). The first request
 * starts the wait; another while it runs may owe more answers, but does not move the time (the first answer owed is
 * still the first request's). Each answer starts the wait again from that answer while more are owed, and ends it with
 * the last: a robot that answers is given the time for each answer. Overdue is told once (takeOverdue()), with the
 * answers still owed (the oldest requested ones: answers come in order) and the time the wait had: the caller ends
 * what waits for them, and the watch is idle again.
 */
class ConfirmationWatch
{
public:
  using Clock = std::chrono::steady_clock;

  explicit ConfirmationWatch(Clock::duration timeout) : timeout_(timeout)
  {
  }

  /// The time the robot is given for an answer, from the next wait on.
  void setTimeout(Clock::duration timeout)
  {
    timeout_ = timeout;
  }
  Clock::duration timeout() const
  {
    return timeout_;
  }

  /// A request that owes @p answers_owed answers (0 or less: none, nothing changes) was sent at @p now.
  void requested(Clock::time_point now, int answers_owed = 1)
  {
    if (answers_owed <= 0)
    {
      return;
    }
    if (owed_ == 0)
    {
      wait_timeout_ = timeout_;
      due_ = now + timeout_;
    }
    owed_ = std::max(owed_, answers_owed);
  }

  /// The robot answered at @p now (an answer while none is owed changes nothing).
  void answered(Clock::time_point now)
  {
    if (owed_ == 0)
    {
      return;
    }
    --owed_;
    wait_timeout_ = timeout_;
    due_ = owed_ > 0 ? std::optional<Clock::time_point>(now + timeout_) : std::nullopt;
  }

  /// Nothing is owed any more (the robot went, the servers stopped, the caller ended what waited).
  void clear()
  {
    owed_ = 0;
    due_.reset();
  }

  /// By when the next answer is due; nothing: none is owed.
  std::optional<Clock::time_point> due() const
  {
    return due_;
  }
  int owed() const
  {
    return owed_;
  }

  /// An answer the robot did not give in time.
  struct Overdue
  {
    /// The answers still owed then.
    int owed = 0;
    /// The time the robot had for the answer.
    Clock::duration timeout{};
  };

  /// Whether the next answer is overdue at @p now; when it is, the watch is cleared (it is told once).
  std::optional<Overdue> takeOverdue(Clock::time_point now)
  {
    if (!due_ || now < *due_)
    {
      return std::nullopt;
    }
    const Overdue overdue{ owed_, wait_timeout_ };
    clear();
    return overdue;
  }

private:
  Clock::duration timeout_;
  Clock::duration wait_timeout_{};
  int owed_ = 0;
  std::optional<Clock::time_point> due_;
};

}  // namespace core
}  // namespace ur_reverse_interface
