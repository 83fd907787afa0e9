/**
 * @file trajectory_ledger.h
 * @brief The trajectories started on one robot connection, oldest first, from their START until the robot reports
 *        their result: whose each result is, what a new START replaces, and the robot's answers owed to a CANCEL.
 *        No lock and no clock inside: its owner (the StreamingLoop) holds its lock and passes the times.
 */
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "ur_reverse_interface/core/driver/confirmation_watch.h"

namespace ur_reverse_interface
{
namespace core
{
/// Whose a trajectory result from the robot is (TrajectoryLedger::takeResult()).
enum class ResultOwner
{
  RUNNING,    ///< a running trajectory's: pass it on to its owner
  ABANDONED,  ///< a trajectory's the driver already ended (TrajectoryLedger::abandon()): nobody waits for it
  NOBODY,     ///< no trajectory was started that has not had its result
};

/// What a result from the robot belongs to.
struct ResultClaim
{
  ResultOwner whose = ResultOwner::NOBODY;
  /// The tag the trajectory was started with (0: none); for RUNNING only.
  uint64_t owner = 0;
};

/**
 * @brief One robot connection's trajectories, oldest first: each with its owner's tag, running or abandoned.
 *
 * The robot program reports one result per START, in the order of the STARTs, and a START while a trajectory runs
 * replaces it (the robot reports CANCELED for the one it replaced). So a result is always the oldest entry's: an
 * abandoned one's (the driver ended it already: nobody waits for it) or a running one's (passed on to its owner).
 * Abandoned entries are always the oldest ones: only the oldest running ones are abandoned.
 *
 * A CANCEL makes every trajectory running then owe its answer (ConfirmationWatch): a trajectory started after it owes
 * nothing. Ending trajectories on the driver's side (abandon(), clear()) forgets the answers owed.
 *
 * Its place is fixed (CAPACITY entries) and nothing in it allocates: it is used under the streaming loop's lock. The
 * owners it returns are appended to a vector the caller reserved CAPACITY places in beforehand.
 */
class TrajectoryLedger
{
public:
  using Clock = std::chrono::steady_clock;
  /// Trajectories that may await their result at once: a START while CAPACITY do is refused (full()).
  static constexpr std::size_t CAPACITY = 64;

  explicit TrajectoryLedger(Clock::duration confirmation_timeout) : cancel_watch_(confirmation_timeout)
  {
  }

  /// The time the robot is given for each answer to a CANCEL, from the next wait on.
  void setConfirmationTimeout(Clock::duration timeout)
  {
    cancel_watch_.setTimeout(timeout);
  }

  /// No place for another START: CAPACITY trajectories await their result.
  bool full() const
  {
    return count_ == CAPACITY;
  }

  /**
   * @brief A START for @p owner's trajectory was queued for the robot; not full().
   * @return the owner of the trajectory it replaces on the robot (the newest running one); nothing while none runs.
   */
  std::optional<uint64_t> start(uint64_t owner);

  /// The robot reported a result at @p now: the oldest entry's, which goes. A running one's answers a CANCEL owed.
  ResultClaim takeResult(Clock::time_point now);

  /// A CANCEL was queued at @p now: every running trajectory owes its answer. @return how many owe one.
  int cancelRequested(Clock::time_point now);

  /**
   * @brief Ends running trajectories on the driver's side, the oldest first, at most @p at_most of them.
   * @param results_can_still_come true: they stay, abandoned, for the results the robot may still send; false (the
   *        trajectory socket closed): none can come, so they go, and the ones abandoned earlier too.
   * @param[out] owners their owners are appended, the oldest first.
   * @return how many were abandoned.
   */
  int abandon(std::vector<uint64_t>& owners, bool results_can_still_come = true,
              int at_most = std::numeric_limits<int>::max());

  /// The connection ended: every entry goes; the owners of the running ones are appended to @p owners, the oldest
  /// first. @return how many ran.
  int clear(std::vector<uint64_t>& owners);

  /// When the robot's next answer to a CANCEL is due; nothing while none is owed.
  std::optional<Clock::time_point> cancelAnswerDue() const
  {
    return cancel_watch_.due();
  }

  /// At @p now, whether an answer to a CANCEL is overdue; if so, the trajectories that still owe one are abandoned
  /// (abandon()): their owners are appended to @p owners. Told once. @return the time the robot had for the answer.
  std::optional<Clock::duration> abandonOverdue(Clock::time_point now, std::vector<uint64_t>& owners);

  /// Trajectories started and not reported back (abandoned ones not counted).
  int running() const
  {
    return static_cast<int>(count_) - abandoned_;
  }
  /// Entries, running and abandoned: places taken of CAPACITY.
  std::size_t entries() const
  {
    return count_;
  }
  /// Trajectories the driver ended whose results the robot has not sent yet.
  int abandoned() const
  {
    return abandoned_;
  }
  /// The owner of the newest running trajectory; nothing while none runs.
  std::optional<uint64_t> newestRunning() const;

private:
  uint64_t& at(std::size_t index_from_oldest)
  {
    return owners_[(oldest_ + index_from_oldest) % CAPACITY];
  }
  const uint64_t& at(std::size_t index_from_oldest) const
  {
    return owners_[(oldest_ + index_from_oldest) % CAPACITY];
  }
  void dropOldest(std::size_t count);

  /// The owners, a ring from oldest_ on, count_ of them; the first abandoned_ are abandoned.
  std::array<uint64_t, CAPACITY> owners_{};
  std::size_t oldest_ = 0;
  std::size_t count_ = 0;
  int abandoned_ = 0;
  ConfirmationWatch cancel_watch_;
};

}  // namespace core
}  // namespace ur_reverse_interface
