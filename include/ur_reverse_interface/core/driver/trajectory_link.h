/**
 * @file trajectory_link.h
 * @brief One driver's trajectories on the servers a ServerSupervisor runs: started one at a time, cancelled, the
 *        answers a CANCEL is owed watched on the I/O thread, each ended for its owner. ROS-free.
 */
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/robot_state_link.h"
#include "ur_reverse_interface/core/driver/server_supervisor.h"
#include "ur_reverse_interface/core/driver/trajectory_runner.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Runs a TrajectoryRunner (what a start sends, how each trajectory ends) against the running servers.
 *
 * One trajectory starts at a time (its lock): the points and START of one never interleave with another's, and none
 * starts between cancelOf()'s check and its CANCEL. A CANCEL arms a timer on the I/O thread for the answers the robot
 * owes (the streaming loop's TrajectoryLedger says when); what is overdue then ends with FAILURE. The first segment of
 * a trajectory starts at the arm's target when the robot state says the arm rests there (RobotStateLink).
 *
 * Threads: execute(), cancel() and cancelOf() from any thread but the I/O thread (execute() waits for it, for the
 * robot state); the server events and the ends on the I/O thread (onServersClosed() runs there and waits).
 */
class TrajectoryLink
{
public:
  TrajectoryLink(std::shared_ptr<IoThread> io_thread, const ServerSupervisor& servers,
                 const RobotStateLink& robot_state, LogHandler log_handler, TrajectoryRunner::Callbacks callbacks);
  /// close().
  ~TrajectoryLink();

  TrajectoryLink(const TrajectoryLink&) = delete;
  TrajectoryLink& operator=(const TrajectoryLink&) = delete;

  /// Driver::executeTrajectory().
  Status execute(const std::vector<TrajectoryPoint>& points, uint64_t owner);
  /// Sends CANCEL for whatever trajectory runs.
  Status cancel();
  /// Driver::cancelTrajectoryOf().
  Status cancelOf(uint64_t owner);
  /// Stops the timer; waits for the I/O thread.
  void close();

  /// @name On the I/O thread.
  /// @{
  void onResult(ServerGeneration& servers, TrajectoryResult result);
  /// The trajectories of @p owners end with FAILURE and @p reason: the robot can no longer report them.
  void lost(const std::vector<uint64_t>& owners, const std::string& reason);
  /// The trajectories of @p owners end with FAILURE: the robot's safety system stopped it (safety mode @p mode).
  void endedBySafetyStop(const std::vector<uint64_t>& owners, int32_t mode);
  /// @}
  /// Servers that ran are closed (@p stopped: by stopServers(), else replaced): @p owners end with FAILURE, on the I/O
  /// thread (this waits for it).
  void onServersClosed(const std::vector<uint64_t>& owners, bool stopped);

  TrajectoryCounters counters() const;

private:
  /// Queues a CANCEL on @p loop and arms the timer for its answers; in ServerSupervisor::withServers().
  Status cancelOn(StreamingLoop& loop);
  /// @name On the I/O thread.
  /// @{
  void armCancelAnswers();
  void onCancelAnswersDue();
  /// @}

  const std::shared_ptr<IoThread> io_thread_;
  const ServerSupervisor& servers_;
  const RobotStateLink& robot_state_;
  TrajectoryRunner runner_;
  /// One trajectory at a time.
  std::mutex trajectory_mutex_;
  /// The I/O thread's, like closed_.
  IoTimer cancel_answers_;
  bool closed_ = false;
};

}  // namespace core
}  // namespace ur_reverse_interface
