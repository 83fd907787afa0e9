#include "ur_reverse_interface/core/execution/trajectory_execution.h"

#include <cmath>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
/// A state without target speeds counts as at rest.
bool atRest(const rtde::RobotState& state)
{
  return rtde::jointTargetsAtRest(state).value_or(true);
}

/// The robot's target has left @p start: its trajectory runs.
bool leftStart(const rtde::RobotState& state, const Vector6d& start)
{
  const Vector6d here = trajectoryStartOf(state);
  for (std::size_t joint = 0; joint < 6; ++joint)
  {
    if (std::abs(here[joint] - start[joint]) > MOVED_POSITION_RAD)
    {
      return true;
    }
  }
  return !atRest(state);
}

GoalEvent goalEvent(uint64_t goal, GoalEvent::Kind kind, const std::string& message)
{
  GoalEvent event;
  event.goal = goal;
  event.kind = kind;
  event.message = message;
  return event;
}

GoalEvent rejection(uint64_t goal, const std::string& reason)
{
  GoalEvent event = goalEvent(goal, GoalEvent::Kind::REJECTED, reason);
  event.error = GoalError::INVALID_GOAL;
  return event;
}
}  // namespace

const char* toString(GoalOutcome outcome)
{
  switch (outcome)
  {
    case GoalOutcome::SUCCEEDED:
      return "succeeded";
    case GoalOutcome::CANCELED:
      return "canceled";
    case GoalOutcome::ABORTED:
      break;
  }
  return "aborted";
}

Vector6d trajectoryStartOf(const rtde::RobotState& state)
{
  return state.has(rtde::OutputVariable::TARGET_Q) ? state.target_q : state.actual_q;
}

std::string missingGoalVariables(const rtde::RobotState& state)
{
  using rtde::OutputVariable;
  std::string missing;
  for (OutputVariable variable : { OutputVariable::TIMESTAMP, OutputVariable::TARGET_Q, OutputVariable::TARGET_QD,
                                   OutputVariable::ACTUAL_Q, OutputVariable::ACTUAL_QD, OutputVariable::SPEED_SCALING,
                                   OutputVariable::TARGET_SPEED_FRACTION, OutputVariable::RUNTIME_STATE })
  {
    if (!state.has(variable))
    {
      missing += std::string(missing.empty() ? "" : ", ") + rtde::describe(variable).name;
    }
  }
  return missing;
}

std::string goalStartRefusal(const std::vector<TrajectoryPoint>& points, const rtde::RobotState& state)
{
  // A first point at time 0 within the start tolerance of the arm is moved onto the robot's target, where the robot
  // program runs a zero-length first segment (a movej to a time-0 point elsewhere would move at the robot's default
  // speed, which no plan has). While the arm moves the robot first stops it, somewhere else than the target now.
  if (!points.empty() && points.front().duration <= 0.0 && !atRest(state))
  {
    return "the arm moves: a trajectory whose first point is at time 0 starts where the arm stands; send it once the "
           "arm is at rest (or without the point at time 0)";
  }
  return "";
}

TrajectoryExecution::TrajectoryExecution(Settings settings) : settings_(std::move(settings))
{
}

ExecutionEffects TrajectoryExecution::accept(uint64_t id, std::vector<TrajectoryPoint> points,
                                             TrajectoryTolerances tolerances, std::optional<double> start_at,
                                             std::optional<TrajectoryStartRequest>& start_now)
{
  ExecutionEffects effects;
  start_now.reset();
  if (shut_down_)
  {
    effects.events.push_back(rejection(id, "the driver shut down"));
    return effects;
  }
  Goal goal;
  goal.id = id;
  goal.points = std::move(points);
  goal.tolerances = tolerances;
  goal.start_at = start_at;
  const bool delayed = start_at.has_value();
  if (active_ && (delayed || !active_->started))
  {
    // A delayed goal ends the running one now (on the robot too); a goal not started yet is ended at once.
    const uint64_t replaced = active_->started ? active_->id : 0;
    endActive(effects, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
    if (replaced != 0)
    {
      effects.cancel_on_robot.push_back(replaced);
    }
  }
  else if (active_)
  {
    active_->superseded = true;
  }
  if (delayed)
  {
    effects.events.push_back(goalEvent(id, GoalEvent::Kind::ACCEPTED, "starts at its header.stamp"));
    ++counts_.accepted;
    active_.emplace(std::move(goal));
    effects.wake = true;
    return effects;
  }
  start_now = TrajectoryStartRequest{ id, goal.points };
  starting_.emplace(std::move(goal));
  return effects;
}

ExecutionEffects TrajectoryExecution::startSent(uint64_t id, const Status& started)
{
  if (!starting_ || starting_->id != id)
  {
    return delayedStartSent(id, started);
  }
  ExecutionEffects effects;
  Goal goal = std::move(*starting_);
  starting_.reset();
  if (!started.ok())
  {
    if (active_)
    {
      active_->superseded = false;
    }
    effects.events.push_back(rejection(id, started.reason()));
    return effects;
  }
  goal.started = true;
  GoalEvent accepted = goalEvent(id, GoalEvent::Kind::ACCEPTED, "executing on the robot");
  accepted.point_count = goal.points.size();
  effects.events.push_back(std::move(accepted));
  ++counts_.accepted;
  if (shut_down_)
  {
    active_.emplace(std::move(goal));
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the driver shut down");
    effects.cancel_on_robot.push_back(id);
    return effects;
  }
  if (active_)
  {
    // The robot replaced its trajectory by this one.
    endActive(effects, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  }
  if (goal.cancel_requested)
  {
    // Its client canceled it while its start was sent: it ends CANCELED with the robot's answer.
    effects.cancel_on_robot.push_back(id);
  }
  active_.emplace(std::move(goal));
  effects.wake = true;
  return effects;
}

ExecutionEffects TrajectoryExecution::settle(double now, std::optional<TrajectoryStartRequest>& start_now)
{
  ExecutionEffects effects;
  start_now.reset();
  if (!active_ || shut_down_)
  {
    return effects;
  }
  if (!active_->started)
  {
    if (!active_->starting && active_->start_at && now >= *active_->start_at)
    {
      active_->starting = true;
      start_now = TrajectoryStartRequest{ active_->id, active_->points };
    }
    return effects;
  }
  settleRunningGoal(effects);
  return effects;
}

ExecutionEffects TrajectoryExecution::delayedStartSent(uint64_t id, const Status& started)
{
  ExecutionEffects effects;
  if (!active_ || active_->id != id)
  {
    // Canceled or replaced meanwhile: what started must not run for nobody.
    if (started.ok())
    {
      effects.cancel_on_robot.push_back(id);
    }
    return effects;
  }
  active_->starting = false;
  if (!started.ok())
  {
    endActive(effects, GoalOutcome::ABORTED, GoalError::INVALID_GOAL,
              "the trajectory could not start: " + started.reason());
    return effects;
  }
  active_->started = true;
  return effects;
}

ExecutionEffects TrajectoryExecution::cancel(uint64_t id)
{
  ExecutionEffects effects;
  if (starting_ && starting_->id == id)
  {
    starting_->cancel_requested = true;  // canceled on the robot once its start is sent (startSent())
    return effects;
  }
  if (!active_ || active_->id != id)
  {
    return effects;  // ended meanwhile: its client has its final state
  }
  active_->cancel_requested = true;
  if (!active_->started)
  {
    // A start being sent meanwhile finds the goal gone and cancels what it started (delayedStartSent()).
    endActive(effects, GoalOutcome::CANCELED, GoalError::NONE, "canceled before it started");
    return effects;
  }
  // The goal ends CANCELED with the robot's answer (or with the driver's FAILURE for a robot that cannot answer).
  effects.cancel_on_robot.push_back(id);
  return effects;
}

ExecutionEffects TrajectoryExecution::onTrajectoryResult(uint64_t id, TrajectoryResult result,
                                                         const std::string& reason)
{
  ExecutionEffects effects;
  Goal* goal = active_ && active_->id == id ? &*active_ : starting_ && starting_->id == id ? &*starting_ : nullptr;
  if (!goal)
  {
    return effects;  // its goal ended already (replaced, canceled, or a tolerance ended it)
  }
  goal->robot_result = RobotResult{ result, reason };
  effects.wake = true;
  return effects;
}

ExecutionEffects TrajectoryExecution::onOtherTrajectoryStarted()
{
  ExecutionEffects effects;
  if (active_)
  {
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED,
              "replaced on the robot by a trajectory from the joint_trajectory topic");
  }
  return effects;
}

ExecutionEffects TrajectoryExecution::onRobotState(const rtde::RobotState& state)
{
  ExecutionEffects effects;
  robot_state_streaming_ = true;
  if (active_ && (active_->started || active_->starting))
  {
    followState(*active_, state, effects);
  }
  if (starting_)
  {
    followState(*starting_, state, effects);
  }
  return effects;
}

ExecutionEffects TrajectoryExecution::onRobotStateStream(bool streaming)
{
  ExecutionEffects effects;
  robot_state_streaming_ = streaming;
  effects.wake = true;
  return effects;
}

ExecutionEffects TrajectoryExecution::shutdown()
{
  ExecutionEffects effects;
  shut_down_ = true;
  if (active_)
  {
    const uint64_t running_on_robot = active_->started ? active_->id : 0;
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the driver shut down");
    if (running_on_robot != 0)
    {
      effects.cancel_on_robot.push_back(running_on_robot);
    }
  }
  effects.wake = true;
  return effects;
}

uint64_t TrajectoryExecution::activeGoal() const
{
  return active_ ? active_->id : 0;
}

ActionGoalPhase TrajectoryExecution::phase() const
{
  if (!active_)
  {
    return ActionGoalPhase::NONE;
  }
  return active_->started ? ActionGoalPhase::RUNNING : ActionGoalPhase::WAITING_FOR_START;
}

double TrajectoryExecution::secondsUntilStart(double now) const
{
  return active_ && !active_->started && active_->start_at ? *active_->start_at - now : 0.0;
}

const TrajectoryMonitor* TrajectoryExecution::takeFreshMonitor()
{
  if (!active_ || !active_->started || !active_->fresh_state || !active_->monitor)
  {
    return nullptr;
  }
  active_->fresh_state = false;
  return &*active_->monitor;
}

void TrajectoryExecution::endActive(ExecutionEffects& effects, GoalOutcome outcome, GoalError error,
                                    const std::string& message)
{
  GoalEvent event = goalEvent(active_->id, GoalEvent::Kind::ENDED, message);
  event.outcome = outcome;
  event.error = error;
  effects.events.push_back(std::move(event));
  ++(outcome == GoalOutcome::SUCCEEDED  ? counts_.succeeded
     : outcome == GoalOutcome::CANCELED ? counts_.canceled
                                        : counts_.aborted);
  active_.reset();
}

bool TrajectoryExecution::settleRobotResult(ExecutionEffects& effects, const RobotResult& ended)
{
  Goal& goal = *active_;
  if (ended.result == TrajectoryResult::SUCCESS)
  {
    if (!robot_state_streaming_)
    {
      endActive(effects, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED,
                "the robot ended the trajectory, but its state is not read now (RTDE stream down): the goal "
                "tolerances cannot be checked");
      return false;
    }
    if (!goal.monitor && goal.latest_state)
    {
      // Ended before a state at rest came (a very short trajectory): judged on the latest state.
      startMonitor(goal, *goal.latest_state);
      goal.monitor->onRobotState(goal.latest_state->actual_q, goal.latest_state->actual_qd,
                                 goal.latest_state->timestamp, 0.0);
    }
    if (!goal.monitor)
    {
      endActive(effects, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED,
                "the robot ended the trajectory before any of its states arrived: the goal tolerances cannot be "
                "checked");
      return false;
    }
    goal.monitor->onRobotFinished();
    return true;
  }
  if (ended.result == TrajectoryResult::CANCELED && goal.superseded)
  {
    endActive(effects, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  }
  else if (goal.cancel_requested && ended.reason.empty())
  {
    endActive(effects, GoalOutcome::CANCELED, GoalError::NONE, "canceled on the robot");
  }
  else if (ended.result == TrajectoryResult::CANCELED)
  {
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED,
              "the robot canceled the trajectory: another request to the driver ended it (cancel_trajectory, stop, a "
              "streamed command or freedrive)");
  }
  else if (ended.reason.empty())
  {
    endActive(effects, GoalOutcome::ABORTED, GoalError::INVALID_GOAL,
              "the robot program reported FAILURE for the trajectory (its log says why)");
  }
  else
  {
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, ended.reason);
  }
  return false;
}

void TrajectoryExecution::settleRunningGoal(ExecutionEffects& effects)
{
  Goal& goal = *active_;
  if (goal.robot_result)
  {
    const RobotResult ended = *goal.robot_result;
    goal.robot_result.reset();
    if (!settleRobotResult(effects, ended))
    {
      return;
    }
  }
  if (goal.start_watch && goal.start_watch->overdue() && !goal.robot_moving)
  {
    const uint64_t id = goal.id;
    endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED,
              goal.start_watch->reason() + "; the trajectory was canceled");
    effects.cancel_on_robot.push_back(id);
    return;
  }
  if (!goal.monitor)
  {
    return;
  }
  const uint64_t id = goal.id;
  switch (goal.monitor->verdict())
  {
    case TrajectoryVerdict::RUNNING:
      if (!robot_state_streaming_ && goal.monitor->robotFinished())
      {
        endActive(effects, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED,
                  "the robot's state stopped (RTDE stream down) while the joints were not yet within the goal "
                  "tolerances");
      }
      return;
    case TrajectoryVerdict::SUCCEEDED:
      endActive(effects, GoalOutcome::SUCCEEDED, GoalError::NONE, "the joints are within the goal tolerances");
      return;
    case TrajectoryVerdict::PATH_TOLERANCE_VIOLATED: {
      const std::string reason = goal.monitor->reason();
      endActive(effects, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED,
                reason + "; the trajectory was canceled");
      effects.cancel_on_robot.push_back(id);
      return;
    }
    case TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED: {
      const bool robot_finished = goal.monitor->robotFinished();
      const std::string reason = goal.monitor->reason();
      endActive(effects, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED,
                robot_finished ? reason : reason + "; the trajectory was canceled");
      if (!robot_finished)
      {
        effects.cancel_on_robot.push_back(id);
      }
      return;
    }
  }
}

void TrajectoryExecution::startMonitor(Goal& goal, const rtde::RobotState& state) const
{
  goal.monitor.emplace(goal.points, trajectoryStartOf(state), goal.tolerances, settings_.joint_names);
}

void TrajectoryExecution::followState(Goal& goal, const rtde::RobotState& state, ExecutionEffects& effects)
{
  if (goal.superseded)
  {
    return;  // the robot stops it for the newer goal: it is judged no more
  }
  if (!goal.monitor)
  {
    goal.latest_state = state;
    if (!atRest(state))
    {
      // The robot still stops the trajectory this one replaces; it starts this one from rest.
      watchStart(goal, state, TrajectoryStartStage::ARM_AT_REST, 0.0, effects);
      return;
    }
    startMonitor(goal, state);
  }
  if (goal.monitor->verdict() != TrajectoryVerdict::RUNNING)
  {
    return;
  }
  if (!goal.robot_moving)
  {
    // The plan waits at its start until the robot leaves it: the robot reads START at its next step, reads away the
    // points an ended trajectory left, then starts.
    goal.robot_moving = leftStart(state, goal.monitor->plannedAt(0.0).positions);
    if (!goal.robot_moving)
    {
      watchStart(goal, state, TrajectoryStartStage::DEPARTURE, goal.monitor->departureTime(), effects);
    }
  }
  const TrajectoryVerdict verdict = goal.monitor->onRobotState(
      state.actual_q, state.actual_qd, state.timestamp, goal.robot_moving ? rtde::speedScalingFactor(state) : 0.0);
  goal.fresh_state = true;
  if (verdict != TrajectoryVerdict::RUNNING)
  {
    effects.wake = true;
  }
}

void TrajectoryExecution::watchStart(Goal& goal, const rtde::RobotState& state, TrajectoryStartStage stage,
                                     double planned_departure, ExecutionEffects& effects)
{
  if (!goal.start_watch)
  {
    // A replaced trajectory's unread points (up to max_points) come before this one's on the robot's socket.
    goal.start_watch.emplace(settings_.start_timeout,
                             leftoverPointsAllowance(settings_.max_points, settings_.step_time));
  }
  const bool was_overdue = goal.start_watch->overdue();
  if (goal.start_watch->onRobotState(state, stage, planned_departure) && !was_overdue)
  {
    effects.wake = true;
  }
}

}  // namespace core
}  // namespace ur_reverse_interface
