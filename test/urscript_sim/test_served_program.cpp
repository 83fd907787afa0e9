// The served robot program (urscript/external_control.urscript as the script sender fills it), run by the simulated
// controller against the PC side's servers on loopback, without ROS: what the arm does for every mode.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <thread>

#include "served_program_cell.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/urscript_sim/checker.h"

namespace ur_reverse_interface
{
namespace urscript_sim
{
namespace
{
using namespace testing_helpers;

/// Streams @p command(t) at @p rate for @p seconds, as a ROS publisher would.
void stream(core::Driver& driver, ControlMode mode, const std::function<Vector6d(double)>& command, double seconds,
            double rate = 500.0)
{
  const auto start = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / rate);
  for (int i = 0; i * (1.0 / rate) < seconds; ++i)
  {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * i));
    const core::Status status = driver.setRealtimeCommand(mode, command(i / rate));
    ASSERT_TRUE(status.ok()) << status.reason();
  }
}

/// Waits for the deadman's IDLE and for every joint to stand.
bool waitForIdleAndRest(ServedProgramCell& cell)
{
  return cell.waitForMode(ControlMode::IDLE) && eventually([&] {
           const auto v = cell.controller().armState().velocities;
           return std::all_of(v.begin(), v.end(), [](double x) { return std::fabs(x) < 1e-6; });
         });
}

/**
 * Streams the speed @p command for @p seconds, waits for the deadman's IDLE and for the arm to stand, and returns the
 * wall time from the first command to the arm at rest, plus a step (0 when it did not come to rest). The arm moved for
 * no longer than that: the controller's clock never runs ahead of the PC's.
 */
double streamUntilTheArmRests(ServedProgramCell& cell, ControlMode mode, const Vector6d& command, double seconds)
{
  const auto started = std::chrono::steady_clock::now();
  stream(
      cell.driver(), mode, [&](double) { return command; }, seconds);
  if (!waitForIdleAndRest(cell))
  {
    return 0.0;
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() +
         cell.controller().stepTime();
}

TEST(ServedProgram, TheCheckerAcceptsItForESeriesAndCb3Settings)
{
  std::string program_template;
  ASSERT_TRUE(core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, program_template).ok());
  // Each generation with an unknown PolyScope and with releases from the oldest the driver serves to the newest the
  // catalogue knows: the program names other built-ins for each (see robotProgramPlaceholders()), and a controller
  // refuses a program that names one its release lacks. A program filled for an unknown version must load on the
  // oldest release of its generation.
  struct Case
  {
    int step_ms;
    std::string configured;
    std::string controller;
  };
  for (const Case& c : std::vector<Case>{ { 2, "", "5.9.4" },
                                          { 2, "5.9.4", "5.9.4" },
                                          { 2, "5.10.0", "5.10.0" },
                                          { 2, "5.23.0", "5.23.0" },
                                          { 2, "5.25.1", "5.25.1" },
                                          { 8, "", "3.14.3" },
                                          { 8, "3.14.3", "3.14.3" },
                                          { 8, "3.15.7", "3.15.7" } })
  {
    core::RobotProgramSettings settings;
    settings.pc_address = "192.168.56.1";
    settings.step_time = std::chrono::milliseconds(c.step_ms);
    settings.robot_software_version = c.configured;
    std::string program;
    ASSERT_TRUE(core::fillRobotProgram(program_template, settings, program).ok());
    CheckOptions options;
    PolyScopeVersion version;
    ASSERT_TRUE(PolyScopeVersion::parse(c.controller, version));
    options.version = version;
    std::vector<Diagnostic> diagnostics;
    EXPECT_TRUE(loadProgram(program, "served", diagnostics, options))
        << c.step_ms << " ms, PolyScope '" << c.configured << "' on a " << c.controller
        << " controller: " << (diagnostics.empty() ? "" : diagnostics.front().toString());
  }
}

TEST(ServedProgram, ItChecksTheInverseKinematicsOnlyWhereTheControllerCan)
{
  std::string program_template;
  ASSERT_TRUE(core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, program_template).ok());
  core::RobotProgramSettings settings;
  settings.pc_address = "192.168.56.1";
  settings.robot_software_version = "5.10.0";
  std::string program;
  ASSERT_TRUE(core::fillRobotProgram(program_template, settings, program).ok());
  EXPECT_NE(program.find("get_inverse_kin_has_solution("), std::string::npos);
  // The same program on a 5.9.4 controller, which lacks it: refused as a whole.
  CheckOptions options;
  options.version = PolyScopeVersion{ 5, 9, 4 };
  std::vector<Diagnostic> diagnostics;
  EXPECT_FALSE(loadProgram(program, "served", diagnostics, options));
  ASSERT_FALSE(diagnostics.empty());
  EXPECT_NE(diagnostics.front().reason.find("get_inverse_kin_has_solution is not on PolyScope 5.9.4"),
            std::string::npos)
      << diagnostics.front().toString();
  settings.robot_software_version = "5.9.4";
  ASSERT_TRUE(core::fillRobotProgram(program_template, settings, program).ok());
  EXPECT_EQ(program.find("get_inverse_kin_has_solution("), std::string::npos) << "the stand-in instead";
}

class ServedProgramTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    ASSERT_NO_FATAL_FAILURE(cell.startRobotProgram());
    ASSERT_TRUE(cell.waitForMode(ControlMode::IDLE)) << cell.messages();
  }
  ServedProgramCell cell;
};

TEST_F(ServedProgramTest, IdleKeepalivesKeepTheProgramRunningWithoutMotion)
{
  const JointVector before = cell.controller().armState().positions;
  const uint64_t steps = cell.controller().stepCount();
  ASSERT_TRUE(eventually([&] { return cell.controller().stepCount() > steps + 250; }));
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
  EXPECT_EQ(cell.controller().armState().positions, before);
  EXPECT_TRUE(cell.hasMessage("ExternalControl: robot control period [s] = 0.002"));
}

TEST_F(ServedProgramTest, ServojTracksAStreamedSine)
{
  const Vector6d start = toVector(cell.controller().armState().positions);
  cell.recordArm(true);
  stream(
      cell.driver(), ControlMode::SERVOJ,
      [&](double t) {
        Vector6d q = start;
        q[0] += 0.05 * std::sin(2.0 * M_PI * 0.5 * t);
        q[5] -= 0.025 * std::sin(2.0 * M_PI * 0.5 * t);
        return q;
      },
      1.0);
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
  EXPECT_TRUE(cell.waitForMode(ControlMode::IDLE)) << "the deadman falls back to IDLE";
  cell.recordArm(false);

  // Judged in robot time, step by step, so that no stall of the PC or of the controller's thread changes the verdict.
  // The last SERVOJ target the program reads in a control step is the one it servoes towards (a frame read earlier in
  // the same step, one that was waiting at the robot, is superseded before the servo thread sees it). A target within
  // one period at the joint speed limit of where the arm was told to be is one servoj away: the arm's target stands
  // on it (all six joints) by the end of the step after the read, and the arm trails it through servoj's lag. One
  // further away (the PC stalled: 40 ms at 0.16 rad/s) is caught up with, never faster than that limit.
  std::map<uint64_t, JointVector> arm_at;
  std::map<uint64_t, JointVector> target_at;
  for (const auto& record : cell.armRecord())
  {
    arm_at[record.step] = record.positions;
    target_at[record.step] = record.target_positions;
  }
  const auto largest_change = [](const JointVector& a, const JointVector& b) {
    double largest = 0.0;
    for (std::size_t j = 0; j < 6; ++j)
    {
      largest = std::max(largest, std::fabs(a[j] - b[j]));
    }
    return largest;
  };
  const auto stands_on = [&](uint64_t step, const JointVector& target) {
    const auto it = target_at.find(step);
    return it != target_at.end() && largest_change(it->second, target) < 1e-9;
  };
  constexpr double MAX_JOINT_STEP = 3.14159 * 0.002;  // the program's default max_joint_speed times one step
  for (const auto* record : { &arm_at, &target_at })
  {
    for (auto it = std::next(record->begin()); it != record->end(); ++it)
    {
      // Per step: a loaded controller may have left out the records of steps it dropped.
      const double steps = static_cast<double>(it->first - std::prev(it)->first);
      EXPECT_LE(largest_change(it->second, std::prev(it)->second) / steps, MAX_JOINT_STEP * (1 + 1e-6))
          << "step " << it->first << ": " << (record == &arm_at ? "the arm" : "its target")
          << " faster than max_joint_speed";
    }
  }
  std::vector<ServedProgramCell::Read> servoj_frames;
  for (const auto& read : cell.reads())
  {
    if (read.socket == "reverse_socket" && read.values.size() == core::REVERSE_FRAME_FIELDS &&
        read.values[core::FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(ControlMode::SERVOJ))
    {
      servoj_frames.push_back(read);
    }
  }
  int servoj_reads = 0;
  int within_a_period = 0;
  double excursion = 0.0;
  JointVector last_target{};
  for (std::size_t i = 0; i < servoj_frames.size(); ++i)
  {
    const auto& read = servoj_frames[i];
    if (i + 1 < servoj_frames.size() && servoj_frames[i + 1].step == read.step)
    {
      continue;  // superseded in its step
    }
    ++servoj_reads;
    for (std::size_t j = 0; j < 6; ++j)
    {
      last_target[j] = core::scaleFromWire(read.values[core::FRAME_FIRST_VALUE_INDEX + j]);
    }
    excursion = std::max(excursion, std::fabs(last_target[0] - start[0]));
    const auto before = target_at.find(read.step - 1);
    if (before != target_at.end() && largest_change(last_target, before->second) <= MAX_JOINT_STEP * 0.99)
    {
      ++within_a_period;
      EXPECT_TRUE(stands_on(read.step, last_target) || stands_on(read.step + 1, last_target))
          << "step " << read.step << ": a target within one period of the arm's last target not servoed to";
    }
  }
  EXPECT_GT(servoj_reads, 100) << "a second of stream at 500 Hz: a target in most steps";
  EXPECT_GT(within_a_period, 0);
  const Value ignored = cell.controller().global("ignored_targets");
  ASSERT_EQ(ignored.type(), Value::Type::INT);
  if (ignored.toInt() == 0)
  {
    // The PC repeats its last target until the deadman's IDLE: time enough to catch up with it, at the speed limit
    // from at most five periods' motion away (the jump guard's budget).
    bool reached_last = false;
    for (uint64_t step = servoj_frames.back().step; step <= servoj_frames.back().step + 6; ++step)
    {
      reached_last = reached_last || stands_on(step, last_target);
    }
    EXPECT_TRUE(reached_last) << "the arm's target ended on the stream's last target";
  }
  else
  {
    // Only a stall of the PC of over 200 ms (five periods' budget at 0.16 rad/s) gets here; the pendant says so.
    EXPECT_TRUE(cell.hasMessage("ignoring SERVOJ targets")) << cell.messages();
  }
  EXPECT_GT(excursion, 1e-4) << "the stream moved";
  double arm_excursion = 0.0;
  for (const auto& at_step : arm_at)
  {
    arm_excursion = std::max(arm_excursion, std::fabs(at_step.second[0] - start[0]));
  }
  EXPECT_GT(arm_excursion, 1e-4) << "the arm moved";
  // Frames never queue up at the robot, whatever the timing: at most the driver's limit of frames was ever unread.
  EXPECT_LE(cell.driver().statistics().reverse.max_frames_in_flight_seen, core::DEFAULT_MAX_FRAMES_IN_FLIGHT);
}

TEST_F(ServedProgramTest, SpeedjIntegratesTheStreamedVelocity)
{
  const JointVector start = cell.controller().armState().positions;
  const double seconds = streamUntilTheArmRests(cell, ControlMode::SPEEDJ, Vector6d{ 0.2, 0, 0, 0, 0, -0.1 }, 0.5);
  ASSERT_GT(seconds, 0.0) << "the arm did not come to rest after the stream";
  const JointVector end = cell.controller().armState().positions;
  // 0.5 s at 0.2 rad/s plus up to the command timeout (100 ms) before the deadman's zero velocity: 0.1 to 0.12 rad on
  // an idle machine. Never faster than commanded, so never further than the speed times the time it was streamed and
  // stopped in; at least a fifth of the stream's distance even when a loaded machine makes the controller drop steps.
  EXPECT_GT(end[0] - start[0], 0.2 * 0.5 / 5);
  EXPECT_LE(end[0] - start[0], 0.2 * seconds);
  EXPECT_NEAR((end[5] - start[5]) / (end[0] - start[0]), -0.5, 0.02) << "the joints in the commanded ratio";
  EXPECT_NEAR(end[1], start[1], 1e-9);
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
}

TEST_F(ServedProgramTest, SpeedlMovesTheTcpInTheCommandedBaseFrameDirection)
{
  const PoseVector start = cell.controller().armState().tcp_pose;
  const double seconds = streamUntilTheArmRests(cell, ControlMode::SPEEDL, Vector6d{ 0.03, 0, 0.05, 0, 0, 0 }, 0.5);
  ASSERT_GT(seconds, 0.0) << "the arm did not come to rest after the stream";
  const PoseVector end = cell.controller().armState().tcp_pose;
  // As for SPEEDJ: 0.025 to 0.03 m up on an idle machine, at most the speed times the time, at least a fifth.
  EXPECT_GT(end[2] - start[2], 0.05 * 0.5 / 5);
  EXPECT_LE(end[2] - start[2], 0.05 * seconds);
  EXPECT_NEAR((end[0] - start[0]) / (end[2] - start[2]), 0.6, 0.02) << "x and z in the commanded ratio";
  EXPECT_NEAR(end[1], start[1], 1e-3);
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
}

TEST_F(ServedProgramTest, PoseReachesTheStreamedPose)
{
  const PoseVector start = cell.controller().armState().tcp_pose;
  PoseVector target = start;
  target[0] += 0.03;
  target[1] -= 0.02;
  stream(
      cell.driver(), ControlMode::POSE,
      [&](double t) {
        const double fraction = std::min(1.0, t / 0.5);
        Vector6d pose{};
        for (std::size_t i = 0; i < 6; ++i)
        {
          pose[i] = start[i] + (target[i] - start[i]) * fraction;
        }
        return pose;
      },
      0.8);
  // 0.3 s of the stream hold the target; a loaded machine may need longer, and the deadman holds the last pose.
  ASSERT_TRUE(waitForIdleAndRest(cell));
  const PoseVector end = cell.controller().armState().tcp_pose;
  EXPECT_NEAR(end[0], target[0], 1e-4);
  EXPECT_NEAR(end[1], target[1], 1e-4);
  EXPECT_NEAR(end[2], target[2], 1e-4);
  EXPECT_NEAR(poseDist(end, target), 0.0, 1e-3);
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
}

TEST_F(ServedProgramTest, APausedProgramFindsAtMostAFewFramesWaitingAndGoesOnWithTheCurrentCommand)
{
  ASSERT_TRUE(eventually([&] { return cell.driver().statistics().reverse.robot_reports_reads; }))
      << "the served program reports the frames it read";
  constexpr double BEFORE = 0.05;
  constexpr double AFTER = -0.05;
  std::atomic<double> velocity{ BEFORE };
  std::atomic<bool> streaming{ true };
  std::atomic<int> refused{ 0 };
  /// Commands given with AFTER.
  std::atomic<int> after_given{ 0 };
  // A publisher at 500 Hz that keeps going while the program is paused, as a ROS node would.
  std::thread publisher([&] {
    auto next = std::chrono::steady_clock::now();
    while (streaming)
    {
      next += 2ms;
      std::this_thread::sleep_until(next);
      const double given = velocity.load();
      if (!cell.driver().setRealtimeCommand(ControlMode::SPEEDJ, Vector6d{ given, 0, 0, 0, 0, 0 }).ok())
      {
        ++refused;
      }
      else if (given == AFTER)
      {
        ++after_given;
      }
    }
  });
  const auto stop_publisher = [&] {
    streaming = false;
    publisher.join();
  };
  EXPECT_TRUE(cell.waitForMode(ControlMode::SPEEDJ));
  const uint64_t streaming_from = cell.controller().stepCount();
  EXPECT_TRUE(eventually([&] { return cell.controller().stepCount() > streaming_from + 100; }));

  cell.controller().pause();
  const uint64_t sent_at_pause = cell.driver().statistics().reverse.frames_sent;
  EXPECT_TRUE(eventually([&] { return cell.driver().statistics().reverse.robot_behind; }));
  // The pause itself (the stimulus, not a wait for something): 250 periods of the stream.
  std::this_thread::sleep_for(500ms);
  const core::ReverseInterfaceStatistics paused = cell.driver().statistics().reverse;
  EXPECT_LE(paused.frames_sent - sent_at_pause, core::DEFAULT_MAX_FRAMES_IN_FLIGHT)
      << "frames sent to a paused program";
  EXPECT_LE(paused.frames_in_flight, core::DEFAULT_MAX_FRAMES_IN_FLIGHT);
  EXPECT_GT(paused.held_back_frames, 10u) << "about 250 on an idle machine";
  EXPECT_GT(paused.ms_since_robot_read, 400);

  velocity = AFTER;
  // The current command is AFTER before the resume: a publish that read BEFORE just before the switch is not what the
  // frames that waited through the pause are about.
  EXPECT_TRUE(eventually([&] { return after_given > 0; }));
  const uint64_t resumed_at = cell.controller().stepCount();
  cell.controller().resume();
  EXPECT_TRUE(eventually([&] { return cell.controller().armState().velocities[0] < -0.04; }))
      << "the arm follows the command given during the pause";
  stop_publisher();
  EXPECT_FALSE(cell.driver().statistics().reverse.robot_behind);
  EXPECT_EQ(refused, 0);

  // What the program read after the resume: the frames that waited (the old velocity), then the current command.
  int old_frames = 0;
  bool current_seen = false;
  uint64_t first_read_step = 0;
  uint64_t current_step = 0;
  for (const auto& read : cell.reads())
  {
    if (read.socket != "reverse_socket" || read.step < resumed_at || read.values.size() < 2)
    {
      continue;
    }
    first_read_step = first_read_step == 0 ? read.step : first_read_step;
    if (read.values[1] == static_cast<int32_t>(std::lround(AFTER * core::MULT_JOINTSTATE)))
    {
      current_seen = true;
      current_step = read.step;
      break;
    }
    ++old_frames;
  }
  ASSERT_TRUE(current_seen);
  EXPECT_LE(old_frames, static_cast<int>(core::DEFAULT_MAX_FRAMES_IN_FLIGHT)) << "frames from before the pause";
  // The waiting frames are read in the first step after the resume; the current command follows once the PC has the
  // report: within ten steps (the shipped 20 ms read timeout) on an idle machine, here within the 200 ms this cell's
  // program waits, with room for a loaded machine; a PC that waited for a keepalive or a stall timer would not be.
  EXPECT_LE(current_step - first_read_step, 75u) << "steps on the command from before the pause";
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
  EXPECT_FALSE(cell.hasMessage("no command from the PC in time")) << cell.messages();
}

/// Sends @p points, waits for one result, and returns it with the time on the robot from the step it read START in
/// to the step it sent the result in (both counted by the controller, so a late PC or a loaded machine adds nothing).
struct TrajectoryRun
{
  TrajectoryResult result = TrajectoryResult::FAILURE;
  double seconds = 0.0;
};

TrajectoryRun runTrajectory(ServedProgramCell& cell, const std::vector<TrajectoryPoint>& points)
{
  TrajectoryRun run;
  const std::size_t results_before = cell.results().size();
  const std::size_t sent_before = cell.trajectoryResultsSent().size();
  const std::size_t reads_before = cell.reads().size();
  EXPECT_TRUE(cell.driver().executeTrajectory(points).ok());
  // The result reaches the PC and the controller's record of its send, each on a thread of its own.
  EXPECT_TRUE(eventually(
      [&] { return cell.results().size() > results_before && cell.trajectoryResultsSent().size() > sent_before; }, 20s))
      << cell.messages();
  if (cell.results().size() <= results_before || cell.trajectoryResultsSent().size() <= sent_before)
  {
    return run;
  }
  run.result = cell.results()[results_before];
  const auto reads = cell.reads();
  uint64_t start_step = 0;
  for (std::size_t i = reads_before; i < reads.size() && start_step == 0; ++i)
  {
    const auto& values = reads[i].values;
    if (reads[i].socket == "reverse_socket" && values.size() == core::REVERSE_FRAME_FIELDS &&
        values[core::FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(ControlMode::FORWARD) &&
        values[core::FRAME_ACTION_INDEX] == static_cast<int32_t>(core::TrajectoryControlMessage::START))
    {
      start_step = reads[i].step;
    }
  }
  EXPECT_GT(start_step, 0u) << "the robot read no START";
  const uint64_t result_step = cell.trajectoryResultsSent()[sent_before].step;
  run.seconds = static_cast<double>(result_step - start_step) * cell.controller().stepTime();
  return run;
}

TEST_F(ServedProgramTest, JointTrajectoryEndsWithSuccessAtTheSumOfItsDurations)
{
  const JointVector q0 = cell.controller().armState().positions;
  Vector6d a = toVector(q0);
  a[0] += 0.3;
  Vector6d b = a;
  b[1] -= 0.2;
  const TrajectoryRun run = runTrajectory(cell, { TrajectoryPoint::joint(a, 0.5), TrajectoryPoint::joint(b, 0.4) });
  EXPECT_EQ(run.result, TrajectoryResult::SUCCESS) << cell.messages();
  EXPECT_NEAR(run.seconds, 0.9, 0.02);
  EXPECT_NEAR(cell.controller().armState().positions[0], b[0], 1e-6);
  EXPECT_NEAR(cell.controller().armState().positions[1], b[1], 1e-6);
}

TEST_F(ServedProgramTest, CartesianTrajectoryEndsWithSuccessAtTheTargetPose)
{
  const PoseVector start = cell.controller().armState().tcp_pose;
  Vector6d target{};
  for (std::size_t i = 0; i < 6; ++i)
  {
    target[i] = start[i];
  }
  target[2] += 0.05;
  const TrajectoryRun run = runTrajectory(cell, { TrajectoryPoint::cartesian(target, 0.6) });
  EXPECT_EQ(run.result, TrajectoryResult::SUCCESS) << cell.messages();
  EXPECT_NEAR(run.seconds, 0.6, 0.02);
  EXPECT_NEAR(cell.controller().armState().tcp_pose[2], target[2], 1e-5);
}

TEST_F(ServedProgramTest, CubicAndQuinticTrajectoriesEndWithSuccessAtTheSumOfTheirDurations)
{
  for (bool quintic : { false, true })
  {
    SCOPED_TRACE(quintic ? "quintic" : "cubic");
    const Vector6d q0 = toVector(cell.controller().armState().positions);
    std::vector<TrajectoryPoint> points;
    double total = 0.0;
    for (int i = 1; i <= 5; ++i)
    {
      Vector6d q = q0;
      q[0] += 0.05 * i;
      q[2] -= 0.02 * i;
      Vector6d qd{};
      qd[0] = i < 5 ? 0.25 : 0.0;
      qd[2] = i < 5 ? -0.1 : 0.0;
      const double duration = 0.2;
      total += duration;
      points.push_back(quintic ? TrajectoryPoint::quinticSpline(q, qd, Vector6d{}, duration)
                               : TrajectoryPoint::cubicSpline(q, qd, duration));
    }
    const TrajectoryRun run = runTrajectory(cell, points);
    EXPECT_EQ(run.result, TrajectoryResult::SUCCESS) << cell.messages();
    EXPECT_NEAR(run.seconds, total, 0.02);
    EXPECT_NEAR(cell.controller().armState().positions[0], points.back().positions[0], END_POSITION_TOLERANCE);
    EXPECT_NEAR(cell.controller().armState().positions[2], points.back().positions[2], END_POSITION_TOLERANCE);
  }
}

TEST_F(ServedProgramTest, CancelStopsTheTrajectoryAndReportsCanceled)
{
  const std::size_t before = cell.results().size();
  Vector6d far = toVector(cell.controller().armState().positions);
  far[0] += 1.0;
  ASSERT_TRUE(cell.driver().executeTrajectory({ TrajectoryPoint::joint(far, 3.0) }).ok());
  ASSERT_TRUE(eventually([&] { return std::fabs(cell.controller().armState().velocities[0]) > 0.05; }));
  ASSERT_TRUE(cell.driver().cancelTrajectory().ok());
  ASSERT_TRUE(eventually([&] { return cell.results().size() > before; })) << cell.messages();
  EXPECT_EQ(cell.results()[before], TrajectoryResult::CANCELED);
  ASSERT_TRUE(eventually([&] { return std::fabs(cell.controller().armState().velocities[0]) < 1e-6; }));
  EXPECT_LT(cell.controller().armState().positions[0], far[0] - 0.5) << "stopped well before the target";
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
}

TEST_F(ServedProgramTest, FreedriveStartsAndStops)
{
  ASSERT_TRUE(cell.driver().setFreedrive(true).ok());
  ASSERT_TRUE(eventually([&] { return cell.controller().armState().freedrive; })) << cell.messages();
  JointVector pushed = cell.controller().armState().positions;
  pushed[3] += 0.1;
  EXPECT_TRUE(cell.controller().pushInFreedrive(pushed));
  ASSERT_TRUE(cell.driver().setFreedrive(false).ok());
  ASSERT_TRUE(eventually([&] { return !cell.controller().armState().freedrive; })) << cell.messages();
  EXPECT_NEAR(cell.controller().armState().positions[3], pushed[3], 1e-12);
}

TEST_F(ServedProgramTest, StoppedEndsTheProgramCleanly)
{
  ASSERT_TRUE(cell.driver().stopProgram().ok());
  ASSERT_TRUE(cell.controller().waitForEnd(5s));
  EXPECT_EQ(cell.controller().status().state, ProgramState::FINISHED) << cell.controller().status().toString();
  EXPECT_TRUE(cell.hasMessage("STOPPED received")) << cell.messages();
  EXPECT_TRUE(
      eventually([&] { return !cell.driver().robotConnected() && !cell.driver().statistics().trajectory_connected; }));
}

// The two below break the PC side's own rules (the driver never announces a point it did not send, and never falls
// silent while it runs), so they write to bare servers stepped by hand.
TEST(ServedProgramStepped, AnAnnouncedPointThatNeverComesIsAFailure)
{
  SteppedCell cell;
  ASSERT_NO_FATAL_FAILURE(cell.start());
  Vector6d a = toVector(cell.controller().armState().positions);
  a[0] += 0.05;
  ASSERT_TRUE(cell.trajectory().writeTrajectoryPoints({ TrajectoryPoint::joint(a, 0.2) }));
  ASSERT_TRUE(cell.reverse().writeTrajectoryControlMessage(core::TrajectoryControlMessage::START, 2, 1000ms))
      << "two announced, one sent";
  cell.keepAliveInForward();
  ASSERT_TRUE(cell.stepUntilResults(1, 5000)) << cell.messages();
  EXPECT_EQ(cell.results()[0], TrajectoryResult::FAILURE);
  EXPECT_TRUE(cell.hasMessage("trajectory point did not arrive")) << cell.messages();
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.messages();
}

TEST(ServedProgramStepped, ASilentPcMakesTheProgramHaltAndPlayReconnects)
{
  SteppedCell cell;
  ASSERT_NO_FATAL_FAILURE(cell.start());
  const Vector6d velocity{ 0, 0.1, 0, 0, 0, 0 };
  ASSERT_TRUE(cell.reverse().write(&velocity, ControlMode::SPEEDJ, 20ms));
  cell.step();
  // Nothing more from the PC: the program's read times out after 20 ms (ten steps) and the program halts.
  cell.stepUntil([] { return false; }, 100);
  EXPECT_EQ(cell.controller().status().state, ProgramState::HALTED) << cell.controller().status().toString();
  EXPECT_TRUE(cell.hasMessage("no command from the PC in time")) << cell.messages();
  ASSERT_TRUE(eventually([&] { return !cell.reverse().isRobotConnected(); }));

  // Play on the pendant: the program fetches itself again and is served.
  ASSERT_NO_FATAL_FAILURE(cell.start());
  cell.keepalive([&] { ASSERT_TRUE(cell.reverse().write(&velocity, ControlMode::SPEEDJ, 20ms)); });
  EXPECT_TRUE(cell.stepUntil([&] { return std::fabs(cell.controller().armState().velocities[1]) > 0.05; }, 100))
      << "served again after the restart: " << cell.messages();
}

TEST(ServedProgramStepped, ServojExtrapolationDoesNotFeedBackOnItself)
{
  // A publisher that stalls for 10 steps (the driver repeats the last target), then resumes 10 steps further on,
  // while frames reach the robot only every third step (the driver's schedule lets a frame come up to two periods
  // after an early one): the program has no new target in two of three steps. Extrapolating those from the measured
  // joint speed, which right after the resume is ten times the stream's, feeds each correction into the next
  // extrapolation and grows until a protective stop.
  SteppedCell cell;
  ASSERT_NO_FATAL_FAILURE(cell.start());
  const JointVector start = cell.controller().armState().positions;
  const double speed = 0.2;  // rad/s of the stream on joint 0
  const double step_time = cell.controller().stepTime();
  auto target = [&](int n) {
    Vector6d q = toVector(start);
    q[0] += speed * step_time * n;
    return q;
  };
  double fastest = 0.0;
  for (int n = 0; n < 300 && cell.controller().status().state == ProgramState::RUNNING; ++n)
  {
    const bool stalled = n >= 50 && n < 60;
    const bool beating = n >= 60 && n % 3 != 0;
    if (!beating)
    {
      const Vector6d q = target(stalled ? 50 : n);
      ASSERT_TRUE(cell.reverse().write(&q, ControlMode::SERVOJ, 20ms));
    }
    cell.step();
    fastest = std::max(fastest, std::fabs(cell.controller().armState().velocities[0]));
  }
  EXPECT_EQ(cell.controller().status().state, ProgramState::RUNNING) << cell.controller().status().toString();
  // The resume itself moves ten steps' worth in one step (10 x 0.2 rad/s); nothing may build on it.
  EXPECT_LE(fastest, 10.0 * speed + 1e-6);
}

TEST(ServedProgramCb3, RunsAtTheCb3StepTime)
{
  ServedProgramCell cell(8);
  ASSERT_NO_FATAL_FAILURE(cell.startRobotProgram());
  ASSERT_TRUE(cell.waitForMode(ControlMode::IDLE));
  EXPECT_TRUE(cell.hasMessage("ExternalControl: robot control period [s] = 0.008")) << cell.messages();
  Vector6d a = toVector(cell.controller().armState().positions);
  a[0] += 0.2;
  const TrajectoryRun run = runTrajectory(cell, { TrajectoryPoint::joint(a, 0.4) });
  EXPECT_EQ(run.result, TrajectoryResult::SUCCESS) << cell.messages();
  EXPECT_NEAR(run.seconds, 0.4, 0.05);
}

}  // namespace
}  // namespace urscript_sim
}  // namespace ur_reverse_interface
