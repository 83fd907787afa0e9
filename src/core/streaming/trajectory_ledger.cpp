#include "ur_reverse_interface/core/streaming/trajectory_ledger.h"

#include <algorithm>

namespace ur_reverse_interface
{
namespace core
{
std::optional<uint64_t> TrajectoryLedger::start(uint64_t owner)
{
  const std::optional<uint64_t> replaced = newestRunning();
  if (full())
  {
    return replaced;  // the caller checks full() first; nothing is recorded
  }
  at(count_) = owner;
  ++count_;
  return replaced;
}

ResultClaim TrajectoryLedger::takeResult(Clock::time_point now)
{
  ResultClaim claim;
  if (count_ == 0)
  {
    return claim;
  }
  if (abandoned_ > 0)
  {
    claim.whose = ResultOwner::ABANDONED;
    --abandoned_;
    dropOldest(1);
    return claim;
  }
  claim.whose = ResultOwner::RUNNING;
  claim.owner = at(0);
  dropOldest(1);
  // Only a running trajectory's result answers a CANCEL: an abandoned one's owes nothing any more.
  if (running() == 0)
  {
    cancel_watch_.clear();
  }
  else
  {
    cancel_watch_.answered(now);
  }
  return claim;
}

int TrajectoryLedger::cancelRequested(Clock::time_point now)
{
  const int owed = running();
  cancel_watch_.requested(now, owed);
  return owed;
}

int TrajectoryLedger::abandon(std::vector<uint64_t>& owners, bool results_can_still_come, int at_most)
{
  const int count = std::min(running(), std::max(0, at_most));
  for (int i = 0; i < count; ++i)
  {
    owners.push_back(at(static_cast<std::size_t>(abandoned_ + i)));
  }
  abandoned_ += count;
  if (!results_can_still_come)
  {
    dropOldest(static_cast<std::size_t>(abandoned_));
    abandoned_ = 0;
  }
  if (count > 0)
  {
    // Nothing more is owed for these: a late result is taken as abandoned's, or cannot come.
    cancel_watch_.clear();
  }
  return count;
}

int TrajectoryLedger::clear(std::vector<uint64_t>& owners)
{
  // Every running one abandoned with no result to wait for takes the abandoned ones along: nothing is left.
  const int ran = abandon(owners, false);
  cancel_watch_.clear();
  return ran;
}

std::optional<TrajectoryLedger::Clock::duration> TrajectoryLedger::abandonOverdue(Clock::time_point now,
                                                                                  std::vector<uint64_t>& owners)
{
  const std::optional<ConfirmationWatch::Overdue> overdue = cancel_watch_.takeOverdue(now);
  if (!overdue)
  {
    return std::nullopt;
  }
  // The oldest ones, as many as still owe their answer (one answered meanwhile no longer runs); a trajectory started
  // after the CANCEL owes nothing and runs on.
  abandon(owners, true, overdue->owed);
  return overdue->timeout;
}

std::optional<uint64_t> TrajectoryLedger::newestRunning() const
{
  if (running() == 0)
  {
    return std::nullopt;
  }
  return at(count_ - 1);
}

void TrajectoryLedger::dropOldest(std::size_t count)
{
  count = std::min(count, count_);
  oldest_ = (oldest_ + count) % CAPACITY;
  count_ -= count;
}

}  // namespace core
}  // namespace ur_reverse_interface
