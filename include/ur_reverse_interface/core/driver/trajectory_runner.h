/**
 * @file trajectory_runner.h
 * @brief Trajectories on one driver's servers: a start (points, then START), the robot's results passed to their
 *        owners, and the trajectories the driver ends itself because the robot can no longer report them.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/server_generation.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

namespace ur_reverse_interface
{
namespace core
{
/// Trajectory counters over the driver's life (DriverStatistics has their meanings).
struct TrajectoryCounters
{
  Counter started;
  Counter refused;
  Counter lost;
  Counter unexpected_results;
  Counter cancel_unconfirmed;
  Counter ended_by_safety_stop;
};

/**
 * @brief Starts trajectories on a ServerGeneration and ends each one exactly once for its owner.
 *
 * Which trajectory a result is for is the streaming loop's TrajectoryLedger's to say; this class words and counts
 * what happens and calls the owner. No lock of its own: the driver serializes starts (its trajectory lock, with the
 * servers' shared lock), and every result and failure comes on the I/O thread.
 */
class TrajectoryRunner
{
public:
  /// The driver's on_trajectory_result and on_trajectory_started (DriverCallbacks).
  struct Callbacks
  {
    std::function<void(TrajectoryResult result, const std::string& reason, uint64_t owner)> on_result;
    std::function<void(uint64_t owner, std::optional<uint64_t> replaced)> on_started;
  };

  TrajectoryRunner(LogHandler log_handler, Callbacks callbacks);

  /**
   * @brief Refuses a spline the arm cannot follow, then sends @p points on the trajectory socket of @p servers and
   *        queues START for @p owner. Needs the program on both sockets. The driver's trajectory lock and the servers'
   *        shared lock held.
   * @param arm_target the arm's target while it rests there (the first segment starts at it); nothing otherwise.
   */
  Status start(ServerGeneration& servers, const std::vector<TrajectoryPoint>& points, uint64_t owner,
               const std::optional<Vector6d>& arm_target, double max_joint_speed);
  /// Counts a trajectory refused before it reached the servers.
  void refused();

  /// @name On the I/O thread.
  /// @{
  /// The robot reported @p result on @p servers' trajectory socket.
  void onResult(ServerGeneration& servers, TrajectoryResult result);
  /// The trajectories of @p owners end with FAILURE: the robot can no longer report them (@p reason).
  void lost(const std::vector<uint64_t>& owners, const std::string& reason);
  /// The trajectories of @p owners end with FAILURE: the robot's safety system stopped it (safety mode @p mode_name).
  void endedBySafetyStop(const std::vector<uint64_t>& owners, const std::string& mode_name);
  /// At @p now, the trajectories on @p servers whose CANCEL the robot did not answer in time end with FAILURE.
  void endUnansweredCancels(ServerGeneration& servers, std::chrono::steady_clock::time_point now);
  /// @}

  TrajectoryCounters counters() const
  {
    return counters_;
  }

private:
  Status sendAndStart(ServerGeneration& servers, const std::vector<TrajectoryPoint>& points, uint64_t owner,
                      const std::optional<Vector6d>& arm_target, double max_joint_speed);
  void fail(const std::vector<uint64_t>& owners, const std::string& reason, Counter& counted_in);
  void deliver(TrajectoryResult result, const std::string& reason, uint64_t owner);

  const LogHandler log_handler_;
  const Callbacks callbacks_;
  TrajectoryCounters counters_;
  LogThrottle unexpected_result_throttle_;
  LogThrottle replaced_log_throttle_;
};

}  // namespace core
}  // namespace ur_reverse_interface
