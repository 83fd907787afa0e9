#include "ur_reverse_interface/core/driver/trajectory_runner.h"

#include <utility>

#include "ur_reverse_interface/core/protocol/spline_speed.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
std::string yesNo(bool value)
{
  return value ? "yes" : "no";
}
}  // namespace

TrajectoryRunner::TrajectoryRunner(LogHandler log_handler, Callbacks callbacks)
  : log_handler_(std::move(log_handler)), callbacks_(std::move(callbacks))
{
}

Status TrajectoryRunner::start(ServerGeneration& servers, const std::vector<TrajectoryPoint>& points, uint64_t owner,
                               const std::optional<Vector6d>& arm_target, double max_joint_speed)
{
  const Status started = sendAndStart(servers, points, owner, arm_target, max_joint_speed);
  ++(started.ok() ? counters_.started : counters_.refused);
  return started;
}

Status TrajectoryRunner::sendAndStart(ServerGeneration& servers, const std::vector<TrajectoryPoint>& points,
                                      uint64_t owner, const std::optional<Vector6d>& arm_target, double max_joint_speed)
{
  StreamingLoop& loop = servers.loop();
  // A spline segment the arm cannot follow is refused before anything is sent (the robot program refuses it too, but
  // only when it comes to it, after the points before it have moved the arm). The first segment starts at the arm's
  // target only when the arm rests there: one that replaces a running trajectory starts where the robot stops that.
  const Status feasible = checkSplineSpeeds(
      points, loop.outstandingTrajectories() == 0 ? arm_target : std::optional<Vector6d>(), max_joint_speed);
  if (!feasible.ok())
  {
    logTo(log_handler_, LogLevel::ERROR, "trajectory refused, nothing was sent: " + feasible.reason());
    return feasible;
  }
  const bool reverse = servers.reverseInterface().isRobotConnected();
  const bool trajectory = servers.trajectoryInterface().isRobotConnected();
  if (!reverse || !trajectory)
  {
    return Status::failure("the robot program is not connected to both sockets (reverse: " + yesNo(reverse) +
                           ", trajectory: " + yesNo(trajectory) + ")");
  }
  // Its place first: points whose START never follows would wait in the robot's socket for the next trajectory.
  uint64_t reverse_connection = 0;
  const Status reserved = loop.reserveTrajectoryStart(reverse_connection);
  if (!reserved.ok())
  {
    return reserved;
  }
  // The points go to the trajectory connection of the program that holds the reservation, and only there.
  const uint64_t trajectory_connection = servers.trajectoryInterface().robotConnection().id;
  if (trajectory_connection == 0 || !loop.trajectoryStartReserved(reverse_connection))
  {
    loop.releaseTrajectoryStart(reverse_connection);
    return Status::failure("the robot program reconnected while the trajectory was being sent; nothing was sent");
  }
  // The points go before START: the robot reads them only after the START frame, which announces their number.
  const Status written = servers.trajectoryInterface().sendTrajectoryPoints(points, trajectory_connection);
  if (!written.ok())
  {
    loop.releaseTrajectoryStart(reverse_connection);
    return written;
  }
  // The owner is in the loop's ledger with the START, so even a result that comes at once finds it.
  std::optional<uint64_t> replaced;
  const Status started =
      loop.startReservedTrajectory(static_cast<int32_t>(points.size()), reverse_connection, owner, &replaced);
  if (!started.ok())
  {
    // The robot program reconnected or motion was held during the write, or START could not be queued: its points
    // must not wait for the next trajectory's START.
    servers.trajectoryInterface().dropConnection(
        trajectory_connection, "the START of the trajectory just sent cannot follow its points (" + started.reason() +
                                   "); its points must not be executed by the next trajectory");
    return started;
  }
  if (replaced)
  {
    // A publisher that replaces its trajectory at a high rate gets a line a second.
    replaced_log_throttle_.log(log_handler_, LogLevel::INFO, [&] {
      return "trajectory replaced: owner " + std::to_string(*replaced) + "'s by owner " + std::to_string(owner) +
             "'s (0: no owner); the robot ends the one replaced (CANCELED)";
    });
  }
  if (callbacks_.on_started)
  {
    callbacks_.on_started(owner, replaced);
  }
  return started;
}

void TrajectoryRunner::refused()
{
  ++counters_.refused;
}

void TrajectoryRunner::onResult(ServerGeneration& servers, TrajectoryResult result)
{
  const ResultClaim claim = servers.loop().onTrajectoryResult(result);
  if (claim.whose == ResultOwner::RUNNING)
  {
    deliver(result, "", claim.owner);
    return;
  }
  if (claim.whose == ResultOwner::ABANDONED)
  {
    logTo(log_handler_, LogLevel::INFO,
          std::string("the robot reported ") + toString(result) +
              " for a trajectory the driver had already ended (a safety stop, or a CANCEL it had not answered in "
              "time)");
    return;
  }
  // Counted, not passed on: nothing the PC started is waiting for it.
  ++counters_.unexpected_results;
  unexpected_result_throttle_.log(log_handler_, LogLevel::WARN, [&] {
    return std::string("the robot reported a trajectory result (") + toString(result) +
           ") while none was running; ignored";
  });
}

void TrajectoryRunner::lost(const std::vector<uint64_t>& owners, const std::string& reason)
{
  fail(owners, reason, counters_.lost);
}

void TrajectoryRunner::endedBySafetyStop(const std::vector<uint64_t>& owners, const std::string& mode_name)
{
  fail(owners, "the robot stopped in safety mode " + mode_name + " while the trajectory ran",
       counters_.ended_by_safety_stop);
}

void TrajectoryRunner::endUnansweredCancels(ServerGeneration& servers, std::chrono::steady_clock::time_point now)
{
  std::vector<uint64_t> abandoned;
  const std::optional<std::chrono::milliseconds> timeout = servers.loop().abandonOverdueCancels(now, abandoned);
  if (!timeout || abandoned.empty())
  {
    return;
  }
  counters_.cancel_unconfirmed += abandoned.size();
  fail(abandoned,
       "the robot did not answer the trajectory CANCEL within " + std::to_string(timeout->count()) +
           " ms (confirmation_timeout): the driver abandoned the trajectory (a CANCEL went to the robot again; a "
           "result it still sends is ignored) and the arm may still be moving",
       counters_.lost);
}

void TrajectoryRunner::fail(const std::vector<uint64_t>& owners, const std::string& reason, Counter& counted_in)
{
  if (owners.empty())
  {
    return;
  }
  counted_in += owners.size();
  logTo(log_handler_, LogLevel::WARN,
        std::to_string(owners.size()) + " trajectory(ies) in progress: FAILURE, " + reason);
  for (const uint64_t owner : owners)
  {
    deliver(TrajectoryResult::FAILURE, reason, owner);
  }
}

void TrajectoryRunner::deliver(TrajectoryResult result, const std::string& reason, uint64_t owner)
{
  if (callbacks_.on_result)
  {
    callbacks_.on_result(result, reason, owner);
  }
}

}  // namespace core
}  // namespace ur_reverse_interface
