#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/execution/trajectory_monitor.h"

namespace uri = ur_reverse_interface::core;

namespace
{
constexpr double STEP = 0.002;

uri::Vector6d all(double value)
{
  uri::Vector6d values;
  values.fill(value);
  return values;
}

uri::Vector6d with(std::size_t joint, double value, uri::Vector6d values = {})
{
  values[joint] = value;
  return values;
}

const std::vector<std::string> NAMES{ "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                      "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint" };

/// One quintic segment from rest at 0 to rest at @p target in @p duration s.
std::vector<uri::TrajectoryPoint> restToRest(const uri::Vector6d& target, double duration)
{
  return { uri::TrajectoryPoint::quinticSpline(target, {}, {}, duration) };
}

/// Feeds the monitor states every STEP of robot time for @p robot_seconds, the arm at @p arm(planned time) and the
/// robot at @p scaling; returns the first verdict other than RUNNING (or RUNNING).
template <typename Arm>
uri::TrajectoryVerdict run(uri::TrajectoryMonitor& monitor, double& robot_time, double robot_seconds, double scaling,
                           Arm arm)
{
  const double end = robot_time + robot_seconds;
  for (; robot_time < end - 1e-9; robot_time += STEP)
  {
    const uri::JointSample at = arm(monitor);
    const uri::TrajectoryVerdict verdict = monitor.onRobotState(at.positions, at.velocities, robot_time, scaling);
    if (verdict != uri::TrajectoryVerdict::RUNNING)
    {
      return verdict;
    }
  }
  return uri::TrajectoryVerdict::RUNNING;
}

/// An arm exactly on the plan at the monitor's trajectory time one step ahead of the state (as a robot running at
/// the monitor's scaling would be).
/// Tolerances with 0.01 rad on every joint's goal position, met within @p goal_time s after the planned end.
uri::TrajectoryTolerances goalPositionTolerance(double goal_time = 0.0)
{
  uri::TrajectoryTolerances tolerances;
  tolerances.goal.position = all(0.01);
  tolerances.goal_time = goal_time;
  return tolerances;
}

uri::JointSample onPlan(const uri::TrajectoryMonitor& monitor, double scaling)
{
  return monitor.plannedAt(monitor.hasState() ? monitor.trajectoryTime() + STEP * scaling : 0.0);
}

/// An arm standing still with every joint at @p positions, whatever the plan says.
auto standingAt(const uri::Vector6d& positions)
{
  return [positions](const uri::TrajectoryMonitor&) {
    uri::JointSample sample;
    sample.positions = positions;
    return sample;
  };
}
}  // namespace

TEST(TrajectoryMonitor, QuinticRestToRestIsTheMinimumJerkProfile)
{
  const uri::TrajectoryMonitor monitor(restToRest(all(1.0), 2.0), {}, {});
  EXPECT_DOUBLE_EQ(monitor.duration(), 2.0);
  for (double t : { 0.0, 0.3, 1.0, 1.7, 2.0 })
  {
    const double s = t / 2.0;
    const uri::JointSample sample = monitor.plannedAt(t);
    EXPECT_NEAR(sample.positions[3], 10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5), 1e-12) << t;
    EXPECT_NEAR(sample.velocities[3], (30 * s * s - 60 * s * s * s + 30 * std::pow(s, 4)) / 2.0, 1e-12) << t;
  }
  EXPECT_DOUBLE_EQ(monitor.plannedAt(-1.0).positions[0], 0.0);
  EXPECT_DOUBLE_EQ(monitor.plannedAt(5.0).positions[0], 1.0);
  EXPECT_DOUBLE_EQ(monitor.plannedAt(5.0).velocities[0], 0.0);
}

TEST(TrajectoryMonitor, SplineSegmentsMeetAtTheirPointsAndTheLastEndsAtRest)
{
  const std::vector<uri::TrajectoryPoint> points{
    uri::TrajectoryPoint::cubicSpline(all(0.5), all(0.4), 1.0),
    uri::TrajectoryPoint::cubicSpline(all(1.0), all(0.7), 1.5),  // the last point's velocity: ended at rest
  };
  const uri::TrajectoryMonitor monitor(points, all(0.0), {});
  EXPECT_DOUBLE_EQ(monitor.duration(), 2.5);
  const uri::JointSample before = monitor.plannedAt(1.0 - 1e-9);
  const uri::JointSample after = monitor.plannedAt(1.0 + 1e-9);
  EXPECT_NEAR(before.positions[0], 0.5, 1e-6);
  EXPECT_NEAR(after.positions[0], 0.5, 1e-6);
  EXPECT_NEAR(before.velocities[0], 0.4, 1e-6);
  EXPECT_NEAR(after.velocities[0], 0.4, 1e-6);
  EXPECT_NEAR(monitor.plannedAt(2.5 - 1e-9).positions[0], 1.0, 1e-6);
  EXPECT_NEAR(monitor.plannedAt(2.5 - 1e-9).velocities[0], 0.0, 1e-6);
}

TEST(TrajectoryMonitor, MovejPointsArePlannedAsStraightLines)
{
  const std::vector<uri::TrajectoryPoint> points{ uri::TrajectoryPoint::joint(all(2.0), 2.0),
                                                  uri::TrajectoryPoint::joint(all(1.0), 1.0) };
  const uri::TrajectoryMonitor monitor(points, all(0.0), {});
  EXPECT_NEAR(monitor.plannedAt(0.5).positions[4], 0.5, 1e-12);
  EXPECT_NEAR(monitor.plannedAt(0.5).velocities[4], 1.0, 1e-12);
  EXPECT_NEAR(monitor.plannedAt(2.5).positions[4], 1.5, 1e-12);
  EXPECT_NEAR(monitor.plannedAt(2.5).velocities[4], -1.0, 1e-12);
}

TEST(TrajectoryMonitor, RefusesWhatItCannotPlan)
{
  EXPECT_THROW(uri::TrajectoryMonitor({}, {}, {}), std::invalid_argument);
  EXPECT_THROW(uri::TrajectoryMonitor({ uri::TrajectoryPoint::cartesian(all(0.1), 1.0) }, {}, {}),
               std::invalid_argument);
  EXPECT_THROW(uri::TrajectoryMonitor(restToRest(all(1.0), -1.0), {}, {}), std::invalid_argument);
  EXPECT_THROW(uri::TrajectoryMonitor(restToRest(all(1.0), std::nan("")), {}, {}), std::invalid_argument);
}

TEST(TrajectoryMonitor, TrajectoryTimeAdvancesByTheRobotsTimeTimesItsSpeedScaling)
{
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 4.0), {}, {});
  monitor.onRobotState({}, {}, 100.0, 1.0);
  EXPECT_DOUBLE_EQ(monitor.trajectoryTime(), 0.0);  // the first state starts the clock
  monitor.onRobotState({}, {}, 101.0, 0.5);
  EXPECT_DOUBLE_EQ(monitor.trajectoryTime(), 0.5);
  monitor.onRobotState({}, {}, 101.5, 1.0);
  EXPECT_DOUBLE_EQ(monitor.trajectoryTime(), 1.0);
  // A paused robot (0), a time going back, and values that are not numbers do not move it.
  monitor.onRobotState({}, {}, 102.5, 0.0);
  monitor.onRobotState({}, {}, 102.0, 1.0);
  monitor.onRobotState({}, {}, 102.5, std::nan(""));
  EXPECT_DOUBLE_EQ(monitor.trajectoryTime(), 1.0);
  monitor.onRobotState({}, {}, 103.0, 7.0);  // clamped to 1
  EXPECT_DOUBLE_EQ(monitor.trajectoryTime(), 1.5);
  EXPECT_NEAR(monitor.desired().positions[0], monitor.plannedAt(1.5).positions[0], 1e-15);
}

TEST(TrajectoryMonitor, ARobotSlowedByItsSpeedSliderIsMeasuredAgainstAPlanSlowedAlike)
{
  uri::TrajectoryTolerances tolerances;
  tolerances.path.position = all(0.01);
  const auto points = restToRest(with(1, 1.0), 1.0);

  // The arm moves at half the planned speed (speed slider at 50 %): on its path at 0.5 scaling...
  uri::TrajectoryMonitor scaled(points, {}, tolerances, NAMES);
  double robot_time = 0.0;
  EXPECT_EQ(run(scaled, robot_time, 2.0, 0.5, [](const uri::TrajectoryMonitor& m) { return onPlan(m, 0.5); }),
            uri::TrajectoryVerdict::RUNNING);
  EXPECT_NEAR(scaled.trajectoryTime(), 1.0, STEP);  // 2 s of the robot at 50 %

  // ... and off it by far more than 0.01 rad when its speed scaling were not taken into account.
  uri::TrajectoryMonitor unscaled(points, {}, tolerances, NAMES);
  robot_time = 0.0;
  double arm_time = 0.0;
  EXPECT_EQ(run(unscaled, robot_time, 2.0, 1.0,
                [&](const uri::TrajectoryMonitor& m) {
                  arm_time += STEP * 0.5;
                  return m.plannedAt(arm_time);
                }),
            uri::TrajectoryVerdict::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(unscaled.reason().find("shoulder_lift_joint"), std::string::npos) << unscaled.reason();
}

TEST(TrajectoryMonitor, PathToleranceViolationNamesTheJointAndTheAmount)
{
  uri::TrajectoryTolerances tolerances;
  tolerances.path.position = with(3, 0.1);
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  ASSERT_EQ(run(monitor, robot_time, 0.3, 1.0, [](const uri::TrajectoryMonitor& m) { return onPlan(m, 1.0); }),
            uri::TrajectoryVerdict::RUNNING);
  uri::JointSample off = onPlan(monitor, 1.0);
  off.positions[3] += 0.25;
  EXPECT_EQ(monitor.onRobotState(off.positions, off.velocities, robot_time, 1.0),
            uri::TrajectoryVerdict::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("wrist_1_joint is 0.25 rad from its planned position (tolerance 0.1 rad)"),
            std::string::npos)
      << monitor.reason();
  // The verdict stays, whatever comes.
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::PATH_TOLERANCE_VIOLATED);
  EXPECT_EQ(monitor.verdict(), uri::TrajectoryVerdict::PATH_TOLERANCE_VIOLATED);
}

TEST(TrajectoryMonitor, VelocityPathToleranceIsCheckedToo)
{
  uri::TrajectoryTolerances tolerances;
  tolerances.path.velocity = all(0.05);
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  monitor.onRobotState({}, {}, 0.0, 1.0);
  const uri::JointSample planned = monitor.plannedAt(0.5);
  EXPECT_EQ(monitor.onRobotState(planned.positions, all(0.0), 0.5, 1.0),
            uri::TrajectoryVerdict::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("velocity"), std::string::npos) << monitor.reason();
}

TEST(TrajectoryMonitor, ToleranceZeroIsNotChecked)
{
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, {}, NAMES);
  double robot_time = 0.0;
  EXPECT_EQ(run(monitor, robot_time, 1.0, 1.0, standingAt(all(-3.0))), uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::SUCCEEDED);
}

TEST(TrajectoryMonitor, SucceedsAtThePlannedEndWithinTheGoalTolerances)
{
  uri::TrajectoryTolerances tolerances = goalPositionTolerance();
  tolerances.goal.velocity = all(0.01);
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  // On the plan: RUNNING up to its end, SUCCEEDED from there (as joint_trajectory_controller), before the robot's own
  // end (it still settles at the last point).
  EXPECT_EQ(run(monitor, robot_time, 1.0, 1.0, [](const uri::TrajectoryMonitor& m) { return onPlan(m, 1.0); }),
            uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(run(monitor, robot_time, 0.1, 1.0, [](const uri::TrajectoryMonitor& m) { return onPlan(m, 1.0); }),
            uri::TrajectoryVerdict::SUCCEEDED);
  EXPECT_FALSE(monitor.robotFinished());
  EXPECT_TRUE(monitor.reason().empty());
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::SUCCEEDED) << "the verdict stays";
}

TEST(TrajectoryMonitor, WithoutGoalPositionsForEveryJointOnlyTheRobotsEndIsSuccess)
{
  // An arm at rest where it started passes a velocity-only goal check: the robot's end decides.
  uri::TrajectoryTolerances tolerances;
  tolerances.goal.velocity = all(0.01);
  tolerances.goal.position = with(0, 0.01);
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  const auto not_left = standingAt(with(0, 1.0));  // only the checked joint is at its goal
  EXPECT_EQ(run(monitor, robot_time, 2.0, 1.0, not_left), uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::SUCCEEDED);
}

TEST(TrajectoryMonitor, AFirstPointAtTimeZeroIsWhereThePlanStarts)
{
  // MoveIt's trajectories begin with the current state at time 0: a zero-length segment.
  const uri::Vector6d start{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
  uri::Vector6d end = start;
  end[0] += 0.5;
  const std::vector<uri::TrajectoryPoint> points{ uri::TrajectoryPoint::quinticSpline(start, {}, {}, 0.0),
                                                  uri::TrajectoryPoint::quinticSpline(end, {}, {}, 1.0) };
  uri::TrajectoryTolerances tolerances;
  tolerances.path.position = all(0.01);
  uri::TrajectoryMonitor monitor(points, start, tolerances, NAMES);
  EXPECT_DOUBLE_EQ(monitor.duration(), 1.0);
  EXPECT_EQ(monitor.plannedAt(0.0).positions, start);
  EXPECT_NEAR(monitor.plannedAt(0.5).positions[0], 0.35, 1e-12);
  double robot_time = 0.0;
  EXPECT_EQ(run(monitor, robot_time, 0.9, 0.0, standingAt(start)), uri::TrajectoryVerdict::RUNNING)
      << "a robot that has not started yet (speed scaling 0) is where the plan starts";
  EXPECT_EQ(run(monitor, robot_time, 1.1, 1.0, [](const uri::TrajectoryMonitor& m) { return onPlan(m, 1.0); }),
            uri::TrajectoryVerdict::RUNNING)
      << monitor.reason();
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::SUCCEEDED);
}

TEST(TrajectoryMonitor, MovejSegmentsFollowTheRobotsProfileSoTheirPathIsNotChecked)
{
  uri::TrajectoryTolerances tolerances;
  tolerances.path.position = all(0.001);
  tolerances.path.velocity = all(0.001);
  tolerances.goal.position = all(0.001);
  uri::TrajectoryMonitor monitor({ uri::TrajectoryPoint::joint(all(1.0), 1.0) }, {}, tolerances, NAMES);
  double robot_time = 0.0;
  // The robot accelerates, cruises and brakes: far from the straight line in the middle.
  EXPECT_EQ(run(monitor, robot_time, 1.0, 1.0,
                [](const uri::TrajectoryMonitor& m) {
                  uri::JointSample trapezoid;
                  const double s = std::min(1.0, m.trajectoryTime() + STEP);
                  trapezoid.positions = all(s < 0.5 ? 2 * s * s : 1 - 2 * (1 - s) * (1 - s));
                  return trapezoid;
                }),
            uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(monitor.onRobotState(all(1.0), {}, robot_time, 1.0), uri::TrajectoryVerdict::SUCCEEDED);
}

TEST(TrajectoryMonitor, ARobotThatNeverEndsTheTrajectoryIsGivenUpOnAfterTheBackstop)
{
  const uri::TrajectoryTolerances tolerances = goalPositionTolerance();
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  const auto stuck = standingAt({});
  EXPECT_EQ(run(monitor, robot_time, 1.0 + uri::ROBOT_END_BACKSTOP_SECONDS - 0.01, 1.0, stuck),
            uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(run(monitor, robot_time, 0.1, 1.0, stuck), uri::TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("had not ended the trajectory 5 s"), std::string::npos) << monitor.reason();
}

TEST(TrajectoryMonitor, GoalToleranceViolatedAtOnceWithoutGoalTime)
{
  const uri::TrajectoryTolerances tolerances = goalPositionTolerance();
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  run(monitor, robot_time, 1.2, 1.0, standingAt(all(0.9)));
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("shoulder_pan_joint is 0.1 rad from its goal position (tolerance 0.01 rad)"),
            std::string::npos)
      << monitor.reason();
}

TEST(TrajectoryMonitor, GoalTimeLetsTheJointsSettle)
{
  const uri::TrajectoryTolerances tolerances = goalPositionTolerance(0.5);
  uri::TrajectoryMonitor settles(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  run(settles, robot_time, 1.0, 1.0, standingAt(all(0.95)));
  EXPECT_EQ(settles.onRobotFinished(), uri::TrajectoryVerdict::RUNNING);  // within the goal time: it may settle
  EXPECT_EQ(settles.onRobotState(all(0.995), {}, robot_time, 1.0), uri::TrajectoryVerdict::SUCCEEDED);

  uri::TrajectoryMonitor stays_short(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  robot_time = 0.0;
  run(stays_short, robot_time, 1.0, 1.0, standingAt({}));
  EXPECT_EQ(stays_short.onRobotFinished(), uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(run(stays_short, robot_time, 1.0, 1.0, standingAt(all(0.95))),
            uri::TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED);
  EXPECT_GT(stays_short.trajectoryTime(), 1.5);
  EXPECT_LT(stays_short.trajectoryTime(), 1.5 + 2 * STEP);
}

TEST(TrajectoryMonitor, JointsOutsideTheGoalToleranceByTheGoalTimeViolateIt)
{
  const uri::TrajectoryTolerances tolerances = goalPositionTolerance(0.2);
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, tolerances, NAMES);
  double robot_time = 0.0;
  // Slowed to 50 % and lagging 0.1 rad behind at the end: the planned end plus the goal time is 2.4 s of the robot's
  // time away.
  const auto lagging = [](const uri::TrajectoryMonitor& m) {
    uri::JointSample sample = onPlan(m, 0.5);
    for (double& position : sample.positions)
    {
      position = std::min(position, 0.9);
    }
    return sample;
  };
  EXPECT_EQ(run(monitor, robot_time, 2.3, 0.5, lagging), uri::TrajectoryVerdict::RUNNING);
  EXPECT_EQ(run(monitor, robot_time, 0.2, 0.5, lagging), uri::TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("0.2 s (goal_time_tolerance) after the planned end"), std::string::npos)
      << monitor.reason();
}

TEST(TrajectoryMonitor, WithoutAnyRobotStateTheGoalCannotBeChecked)
{
  uri::TrajectoryMonitor monitor(restToRest(all(1.0), 1.0), {}, {}, NAMES);
  EXPECT_EQ(monitor.onRobotFinished(), uri::TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED);
  EXPECT_NE(monitor.reason().find("no robot state"), std::string::npos);
}

TEST(TrajectoryMonitor, TheDepartureIsWhereThePlanFirstLeavesItsStartByMoreThanAMicroradian)
{
  const uri::Vector6d start = with(2, 0.3);
  // Held at the start for 1.5 s (two segments to the start itself), then away.
  const std::vector<uri::TrajectoryPoint> held{ uri::TrajectoryPoint::quinticSpline(start, {}, {}, 0.0),
                                                uri::TrajectoryPoint::quinticSpline(start, {}, {}, 1.0),
                                                uri::TrajectoryPoint::quinticSpline(start, {}, {}, 0.5),
                                                uri::TrajectoryPoint::quinticSpline(with(2, 0.8), {}, {}, 2.0) };
  const uri::TrajectoryMonitor held_monitor(held, start, {});
  EXPECT_GT(held_monitor.departureTime(), 1.5);
  EXPECT_LT(held_monitor.departureTime(), 1.6) << "0.5 rad in 2 s passes a microradian within 0.1 s";
  // The plan itself says when: a microradian from the start at the departure, within one just before it.
  const auto distance = [&](const uri::TrajectoryMonitor& monitor, double time) {
    return std::abs(monitor.plannedAt(time).positions[2] - start[2]);
  };
  EXPECT_NEAR(distance(held_monitor, held_monitor.departureTime()), uri::MOVED_POSITION_RAD, 1e-9);
  EXPECT_LE(distance(held_monitor, held_monitor.departureTime() - 1e-6), uri::MOVED_POSITION_RAD);

  // A slow start: 1e-4 rad in 60 s passes a microradian only seconds in (a quintic from rest: ~t^3).
  const uri::TrajectoryMonitor slow(restToRest(with(2, 0.3 + 1e-4), 60.0), start, {});
  EXPECT_GT(slow.departureTime(), 5.0);
  EXPECT_LT(slow.departureTime(), 10.0);
  EXPECT_NEAR(distance(slow, slow.departureTime()), uri::MOVED_POSITION_RAD, 1e-9);

  // A point at the start that carries a speed leaves it at once.
  const std::vector<uri::TrajectoryPoint> moving_through{
    uri::TrajectoryPoint::quinticSpline(start, with(2, 0.2), {}, 1.0),
    uri::TrajectoryPoint::quinticSpline(with(2, 0.8), {}, {}, 1.0)
  };
  EXPECT_LT(uri::TrajectoryMonitor(moving_through, start, {}).departureTime(), 0.05);
  // A plan that only holds the start leaves it never: the departure is its end, where the robot reports.
  EXPECT_DOUBLE_EQ(uri::TrajectoryMonitor({ uri::TrajectoryPoint::joint(start, 3.0) }, start, {}).departureTime(), 3.0);
  // Within a microradian is the start (the wire's resolution).
  EXPECT_DOUBLE_EQ(
      uri::TrajectoryMonitor({ uri::TrajectoryPoint::joint(with(2, 0.3 + 5e-7), 3.0) }, start, {}).departureTime(),
      3.0);
}
