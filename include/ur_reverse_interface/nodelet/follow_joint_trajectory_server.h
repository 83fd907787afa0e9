/**
 * @file follow_joint_trajectory_server.h
 * @brief The control_msgs/FollowJointTrajectory action on the trajectory point interface (built where control_msgs is
 *        found).
 */
#pragma once

#include <actionlib/server/action_server.h>
#include <control_msgs/FollowJointTrajectoryAction.h>
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/execution/action_wake_schedule.h"
#include "ur_reverse_interface/core/execution/trajectory_execution.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/ros/command_mapping.h"
#include "ur_reverse_interface/ros/driver_diagnostics.h"
#include "ur_reverse_interface/ros/follow_joint_trajectory_mapping.h"

namespace ur_reverse_interface
{
/**
 * @brief The action follow_joint_trajectory (control_msgs/FollowJointTrajectory) in the given namespace: an actionlib
 *        adapter of core::TrajectoryExecution, which holds the rules of a goal's life (see there).
 *
 * A goal is checked (mapFollowJointTrajectoryGoal(), the robot's state: it must be read, with every variable the
 * goal is followed by, and a first point at time 0 needs the arm at rest within the start tolerance) and handed to
 * the execution; what the execution says (accept, reject, end, cancel on the robot, start now) is done here, the
 * client's calls under this adapter's lock in the execution's order and the driver calls outside it. Feedback goes
 * out at the feedback rate.
 *
 * Threads: goal and cancel callbacks come on the nodelet's queue; onTrajectoryResult() on a driver thread;
 * onRobotState() on the driver's I/O thread; the nodelet's timers thread (start()) settles the active goal (robot
 * results, tolerances, the start watch, a delayed start) and publishes feedback, woken by the execution or at the times
 * ActionWakeSchedule gives. Nothing here calls the driver while holding its lock.
 */
class FollowJointTrajectoryServer
{
public:
  /// Starts @p points on the robot for goal @p owner (the driver passes the owner back with the robot's result).
  using TrajectoryStarter =
      std::function<core::Status(const std::vector<core::TrajectoryPoint>& points, uint64_t owner)>;
  /// Cancels goal @p owner's trajectory on the robot while it is the newest one started (never a later one).
  using TrajectoryCanceler = std::function<core::Status(uint64_t owner)>;
  using RejectionCounter =
      std::function<void(mapping::Rejection rejection, const std::string& input, const std::string& message)>;

  struct Settings
  {
    /// The goal's rules: the joints in the driver's order, the most points, the start timeout, the step time.
    core::TrajectoryExecution::Settings execution;
    /// What a goal's tolerances fall back on (parameters constraints/...).
    core::TrajectoryTolerances defaults;
    /// Feedback messages per second.
    double feedback_rate = 20.0;
    /// How far (rad, per joint) a first point at time 0 may be from the arm's actual position
    /// (mapping::startAtTheArm()).
    double start_tolerance = mapping::DEFAULT_TRAJECTORY_START_TOLERANCE;
  };

  FollowJointTrajectoryServer(Settings settings, TrajectoryStarter starter, TrajectoryCanceler canceler,
                              RejectionCounter reject, core::LogHandler log);
  ~FollowJointTrajectoryServer();
  FollowJointTrajectoryServer(const FollowJointTrajectoryServer&) = delete;
  FollowJointTrajectoryServer& operator=(const FollowJointTrajectoryServer&) = delete;

  /// Advertises the action in @p nh's namespace. @p driver null: goals are rejected with @p no_driver_reason. The goal
  /// is settled on @p timers, which must run until shutdown() returned.
  void start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason, core::IoThread& timers);
  /// Withdraws the action; an active goal is aborted. Calls that come later are ignored.
  void shutdown();

  /// Goal @p owner's trajectory ended on the robot (the driver's on_trajectory_result, in order).
  void onTrajectoryResult(uint64_t owner, core::TrajectoryResult result, const std::string& reason);
  /// A trajectory from the joint_trajectory topic started: it replaced the running goal's, which is aborted. Called
  /// under the driver's trajectory and servers locks (on_trajectory_started): it takes only this adapter's lock.
  void onTopicTrajectoryStarted();
  /// Every robot state (the driver's on_robot_state); must not block.
  void onRobotState(const core::rtde::RobotState& state);
  void onRobotStateStream(bool streaming);

  mapping::TrajectoryActionStatistics statistics() const;

private:
  using ActionServer = actionlib::ActionServer<control_msgs::FollowJointTrajectoryAction>;
  using GoalHandle = ActionServer::GoalHandle;

  void onGoal(GoalHandle handle);
  void onCancel(GoalHandle handle);
  /// Settles the active goal and arms the next wake; on the timers thread.
  void settle();
  /// Tells the clients what @p effects say (a rejection counted as @p refused_as: what the driver's refusal meant,
  /// found out before the lock was taken) and wakes the thread if asked; lock held. @return the cancels to send.
  std::vector<uint64_t> apply(const core::ExecutionEffects& effects,
                              mapping::Rejection refused_as = mapping::Rejection::NO_ROBOT);
  /// Sends the cancels @p ids on the robot with @p lock released meanwhile (a failure is logged).
  void cancelOnRobot(std::unique_lock<std::mutex>& lock, const std::vector<uint64_t>& ids);
  /// Sends @p request's start with @p lock released meanwhile and does what the execution says to its outcome.
  void startOnRobot(std::unique_lock<std::mutex>& lock, const core::TrajectoryStartRequest& request);
  void rejectGoal(GoalHandle& handle, int32_t error_code, mapping::Rejection rejection, const std::string& message);

  const Settings settings_;
  const TrajectoryStarter starter_;
  const TrajectoryCanceler canceler_;
  const RejectionCounter reject_;
  const core::LogHandler log_;
  /// A goal's start and end lines: four a second get through (two goals), the rest are counted into the next one, so
  /// that a client sending goals as fast as it can does not flood the log.
  core::LogThrottle goal_log_throttle_{ std::chrono::seconds(1), 4 };
  core::Driver* driver_ = nullptr;
  std::string no_driver_reason_;
  std::unique_ptr<ActionServer> action_server_;

  /// Guards what follows; never held while the driver (or the starter) is called.
  mutable std::mutex mutex_;
  bool running_ = false;
  /// A settle() is posted and has not run yet.
  bool settle_posted_ = false;
  uint64_t next_id_ = 1;
  core::TrajectoryExecution execution_;
  core::ActionWakeSchedule wake_schedule_;
  /// The goals the execution has not ended or rejected yet, by id.
  std::map<uint64_t, GoalHandle> goals_;
  /// Goals refused: their mapping, the robot's state, or the driver's refusal to start them.
  std::atomic<uint64_t> rejected_{ 0 };
  core::IoThread* timers_ = nullptr;
  /// The next wake the schedule gives.
  std::unique_ptr<core::IoTimer> wake_timer_;
};

}  // namespace ur_reverse_interface
