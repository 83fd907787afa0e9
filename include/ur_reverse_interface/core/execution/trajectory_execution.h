/**
 * @file trajectory_execution.h
 * @brief The life of a trajectory goal, from its acceptance to its end (the FollowJointTrajectory action's rules), as
 *        a state machine with no thread, lock or clock: the robot's states, its results and the time are passed in.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/execution/action_wake_schedule.h"
#include "ur_reverse_interface/core/execution/trajectory_monitor.h"
#include "ur_reverse_interface/core/execution/trajectory_start_watch.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// How a goal ended (an action's terminal states).
enum class GoalOutcome
{
  SUCCEEDED,
  CANCELED,  ///< canceled by its client or replaced by a newer goal (actionlib: PREEMPTED)
  ABORTED,
};

/// "succeeded", "canceled" or "aborted".
const char* toString(GoalOutcome outcome);

/// Why a goal ended or was refused: control_msgs/FollowJointTrajectoryResult's error codes, with their numbers.
enum class GoalError : int32_t
{
  NONE = 0,  ///< SUCCESSFUL
  INVALID_GOAL = -1,
  PATH_TOLERANCE_VIOLATED = -4,
  GOAL_TOLERANCE_VIOLATED = -5,
};

/// Something that happened to a goal, for the caller to tell the goal's client.
struct GoalEvent
{
  enum class Kind
  {
    ACCEPTED,  ///< the goal runs (or waits for its start time); message: what it does
    REJECTED,  ///< the driver refused to start it, or shuts down (INVALID_GOAL); message: the reason
    ENDED,     ///< it ended with outcome and error
  };
  uint64_t goal = 0;
  Kind kind = Kind::ENDED;
  GoalOutcome outcome = GoalOutcome::ABORTED;
  GoalError error = GoalError::NONE;
  std::string message;
  /// ACCEPTED for a goal whose trajectory started at once: its number of points (0 otherwise).
  std::size_t point_count = 0;
};

/// What the caller does after a call: the events in their order (under its lock, so that no later event overtakes
/// them), then the cancels on the robot (outside it: a driver call).
struct ExecutionEffects
{
  std::vector<GoalEvent> events;
  /// Goals whose trajectories are to be canceled on the robot (the driver's cancelTrajectoryOf()), in order.
  std::vector<uint64_t> cancel_on_robot;
  /// The caller's thread has something to settle (settle()) sooner than its own schedule says.
  bool wake = false;
};

/// How many goals the execution accepted and ended, by outcome.
struct GoalCounts
{
  uint64_t accepted = 0;
  uint64_t succeeded = 0;
  uint64_t canceled = 0;
  uint64_t aborted = 0;
};

/// A goal whose trajectory is to be started on the robot now (the caller then reports with startSent()).
struct TrajectoryStartRequest
{
  uint64_t goal = 0;
  std::vector<TrajectoryPoint> points;
};

/// Where a robot program starts a trajectory: its target joint positions (the actual ones when the state lacks them).
Vector6d trajectoryStartOf(const rtde::RobotState& state);

/// The robot state variables a goal is followed by, those @p state lacks, comma-separated ("" when none is missing):
/// a recipe without one (an older controller) cannot run a goal.
std::string missingGoalVariables(const rtde::RobotState& state);

/**
 * @brief Why a goal whose trajectory passed its own checks cannot start from @p state: "" when it can. A first point
 *        at time 0 means "start where the arm stands", which holds only while the arm is at rest.
 */
std::string goalStartRefusal(const std::vector<TrajectoryPoint>& points, const rtde::RobotState& state);

/**
 * @brief The rules a trajectory goal lives by, from its acceptance to its end.
 *
 * One goal is active at a time. A goal starts at once or at its start time (the caller's clock, in s). A goal that
 * starts at once first waits while its trajectory is sent (it is "starting"): the robot may answer before that
 * returns. A newer goal replaces the active one: one that waits for its start time, or one whose start has not been
 * sent, ends at once (CANCELED, "replaced by a newer goal"; a started one is canceled on the robot); a running one is
 * superseded while the newer one's trajectory is sent (the robot stops it for the newer one, so its robot state is
 * judged no more), and ends when the newer one has started; if the newer one is refused, it is judged again.
 *
 * While a goal runs, a TrajectoryMonitor follows the robot's states from the first state at rest (a replaced
 * trajectory is first stopped by the robot), and the plan's time waits until the robot's target leaves the plan's
 * start. It ends SUCCEEDED within the goal tolerances once the robot ended it (or earlier where the monitor says so);
 * ABORTED with PATH_TOLERANCE_VIOLATED or GOAL_TOLERANCE_VIOLATED (the trajectory canceled on the robot unless the
 * robot had ended it), with INVALID_GOAL when the robot program reported FAILURE, with PATH_TOLERANCE_VIOLATED and
 * the driver's reason when the robot could not finish it (disconnect, safety stop, a CANCEL it did not answer in
 * time), and with PATH_TOLERANCE_VIOLATED when another request to the driver or a topic's trajectory ended it, or
 * when the robot neither starts nor reports on it in time (TrajectoryStartWatch; canceled on the robot). A goal the
 * robot ends while its state is not read cannot be checked against its goal tolerances: ABORTED with
 * GOAL_TOLERANCE_VIOLATED. A client's cancel ends it CANCELED with the robot's answer.
 *
 * Not thread-safe: the caller serializes its calls (the action server holds its lock) and does what each call's
 * effects say.
 */
class TrajectoryExecution
{
public:
  struct Settings
  {
    /// The arm's joints in the driver's order (for the monitor's reasons).
    std::vector<std::string> joint_names;
    /// The most points a goal may have (a replaced trajectory's unread points delay the next one's start).
    std::size_t max_points = 10000;
    /// Robot time (s, while the program plays) a started goal may wait beyond the plan's departure without the robot
    /// moving or reporting (TrajectoryStartWatch).
    double start_timeout = DEFAULT_TRAJECTORY_START_TIMEOUT;
    /// The robot's control period, s.
    double step_time = 0.002;
  };

  explicit TrajectoryExecution(Settings settings);

  /**
   * @brief A goal that passed its checks, to start at @p start_at (the caller's clock, s) or, without it, at once;
   *        rejected after shutdown().
   * @param id the goal's id (nonzero, unique; the driver passes it back with the robot's result).
   * @param start_now set for a goal to start at once: the caller sends its start (outside its lock) and reports with
   *        startSent(). A delayed goal is accepted in the effects and started by settle().
   */
  ExecutionEffects accept(uint64_t id, std::vector<TrajectoryPoint> points, TrajectoryTolerances tolerances,
                          std::optional<double> start_at, std::optional<TrajectoryStartRequest>& start_now);

  /**
   * @brief The caller's thread at @p now (its clock, s): ends the active goal where its robot result, its monitor or
   *        its start watch say so; a delayed goal whose time came is to be started: set in @p start_now (the caller
   *        sends it outside its lock and reports with startSent()).
   */
  ExecutionEffects settle(double now, std::optional<TrajectoryStartRequest>& start_now);

  /// The start accept() or settle() asked for was sent (@p started ok) or refused. A goal started at once is
  /// accepted or rejected now; a delayed one that ended meanwhile has what started canceled on the robot.
  ExecutionEffects startSent(uint64_t id, const Status& started);

  /// The client of goal @p id asked to cancel it: the active goal, or one whose start is being sent (canceled on the
  /// robot once it is sent); ignored for any other.
  ExecutionEffects cancel(uint64_t id);
  /// Goal @p id's trajectory ended on the robot (the driver's results, in order; @p reason empty for the robot's
  /// own result, the driver's reason when it ended the trajectory itself).
  ExecutionEffects onTrajectoryResult(uint64_t id, TrajectoryResult result, const std::string& reason);
  /// A trajectory from elsewhere (a topic) replaced the active goal's on the robot.
  ExecutionEffects onOtherTrajectoryStarted();
  /// Every usable robot state.
  ExecutionEffects onRobotState(const rtde::RobotState& state);
  /// The robot state stream came up or went down.
  ExecutionEffects onRobotStateStream(bool streaming);
  /// The driver shuts down: the active goal is aborted; a start still being sent is aborted once it is sent.
  ExecutionEffects shutdown();

  /// The active goal's id, 0 for none.
  uint64_t activeGoal() const;
  /// Where the active goal stands, for the caller's own wake-ups (ActionWakeSchedule).
  ActionGoalPhase phase() const;
  /// How long (s) the active goal still waits for its start time at @p now; 0 unless it waits.
  double secondsUntilStart(double now) const;
  const GoalCounts& counts() const
  {
    return counts_;
  }
  /// The running goal's monitor when a robot state came since the last call (for feedback); null otherwise.
  const TrajectoryMonitor* takeFreshMonitor();

private:
  struct RobotResult
  {
    TrajectoryResult result;
    std::string reason;
  };
  struct Goal
  {
    uint64_t id = 0;
    std::vector<TrajectoryPoint> points;
    TrajectoryTolerances tolerances;
    /// Not started yet: it waits for this time.
    std::optional<double> start_at;
    /// Its START went to the robot.
    bool started = false;
    /// Its delayed start is being sent.
    bool starting = false;
    /// A newer goal's start is being sent: the robot cancels this one's trajectory for it.
    bool superseded = false;
    bool cancel_requested = false;
    /// From the first robot state at rest after the start.
    std::optional<TrajectoryMonitor> monitor;
    /// The robot's target has left the plan's start: the plan's time runs from here.
    bool robot_moving = false;
    /// Until then: how long the robot has kept the arm still (or not at rest) without a word.
    std::optional<TrajectoryStartWatch> start_watch;
    /// The newest state while there is no monitor yet: a robot that ends the trajectory first is judged on it.
    std::optional<rtde::RobotState> latest_state;
    std::optional<RobotResult> robot_result;
    /// A state came since the last feedback.
    bool fresh_state = false;
  };

  /// startSent() for a delayed goal.
  ExecutionEffects delayedStartSent(uint64_t id, const Status& started);
  /// Ends the active goal.
  void endActive(ExecutionEffects& effects, GoalOutcome outcome, GoalError error, const std::string& message);
  /// The active goal's end by its robot result, start watch or monitor, if any.
  void settleRunningGoal(ExecutionEffects& effects);
  /// Judges the robot's end of the running goal; false when that ended the goal.
  bool settleRobotResult(ExecutionEffects& effects, const RobotResult& ended);
  void startMonitor(Goal& goal, const rtde::RobotState& state) const;
  void followState(Goal& goal, const rtde::RobotState& state, ExecutionEffects& effects);
  void watchStart(Goal& goal, const rtde::RobotState& state, TrajectoryStartStage stage, double planned_departure,
                  ExecutionEffects& effects);

  const Settings settings_;
  bool shut_down_ = false;
  GoalCounts counts_;
  bool robot_state_streaming_ = false;
  std::optional<Goal> active_;
  /// A goal to start at once whose start is being sent (its result may come before it becomes the active one).
  std::optional<Goal> starting_;
};

}  // namespace core
}  // namespace ur_reverse_interface
