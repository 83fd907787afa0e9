#include "ur_reverse_interface/nodelet/follow_joint_trajectory_server.h"

#include <algorithm>
#include <chrono>

#include "ur_reverse_interface/core/execution/action_wake_schedule.h"

namespace ur_reverse_interface
{
namespace
{
using Result = control_msgs::FollowJointTrajectoryResult;

static_assert(static_cast<int32_t>(core::GoalError::NONE) == Result::SUCCESSFUL &&
                  static_cast<int32_t>(core::GoalError::INVALID_GOAL) == Result::INVALID_GOAL &&
                  static_cast<int32_t>(core::GoalError::PATH_TOLERANCE_VIOLATED) == Result::PATH_TOLERANCE_VIOLATED &&
                  static_cast<int32_t>(core::GoalError::GOAL_TOLERANCE_VIOLATED) == Result::GOAL_TOLERANCE_VIOLATED,
              "core::GoalError numbers its errors as control_msgs does");

/// How a goal handle ends, by core::GoalOutcome (SUCCEEDED, CANCELED: actionlib's PREEMPTED, ABORTED).
using GoalHandle = actionlib::ServerGoalHandle<control_msgs::FollowJointTrajectoryAction>;
constexpr void (GoalHandle::*END_BY_OUTCOME[])(const Result&, const std::string&) = { &GoalHandle::setSucceeded,
                                                                                      &GoalHandle::setCanceled,
                                                                                      &GoalHandle::setAborted };
static_assert(static_cast<int>(core::GoalOutcome::SUCCEEDED) == 0 &&
                  static_cast<int>(core::GoalOutcome::CANCELED) == 1 &&
                  static_cast<int>(core::GoalOutcome::ABORTED) == 2,
              "END_BY_OUTCOME follows core::GoalOutcome");

Result resultOf(int32_t error_code, const std::string& message)
{
  Result result;
  result.error_code = error_code;
  result.error_string = message;
  return result;
}
}  // namespace

FollowJointTrajectoryServer::FollowJointTrajectoryServer(Settings settings, TrajectoryStarter starter,
                                                         TrajectoryCanceler canceler, RejectionCounter reject,
                                                         core::LogHandler log)
  : settings_(std::move(settings)),
    starter_(std::move(starter)),
    canceler_(std::move(canceler)),
    reject_(std::move(reject)),
    log_(std::move(log)),
    execution_(settings_.execution),
    wake_schedule_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / std::max(1.0, settings_.feedback_rate))))
{
}

FollowJointTrajectoryServer::~FollowJointTrajectoryServer()
{
  shutdown();
}

void FollowJointTrajectoryServer::start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason,
                                        core::IoThread& timers)
{
  driver_ = driver;
  no_driver_reason_ = no_driver_reason;
  timers_ = &timers;
  wake_timer_ = std::make_unique<core::IoTimer>(timers, [this] { settle(); });
  {
    std::lock_guard<std::mutex> lock(mutex_);
    running_ = true;
  }
  action_server_ = std::make_unique<ActionServer>(
      nh, "follow_joint_trajectory", [this](GoalHandle goal) { onGoal(goal); },
      [this](GoalHandle goal) { onCancel(goal); }, false);
  action_server_->start();
}

void FollowJointTrajectoryServer::shutdown()
{
  std::unique_lock<std::mutex> lock(mutex_);
  if (!running_)
  {
    return;
  }
  running_ = false;
  cancelOnRobot(lock, apply(execution_.shutdown()));
  lock.unlock();
  // A settle already posted finds running_ false; none runs after this. The timer goes on its thread.
  timers_->runAndWait([this] { wake_timer_.reset(); });
  action_server_.reset();
}

void FollowJointTrajectoryServer::rejectGoal(GoalHandle& handle, int32_t error_code, mapping::Rejection rejection,
                                             const std::string& message)
{
  handle.setRejected(resultOf(error_code, message), message);
  reject_(rejection, "a follow_joint_trajectory goal", message);
  ++rejected_;
}

std::vector<uint64_t> FollowJointTrajectoryServer::apply(const core::ExecutionEffects& effects,
                                                         mapping::Rejection refused_as)
{
  for (const core::GoalEvent& event : effects.events)
  {
    const auto found = goals_.find(event.goal);
    if (found == goals_.end())
    {
      continue;
    }
    GoalHandle& handle = found->second;
    const Result result = resultOf(static_cast<int32_t>(event.error), event.message);
    switch (event.kind)
    {
      case core::GoalEvent::Kind::ACCEPTED:
        handle.setAccepted(event.message);
        if (event.point_count > 0)
        {
          goal_log_throttle_.log(log_, core::LogLevel::INFO, [&] {
            return "follow_joint_trajectory: executing a goal of " + std::to_string(event.point_count) + " points";
          });
        }
        continue;
      case core::GoalEvent::Kind::REJECTED:
        rejectGoal(handle, result.error_code, refused_as, event.message);
        break;
      case core::GoalEvent::Kind::ENDED:
        (handle.*END_BY_OUTCOME[static_cast<std::size_t>(event.outcome)])(result, event.message);
        goal_log_throttle_.log(
            log_, event.outcome == core::GoalOutcome::ABORTED ? core::LogLevel::ERROR : core::LogLevel::INFO, [&] {
              return std::string("follow_joint_trajectory: goal ") + toString(event.outcome) + ": " + event.message;
            });
        break;
    }
    goals_.erase(found);
  }
  if (effects.wake && running_ && !settle_posted_)
  {
    settle_posted_ = true;
    timers_->post([this] { settle(); });
  }
  return effects.cancel_on_robot;
}

void FollowJointTrajectoryServer::cancelOnRobot(std::unique_lock<std::mutex>& lock, const std::vector<uint64_t>& ids)
{
  if (ids.empty())
  {
    return;
  }
  lock.unlock();
  for (uint64_t id : ids)
  {
    const core::Status canceled = canceler_(id);
    if (!canceled.ok())
    {
      // A robot that can no longer report: the driver ends the trajectory with FAILURE (or the monitor's backstop).
      core::logTo(log_, core::LogLevel::WARN,
                  "follow_joint_trajectory: the cancel could not be sent: " + canceled.reason());
    }
  }
  lock.lock();
}

void FollowJointTrajectoryServer::startOnRobot(std::unique_lock<std::mutex>& lock,
                                               const core::TrajectoryStartRequest& request)
{
  // Without the lock: the robot may answer (on a driver thread) before the start returns; the execution finds it.
  lock.unlock();
  const core::Status started = starter_(request.points, request.goal);
  const mapping::Rejection refused_as = !started.ok() && driver_ && driver_->trajectoryConnected()
                                            ? mapping::Rejection::COMMAND_REFUSED
                                            : mapping::Rejection::NO_ROBOT;
  lock.lock();
  cancelOnRobot(lock, apply(execution_.startSent(request.goal, started), refused_as));
}

void FollowJointTrajectoryServer::onGoal(GoalHandle handle)
{
  if (!driver_)
  {
    rejectGoal(handle, Result::INVALID_GOAL, mapping::Rejection::NO_ROBOT, no_driver_reason_);
    return;
  }
  mapping::MappedGoal mapped;
  mapping::GoalMapping checked = mapping::mapFollowJointTrajectoryGoal(
      *handle.getGoal(), settings_.execution.joint_names, settings_.execution.max_points, settings_.defaults,
      ros::Time::now(), mapped);
  if (checked.ok())
  {
    checked = mapping::checkGoalAgainstRobotState(mapped.points, driver_->robotState(), settings_.start_tolerance,
                                                  settings_.execution.joint_names);
  }
  if (!checked.ok())
  {
    rejectGoal(handle, checked.error_code, checked.result.rejection, checked.result.message);
    return;
  }
  if (mapped.acceleration_tolerances_ignored)
  {
    core::logTo(log_, core::LogLevel::WARN,
                "follow_joint_trajectory: the goal's acceleration tolerances are not checked (the robot reports no "
                "joint accelerations); its position and velocity tolerances are");
  }
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t id = next_id_++;
  goals_.emplace(id, handle);
  const std::optional<double> start_at =
      mapped.start.isZero() ? std::nullopt : std::optional<double>(mapped.start.toSec());
  std::optional<core::TrajectoryStartRequest> start_now;
  cancelOnRobot(lock, apply(execution_.accept(id, std::move(mapped.points), mapped.tolerances, start_at, start_now)));
  if (start_now)
  {
    startOnRobot(lock, *start_now);
  }
}

void FollowJointTrajectoryServer::onCancel(GoalHandle handle)
{
  std::unique_lock<std::mutex> lock(mutex_);
  // A goal that ended meanwhile is gone from goals_: actionlib keeps its final state.
  const auto found =
      std::find_if(goals_.begin(), goals_.end(), [&](const auto& goal) { return goal.second == handle; });
  if (found != goals_.end())
  {
    cancelOnRobot(lock, apply(execution_.cancel(found->first)));
  }
}

void FollowJointTrajectoryServer::onTrajectoryResult(uint64_t owner, core::TrajectoryResult result,
                                                     const std::string& reason)
{
  std::lock_guard<std::mutex> lock(mutex_);
  apply(execution_.onTrajectoryResult(owner, result, reason));
}

void FollowJointTrajectoryServer::onTopicTrajectoryStarted()
{
  std::lock_guard<std::mutex> lock(mutex_);
  apply(execution_.onOtherTrajectoryStarted());
}

void FollowJointTrajectoryServer::onRobotState(const core::rtde::RobotState& state)
{
  std::lock_guard<std::mutex> lock(mutex_);
  apply(execution_.onRobotState(state));
}

void FollowJointTrajectoryServer::onRobotStateStream(bool streaming)
{
  std::lock_guard<std::mutex> lock(mutex_);
  apply(execution_.onRobotStateStream(streaming));
}

mapping::TrajectoryActionStatistics FollowJointTrajectoryServer::statistics() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  mapping::TrajectoryActionStatistics statistics;
  static_cast<core::GoalCounts&>(statistics) = execution_.counts();
  statistics.rejected = rejected_;
  statistics.available = true;
  statistics.goal_active = execution_.activeGoal() != 0;
  return statistics;
}

void FollowJointTrajectoryServer::settle()
{
  std::unique_lock<std::mutex> lock(mutex_);
  settle_posted_ = false;
  if (!running_)
  {
    return;
  }
  std::optional<core::TrajectoryStartRequest> start_now;
  const std::vector<uint64_t> cancels = apply(execution_.settle(ros::Time::now().toSec(), start_now));
  if (start_now)
  {
    startOnRobot(lock, *start_now);
  }
  else if (!cancels.empty())
  {
    cancelOnRobot(lock, cancels);
  }
  else if (execution_.phase() == core::ActionGoalPhase::RUNNING &&
           wake_schedule_.takeFeedback(std::chrono::steady_clock::now()))
  {
    const uint64_t id = execution_.activeGoal();
    if (const core::TrajectoryMonitor* monitor = execution_.takeFreshMonitor())
    {
      goals_.at(id).publishFeedback(mapping::feedbackOf(*monitor, settings_.execution.joint_names, ros::Time::now()));
    }
  }
  // Also after a shutdown meanwhile (the lock was let go to call the driver): the wake then finds nothing to do.
  const auto until_start = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(execution_.secondsUntilStart(ros::Time::now().toSec())));
  const auto wake_at = wake_schedule_.nextWake(execution_.phase(), std::chrono::steady_clock::now(), until_start);
  wake_at ? wake_timer_->armAt(*wake_at) : wake_timer_->cancel();
}

}  // namespace ur_reverse_interface
