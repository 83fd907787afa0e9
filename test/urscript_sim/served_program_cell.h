// Cells on loopback without ROS: the PC side (the core::Driver the nodelet runs, or bare servers for a test that
// steps the controller by hand) and the simulated controller, which fetches the served program from the script
// sender and runs it.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_config.h"
#include "sim_test_helpers.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/streaming/streaming_loop.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"
#include "ur_reverse_interface/core/transport/script_sender.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace ur_reverse_interface
{
namespace urscript_sim
{
namespace testing_helpers
{
using namespace std::chrono_literals;
// What the cell tests name most; `using namespace testing_helpers` brings these along.
using core::ControlMode;
using core::TrajectoryPoint;
using core::TrajectoryResult;
using core::Vector6d;

inline core::LogHandler quietLog()
{
  return [](core::LogLevel level, const std::string& message) {
    if (level >= core::LogLevel::ERROR)
    {
      std::fprintf(stderr, "[pc] %s\n", message.c_str());
    }
  };
}

/// The simulator's joint vector as the PC side's six values.
inline core::Vector6d toVector(const JointVector& q)
{
  core::Vector6d v{};
  for (std::size_t i = 0; i < 6; ++i)
  {
    v[i] = q[i];
  }
  return v;
}

/// Adjusts the settings the script sender fills into the program (tests of a setting).
using SettingsAdjustment = std::function<void(core::RobotProgramSettings&)>;
/// Turns the served program into what the controller runs (tests of the URCap's splitting); identity when empty.
using ProgramTransformation = std::function<std::string(const std::string&)>;

/// What both cells below keep: the simulated controller, and the trajectory results that reached the PC with the
/// control step in which each arrived.
class CellRecords
{
public:
  Controller& controller()
  {
    return *controller_;
  }
  /// The controller's messages (textmsg, popups, runtime errors), one a line.
  std::string messages() const
  {
    std::string all;
    for (const auto& message : controller_->messages())
    {
      all += message + "\n";
    }
    return all;
  }
  bool hasMessage(const std::string& text) const
  {
    return messages().find(text) != std::string::npos;
  }
  /// Results that reached the PC, in the order they came.
  std::vector<core::TrajectoryResult> results() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return results_;
  }
  /// Results the program sent on the trajectory socket, with the control step it sent each in: robot-side timing,
  /// which no lateness of the PC changes (for a cell whose controller records them: recordResultsSent()).
  struct SentResult
  {
    int32_t value = 0;
    uint64_t step = 0;
  };
  std::vector<SentResult> trajectoryResultsSent() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return trajectory_results_sent_;
  }
  /// Per result, the driver's reason for a FAILURE it gave itself; empty for the robot's own results.
  std::vector<std::string> resultReasons() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return result_reasons_;
  }

  /// A tool contact result that reached the PC: the robot's (empty reason), or one the driver gave for a detection
  /// the robot can no longer report on.
  struct ToolContactReport
  {
    core::ToolContactResult result;
    std::string reason;
  };
  std::vector<ToolContactReport> toolContactReports() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return tool_contact_reports_;
  }

  /// Puts a plane @p below m under the TCP into the cell, facing up: the tool touches it once it gets there.
  void putPlaneUnderTheTool(double below)
  {
    ContactPlane plane;
    const PoseVector tcp = controller_->armState().tcp_pose;
    plane.point = { tcp[0], tcp[1], tcp[2] - below };
    plane.normal = { 0.0, 0.0, 1.0 };
    controller_->setContactPlane(plane);
  }

protected:
  /// A result that reached the PC (any thread), with the driver's reason when the robot did not report it.
  void recordResult(core::TrajectoryResult result, const std::string& reason = "")
  {
    std::lock_guard<std::mutex> lock(mutex_);
    results_.push_back(result);
    result_reasons_.push_back(reason);
  }
  /// The controller's socket_send_int callback that records what trajectoryResultsSent() returns.
  std::function<void(const std::string&, int32_t, uint64_t)> recordResultsSent()
  {
    return [this](const std::string& socket, int32_t value, uint64_t step) {
      if (socket == "trajectory_socket")
      {
        std::lock_guard<std::mutex> lock(mutex_);
        trajectory_results_sent_.push_back({ value, step });
      }
    };
  }
  void recordToolContact(core::ToolContactResult result, const std::string& reason)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tool_contact_reports_.push_back({ result, reason });
  }

  // In the base, so that it is destroyed after every member of a cell.
  std::unique_ptr<Controller> controller_;
  mutable std::mutex mutex_;

private:
  std::vector<core::TrajectoryResult> results_;
  std::vector<std::string> result_reasons_;
  std::vector<SentResult> trajectory_results_sent_;
  std::vector<ToolContactReport> tool_contact_reports_;
};

/// The PC side as the nodelet runs it (one core::Driver on loopback ports) and the simulated controller running the
/// program the driver serves.
class ServedProgramCell : public CellRecords
{
public:
  /// @p step_time_ms 2 (e-Series) or 8 (CB3) for both sides. @p with_robot_state: the controller runs its clock and
  /// its RTDE interface from the start, and the driver reads the robot's state from it.
  explicit ServedProgramCell(int step_time_ms = 2, const SettingsAdjustment& adjust = {}, bool with_robot_state = false)
  {
    if (with_robot_state)
    {
      RtdeServerConfig rtde_config;
      rtde_config.port = 0;
      rtde_config.step_time = step_time_ms / 1000.0;
      rtde_config.version_major = step_time_ms == 2 ? 5 : 3;
      rtde_config.version_minor = step_time_ms == 2 ? 23 : 15;
      rtde_server_ = std::make_unique<RtdeServer>(rtde_config);
    }
    const std::chrono::milliseconds step_time(step_time_ms);
    core::DriverConfig config;
    config.step_time = step_time;
    config.bind_address = "127.0.0.1";
    config.log_handler = quietLog();
    const core::Status loaded = core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, config.program_template);
    if (!loaded.ok())
    {
      throw std::runtime_error(loaded.reason());
    }
    core::DriverCallbacks callbacks;
    callbacks.on_trajectory_result = [this](core::TrajectoryResult result, const std::string& reason, uint64_t) {
      recordResult(result, reason);
    };
    callbacks.on_tool_contact_result = [this](core::ToolContactResult result, const std::string& reason) {
      recordToolContact(result, reason);
    };
    driver_ = std::make_unique<core::Driver>(config, callbacks);

    core::DriverSettings settings = core::DriverSettings::onLoopback(std::chrono::milliseconds(step_time_ms));
    if (adjust)
    {
      adjust(settings.program);
    }
    // The longest realtime read timeout, not the shipped 20 ms (e-Series) or 40 ms (CB3): those need a streaming
    // thread that is never 20 ms late, which a normal-priority thread on a shared CI machine is not (CI saw the program
    // halt for "no command from the PC in time" in the middle of a pose stream). These tests are about what the arm
    // does with the commands; the halt on a silent PC is ServedProgramStepped's, where the PC side sends step by step.
    settings.streaming.robot_receive_timeout = core::MAX_REALTIME_READ_TIMEOUT;
    settings.streaming.realtime_priority = 0;
    if (rtde_server_)
    {
      settings.robot_ip = "127.0.0.1";
      settings.robot_state.enabled = true;
      settings.robot_state.port = rtde_server_->port();
      settings.robot_state.reconnect_interval = 50ms;
    }
    const core::Status started = driver_->configure(settings);
    if (!started.ok())
    {
      throw std::runtime_error(started.reason());
    }

    ControllerConfig controller_config;
    controller_config.step_time = step_time_ms / 1000.0;
    // The release the program was filled for; for an unknown one (robot_software_version not set) the program must
    // load on the oldest release of the generation that the driver serves.
    PolyScopeVersion release;
    if (!PolyScopeVersion::parse(settings.program.robot_software_version, release))
    {
      release = step_time_ms == 2 ? PolyScopeVersion{ 5, 9, 4 } : PolyScopeVersion{ 3, 14, 3 };
    }
    controller_config.software_version = release;
    ControllerCallbacks controller_callbacks;
    controller_callbacks.on_socket_read = [this](const std::string& socket, const std::vector<int32_t>& values,
                                                 uint64_t step) {
      std::lock_guard<std::mutex> lock(mutex_);
      reads_.push_back(Read{ socket, values, step });
    };
    controller_callbacks.on_socket_send_int = recordResultsSent();
    controller_callbacks.on_robot_state = [this](const RobotSnapshot& snapshot) {
      if (recording_arm_.load())
      {
        std::lock_guard<std::mutex> lock(mutex_);
        arm_record_.push_back(ArmAtStep{ snapshot.step, snapshot.arm.positions, snapshot.arm.target_positions });
      }
      if (rtde_server_)
      {
        rtde_server_->publish(snapshot);
      }
    };
    controller_ = std::make_unique<Controller>(controller_config, controller_callbacks);
    if (rtde_server_)
    {
      controller_->runClock();
    }
  }

  ~ServedProgramCell()
  {
    controller_->stop();
    driver_.reset();
  }

  /// Fetches the program from the script sender as the URCap does, checks it and presses play.
  void startRobotProgram()
  {
    std::string program;
    std::string error;
    ASSERT_TRUE(requestProgram("127.0.0.1", driver_->statistics().script_sender_port, 5s, 200ms, program, error))
        << error;
    std::vector<Diagnostic> diagnostics;
    ASSERT_TRUE(controller_->load(program, "served program", diagnostics))
        << (diagnostics.empty() ? "" : diagnostics.front().toString());
    ASSERT_TRUE(controller_->start());
    ASSERT_TRUE(eventually([this] { return driver_->trajectoryConnected(); }))
        << controller_->status().toString() << "\n"
        << messages();
  }

  /// Waits until the program's control_mode global equals @p mode.
  bool waitForMode(core::ControlMode mode)
  {
    return eventually([&] {
      const Value value = controller_->global("control_mode");
      return value.type() == Value::Type::INT && value.toInt() == static_cast<int>(mode);
    });
  }

  struct Read
  {
    std::string socket;
    std::vector<int32_t> values;
    uint64_t step = 0;
  };
  std::vector<Read> reads() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return reads_;
  }

  /// The arm's joint positions at the end of a control step.
  struct ArmAtStep
  {
    uint64_t step = 0;
    JointVector positions{};
    /// Where the program told the arm to be (servoj's target, which the arm trails).
    JointVector target_positions{};
  };
  /// Starts (or stops) keeping the arm's positions and targets after every step: robot-side timing for what armRecord()
  /// returns.
  void recordArm(bool on)
  {
    recording_arm_ = on;
  }
  std::vector<ArmAtStep> armRecord() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return arm_record_;
  }

  core::Driver& driver()
  {
    return *driver_;
  }
  /// The controller's RTDE interface (with_robot_state only).
  RtdeServer& rtdeServer()
  {
    return *rtde_server_;
  }

private:
  std::unique_ptr<RtdeServer> rtde_server_;
  std::unique_ptr<core::Driver> driver_;
  std::vector<Read> reads_;
  std::atomic<bool> recording_arm_{ false };
  std::vector<ArmAtStep> arm_record_;
};

/// The chance per operation that the stepped cells' controller preempts a thread (ControllerConfig::preemption_rate):
/// the program's threads run some tens of operations a step between them, so most steps switch threads somewhere.
constexpr double STEPPED_PREEMPTION_RATE = 0.02;

/// How close the arm ends to a trajectory's last spline point: it trails servoj's target by its lag, and the program
/// holds the target until the arm is slow enough there (0.01 rad/s a joint, times the 4.5 ms lag at lookahead 0.03 s
/// and gain 2000, is 45 microradians), then stops it.
constexpr double END_POSITION_TOLERANCE = 1e-4;

/**
 * The served program stepped by hand against bare PC-side servers, so that a test decides in which control step each
 * frame arrives. Nothing is sent unless the test sends it: keepalive() (a frame before each step) keeps the program's
 * read from timing out. The controller preempts threads (STEPPED_PREEMPTION_RATE, seeded): the program may not rely on
 * where threads switch.
 */
class SteppedCell : public CellRecords
{
public:
  /// @p step_time_ms 2 (e-Series) or 8 (CB3) for both sides; @p adjust changes what the script sender fills in;
  /// @p preemption_rate, @p preemption_seed, @p measurement_noise and @p network_delay as in ControllerConfig.
  explicit SteppedCell(int step_time_ms = 2, const SettingsAdjustment& adjust = {},
                       double preemption_rate = STEPPED_PREEMPTION_RATE, uint32_t preemption_seed = 1,
                       const MeasurementNoise& measurement_noise = {}, const NetworkDelay& network_delay = {})
  {
    core::ReverseInterfaceConfig reverse_config =
        loopback::onFreeLoopbackPort(core::ReverseInterfaceConfig{}, quietLog());
    // The test decides what the robot has unread; holding frames back for a report still on its way would undo that.
    reverse_config.max_frames_in_flight = 1000;
    reverse_ = std::make_unique<core::ReverseInterface>(reverse_config);
    trajectory_ = std::make_unique<core::TrajectoryPointInterface>(
        loopback::onFreeLoopbackPort(core::TrajectoryPointInterfaceConfig{}, quietLog()),
        [this](core::TrajectoryResult r) { recordResult(r); });
    core::ScriptCommandInterfaceConfig command_config =
        loopback::onFreeLoopbackPort(core::ScriptCommandInterfaceConfig{}, quietLog());
    // A PolyScope that runs every command of its generation; the program is filled for the same one.
    const std::string software_version = step_time_ms < 8 ? "5.25.1" : "3.15.7";
    command_config.robot_software_version = software_version;
    script_commands_ = std::make_unique<core::ScriptCommandInterface>(
        command_config, [this](core::ToolContactResult r) { recordToolContact(r, ""); });
    const core::ScriptSenderConfig sender_config = loopback::onFreeLoopbackPort(core::ScriptSenderConfig{}, quietLog());
    core::RobotProgramSettings settings = loopback::programOnLoopback(
        reverse_->port(), trajectory_->port(), script_commands_->port(), std::chrono::milliseconds(step_time_ms));
    settings.robot_software_version = software_version;
    if (adjust)
    {
      adjust(settings);
    }
    std::string program_template;
    EXPECT_TRUE(core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, program_template).ok());
    sender_ = std::make_unique<core::ScriptSender>(sender_config, program_template, settings);
    ControllerConfig controller_config;
    controller_config.step_time = step_time_ms / 1000.0;
    PolyScopeVersion release;
    if (PolyScopeVersion::parse(settings.robot_software_version, release))
    {
      controller_config.software_version = release;  // the release the program was filled for
    }
    controller_config.preemption_rate = preemption_rate;
    controller_config.preemption_seed = preemption_seed;
    controller_config.measurement_noise = measurement_noise;
    controller_config.network_delay = network_delay;
    ControllerCallbacks controller_callbacks;
    // Called on the thread that steps (the test's), between steps.
    controller_callbacks.on_socket_read = [this](const std::string& socket, const std::vector<int32_t>&, uint64_t) {
      ++socket_reads_[socket];
    };
    controller_callbacks.on_socket_send_int = recordResultsSent();
    controller_ = std::make_unique<Controller>(controller_config, controller_callbacks);
  }

  ~SteppedCell()
  {
    controller_->stop();
  }

  /// The program as the script sender serves it.
  std::string servedProgram()
  {
    std::string program;
    std::string error;
    EXPECT_TRUE(requestProgram("127.0.0.1", sender_->port(), 5s, 200ms, program, error)) << error;
    return program;
  }

  /// Fetches the program, lets @p transform change it, runs it, connects and sends IDLE.
  void start(const ProgramTransformation& transform = {})
  {
    std::string program = servedProgram();
    if (transform)
    {
      program = transform(program);
    }
    std::vector<Diagnostic> diagnostics;
    ASSERT_TRUE(controller_->load(program, "served program", diagnostics))
        << (diagnostics.empty() ? "" : diagnostics.front().toString());
    ASSERT_TRUE(controller_->startManual());
    ASSERT_NO_FATAL_FAILURE(connect());
  }

  /// Steps until the program is connected to the three servers, then sends IDLE and runs one step.
  void connect()
  {
    ASSERT_TRUE(eventually([&] {
      controller_->runSteps(1);
      return reverse_->isRobotConnected() && trajectory_->isRobotConnected() && script_commands_->isRobotConnected();
    })) << messages();
    ASSERT_TRUE(reverse_->write(nullptr, core::ControlMode::IDLE, 1000ms));
    step();
  }

  /// Runs one control step; frames written before it are in the robot's socket (loopback delivers at once).
  void step()
  {
    if (keepalive_)
    {
      keepalive_();
    }
    std::this_thread::sleep_for(200us);
    controller_->runSteps(1);
    const ArmState arm = controller_->armState();
    for (std::size_t i = 0; i < 6; ++i)
    {
      fastest_joint_speed_ =
          std::max({ fastest_joint_speed_, std::fabs(arm.velocities[i]), std::fabs(arm.target_velocities[i]) });
    }
  }

  /// Steps until @p condition holds after a step, at most @p max_steps or until the program ends.
  bool stepUntil(const std::function<bool()>& condition, int max_steps)
  {
    for (int i = 0; i < max_steps && controller_->status().state == ProgramState::RUNNING; ++i)
    {
      step();
      if (condition())
      {
        return true;
      }
    }
    return condition();
  }

  /// A frame sent before every step from now on (empty: none).
  void keepalive(std::function<void()> send)
  {
    keepalive_ = std::move(send);
  }
  /// Keeps the program's read satisfied in FORWARD mode with trajectory NOOPs.
  void keepAliveInForward()
  {
    keepalive([this] { reverse_->writeTrajectoryControlMessage(core::TrajectoryControlMessage::NOOP, 0, 1000ms); });
  }

  /// Steps until @p count results arrived (at most @p max_steps).
  bool stepUntilResults(std::size_t count, int max_steps)
  {
    return stepUntil(
        [&] {
          // The result travels over loopback to the PC's reader thread.
          return eventually([&] { return results().size() >= count; }, 2ms);
        },
        max_steps);
  }

  /// The fastest any joint, or its target, moved at the end of any step so far, rad/s.
  double fastestJointSpeed() const
  {
    return fastest_joint_speed_;
  }

  /// The reads the program made of @p socket so far (those that timed out too).
  std::size_t socketReads(const std::string& socket) const
  {
    const auto found = socket_reads_.find(socket);
    return found == socket_reads_.end() ? 0 : found->second;
  }

  core::ReverseInterface& reverse()
  {
    return *reverse_;
  }
  core::TrajectoryPointInterface& trajectory()
  {
    return *trajectory_;
  }
  /// The PC side of the script command socket (PolyScope 5.25.1 or, on CB3, 3.15.7: every command of the generation).
  core::ScriptCommandInterface& scriptCommands()
  {
    return *script_commands_;
  }

private:
  std::unique_ptr<core::ReverseInterface> reverse_;
  std::unique_ptr<core::TrajectoryPointInterface> trajectory_;
  std::unique_ptr<core::ScriptCommandInterface> script_commands_;
  std::unique_ptr<core::ScriptSender> sender_;
  std::function<void()> keepalive_;
  double fastest_joint_speed_ = 0.0;
  std::map<std::string, std::size_t> socket_reads_;
};

}  // namespace testing_helpers

}  // namespace urscript_sim
}  // namespace ur_reverse_interface
