// Benchmark (not a test): how old is a command when the robot's control step first uses it? On the URScript
// simulator running the served program in real time (its step clock is the robot's), for e-Series (500 Hz) and CB3
// (125 Hz), a publisher makes SERVOJ commands at random moments (one every 1 to 2 control periods, uniformly) and
// each command's number rides in its last joint target. The age of a command is the time from its making to the end
// of the control step whose read first returned it. Measured for:
//   floor:    the command written straight to the robot's reverse socket by the publisher (no driver);
//   wake:     core::Driver, new input wakes the streaming thread, which sends at once where the schedule allows (the
//             driver's design; two others were measured and removed: the streaming thread sending new input only at
//             its regular cycles, and the publisher's thread running the cycle itself; bench/RESULTS.md has the
//             figures);
//   paced:    wake, with the robot's state read over RTDE from the simulator and the regular cycles moved onto the
//             robot's steps (robot_state.pace_streaming, the driver's default where robot_ip is set).
// Prints p50/p99/mean of the age and the commands the robot never read (superseded within one step: not an error),
// then the target: wake's p99 at most floor p99 + 100 us on each robot (PASS/FAIL; exit status 1 on FAIL). The paced
// row is printed beside it, with its own p99 against the same target (for information: pacing is about one frame per
// robot step, bench/robot_pacing_bench, not about the age).
// Usage: command_age_bench [--seconds S] (default 20 per e-Series phase, four times that per CB3 phase: as many
//        commands) [--realtime-priority P] (default 80; 0: normal scheduling)

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <iterator>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../test/loopback_config.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"
#include "ur_reverse_interface/core/transport/script_sender.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace
{
using namespace ur_reverse_interface;
namespace sim = ur_reverse_interface::urscript_sim;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

core::LogHandler quiet()
{
  return [](core::LogLevel level, const std::string& message) {
    if (level >= core::LogLevel::ERROR)
    {
      std::fprintf(stderr, "[pc] %s\n", message.c_str());
    }
  };
}

std::string programTemplate()
{
  std::string text;
  if (!core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, text).ok())
  {
    throw std::runtime_error("cannot read " ROBOT_PROGRAM_PATH);
  }
  return text;
}

/// How a phase gets a command to the robot.
class CommandPath
{
public:
  virtual ~CommandPath() = default;
  virtual uint16_t scriptSenderPort() const = 0;
  virtual bool connected() const = 0;
  virtual bool send(const core::Vector6d& q) = 0;
  /// The robot's state after each control step (ControllerCallbacks::on_robot_state).
  virtual void onRobotState(const sim::RobotSnapshot&)
  {
  }
  /// Robot steps that moved the streaming thread's cycles onto the robot's clock so far (0 without pacing).
  virtual uint64_t pacedSteps() const
  {
    return 0;
  }
};

/// The floor: bare servers; the publisher writes each frame itself.
class DirectPath : public CommandPath
{
public:
  explicit DirectPath(int step_ms)
    : receive_timeout_(core::shippedRobotReceiveTimeout(std::chrono::milliseconds(step_ms)))
  {
    core::ReverseInterfaceConfig reverse_config = loopback::onFreeLoopbackPort(core::ReverseInterfaceConfig{}, quiet());
    reverse_config.step_time = std::chrono::milliseconds(step_ms);
    reverse_ = std::make_unique<core::ReverseInterface>(reverse_config);
    trajectory_ = std::make_unique<core::TrajectoryPointInterface>(
        loopback::onFreeLoopbackPort(core::TrajectoryPointInterfaceConfig{}, quiet()));
    script_commands_ = std::make_unique<core::ScriptCommandInterface>(
        loopback::onFreeLoopbackPort(core::ScriptCommandInterfaceConfig{}, quiet()));
    const core::ScriptSenderConfig sender_config = loopback::onFreeLoopbackPort(core::ScriptSenderConfig{}, quiet());
    sender_ = std::make_unique<core::ScriptSender>(
        sender_config, programTemplate(),
        loopback::programOnLoopback(reverse_->port(), trajectory_->port(), script_commands_->port(),
                                    std::chrono::milliseconds(step_ms)));
  }
  uint16_t scriptSenderPort() const override
  {
    return sender_->port();
  }
  bool connected() const override
  {
    return reverse_->isRobotConnected() && trajectory_->isRobotConnected();
  }
  bool send(const core::Vector6d& q) override
  {
    return reverse_->write(&q, core::ControlMode::SERVOJ, receive_timeout_);
  }
  /// Keeps the program's read satisfied until the measurement starts.
  void idle()
  {
    reverse_->write(nullptr, core::ControlMode::IDLE, 1000ms);
  }

private:
  /// As the driver's: 20 ms on e-Series, five steps on CB3.
  const std::chrono::milliseconds receive_timeout_;
  std::unique_ptr<core::ReverseInterface> reverse_;
  std::unique_ptr<core::TrajectoryPointInterface> trajectory_;
  std::unique_ptr<core::ScriptCommandInterface> script_commands_;
  std::unique_ptr<core::ScriptSender> sender_;
};

/// The driver with one of the new-input designs; @p paced: reading the robot's state over RTDE and pacing by it.
class DriverPath : public CommandPath
{
public:
  DriverPath(int step_ms, int realtime_priority, bool paced)
  {
    core::DriverConfig config;
    config.step_time = std::chrono::milliseconds(step_ms);
    config.bind_address = "127.0.0.1";
    config.program_template = programTemplate();
    config.log_handler = quiet();
    driver_ = std::make_unique<core::Driver>(config);
    core::DriverSettings settings = core::DriverSettings::onLoopback(config.step_time);
    settings.streaming.realtime_priority = realtime_priority;
    if (paced)
    {
      sim::RtdeServerConfig rtde_config;
      rtde_config.port = 0;
      rtde_config.step_time = step_ms / 1000.0;
      rtde_config.version_major = step_ms < 8 ? 5 : 3;
      rtde_ = std::make_unique<sim::RtdeServer>(rtde_config);
      settings.robot_ip = "127.0.0.1";
      settings.robot_state.enabled = true;
      settings.robot_state.port = rtde_->port();
      settings.robot_state.pace_streaming = true;
    }
    const core::Status started = driver_->configure(settings);
    if (!started.ok())
    {
      throw std::runtime_error(started.reason());
    }
  }
  uint16_t scriptSenderPort() const override
  {
    return driver_->statistics().script_sender_port;
  }
  bool connected() const override
  {
    return driver_->trajectoryConnected() && (!rtde_ || driver_->statistics().robot_paced);
  }
  bool send(const core::Vector6d& q) override
  {
    return driver_->setRealtimeCommand(core::ControlMode::SERVOJ, q).ok();
  }
  void onRobotState(const sim::RobotSnapshot& snapshot) override
  {
    if (rtde_)
    {
      rtde_->publish(snapshot);
    }
  }
  uint64_t pacedSteps() const override
  {
    return driver_->statistics().streaming.robot_steps;
  }
  std::string streamingThread() const
  {
    return driver_->statistics().streaming_thread.summary;
  }

private:
  std::unique_ptr<sim::RtdeServer> rtde_;  // before the driver: its client is gone before the server
  std::unique_ptr<core::Driver> driver_;
};

struct Ages
{
  std::vector<double> us;  // one per command the robot read
  uint64_t made = 0;
  uint64_t never_read = 0;
  uint64_t refused = 0;
  /// Robot steps while measuring, and those of them that paced the streaming thread.
  uint64_t robot_steps = 0;
  uint64_t paced_steps = 0;
  std::string end_state;

  /// Pools another slice's figures into these; the end state is the worst one seen.
  void add(const Ages& slice)
  {
    us.insert(us.end(), slice.us.begin(), slice.us.end());
    made += slice.made;
    never_read += slice.never_read;
    refused += slice.refused;
    robot_steps += slice.robot_steps;
    paced_steps += slice.paced_steps;
    if (end_state.empty() || end_state == "RUNNING")
    {
      end_state = slice.end_state;
    }
  }

  double percentile(double p) const
  {
    if (us.empty())
    {
      return NAN;
    }
    std::vector<double> sorted = us;
    std::sort(sorted.begin(), sorted.end());
    return sorted[std::min(sorted.size() - 1, static_cast<std::size_t>(p * static_cast<double>(sorted.size())))];
  }
  double mean() const
  {
    double sum = 0.0;
    for (double value : us)
    {
      sum += value;
    }
    return us.empty() ? NAN : sum / static_cast<double>(us.size());
  }
};

/// Slices per phase (see main()).
constexpr int ROUNDS = 5;

/// The command number rides in joint 5's target, one micro-radian per command, on top of the start position.
constexpr double NUMBER_STEP = 1e-6;

/// One slice: commands at moments drawn with @p seed (the same for every phase of a round).
Ages measure(CommandPath& path, int step_ms, double seconds, unsigned seed, const std::function<void()>& idle = {})
{
  const std::size_t capacity = static_cast<std::size_t>(seconds * 1000.0 / step_ms) + 16;
  std::vector<int64_t> made_ns(capacity, 0);  // by command number, written before the command is given
  std::vector<std::atomic<bool>> read(capacity);
  std::mutex ages_mutex;
  Ages ages;
  std::atomic<int32_t> base_wire{ 0 };
  std::atomic<bool> measuring{ false };

  sim::ControllerConfig config;
  config.step_time = step_ms / 1000.0;
  sim::ControllerCallbacks callbacks;
  callbacks.on_robot_state = [&path](const sim::RobotSnapshot& snapshot) { path.onRobotState(snapshot); };
  callbacks.on_socket_read = [&](const std::string& socket, const std::vector<int32_t>& values, uint64_t) {
    if (!measuring || socket != "reverse_socket" || values.size() != 8 ||
        values[7] != static_cast<int32_t>(core::ControlMode::SERVOJ))
    {
      return;
    }
    const int64_t now_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    const int64_t number = static_cast<int64_t>(values[6]) - base_wire;
    if (number < 0 || static_cast<std::size_t>(number) >= capacity || read[number].exchange(true))
    {
      return;  // a repeat of a command already counted
    }
    std::lock_guard<std::mutex> lock(ages_mutex);
    ages.us.push_back(static_cast<double>(now_ns - made_ns[number]) / 1000.0);
  };
  sim::Controller controller(config, callbacks);
  std::string program;
  std::string error;
  if (!sim::requestProgram("127.0.0.1", path.scriptSenderPort(), 5s, 200ms, program, error))
  {
    throw std::runtime_error("cannot fetch the program: " + error);
  }
  std::vector<sim::Diagnostic> diagnostics;
  if (!controller.load(program, "served program", diagnostics) || !controller.start())
  {
    throw std::runtime_error("the simulator refuses the program");
  }
  const auto connected_by = Clock::now() + 5s;
  while (!path.connected() && Clock::now() < connected_by)
  {
    std::this_thread::sleep_for(5ms);
    if (idle)
    {
      idle();
    }
  }
  if (!path.connected())
  {
    throw std::runtime_error("the program did not connect: " + controller.status().toString());
  }
  for (int i = 0; i < 20 && idle; ++i)
  {
    idle();
    std::this_thread::sleep_for(10ms);
  }

  const sim::JointVector start = controller.armState().positions;
  core::Vector6d q{};
  for (std::size_t i = 0; i < 6; ++i)
  {
    q[i] = std::round(start[i] * 1e6) / 1e6;  // exact on the wire
  }
  base_wire = static_cast<int32_t>(std::llround(q[5] * 1e6));
  const uint64_t steps_before = controller.stepCount();
  const uint64_t paced_before = path.pacedSteps();
  measuring = true;
  std::mt19937 random(seed);
  const auto period = std::chrono::milliseconds(step_ms);
  std::uniform_int_distribution<int64_t> spacing_ns(std::chrono::nanoseconds(period).count(),
                                                    2 * std::chrono::nanoseconds(period).count());
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  auto next = Clock::now() + period;
  std::size_t number = 0;
  while (next < end && number + 1 < capacity)
  {
    std::this_thread::sleep_until(next);
    core::Vector6d command = q;
    command[5] = q[5] + NUMBER_STEP * static_cast<double>(number);
    made_ns[number] = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    if (!path.send(command))
    {
      ++ages.refused;
    }
    ++number;
    next += std::chrono::nanoseconds(spacing_ns(random));
  }
  for (int i = 0; i < 5; ++i)
  {
    std::this_thread::sleep_for(10ms);  // the last commands reach the robot
    if (idle)
    {
      idle();  // the floor has no streaming thread to keep the program's read satisfied
    }
  }
  measuring = false;
  ages.robot_steps = controller.stepCount() - steps_before;
  ages.paced_steps = path.pacedSteps() - paced_before;
  ages.made = number;
  {
    std::lock_guard<std::mutex> lock(ages_mutex);
    ages.never_read = number - ages.us.size();
  }
  ages.end_state = sim::toString(controller.status().state);
  if (controller.status().state != sim::ProgramState::RUNNING)
  {
    for (const std::string& message : controller.messages())
    {
      std::fprintf(stderr, "[robot] %s\n", message.c_str());
    }
    std::fprintf(stderr, "[robot] %s\n", controller.status().toString().c_str());
  }
  controller.stop();
  return ages;
}

}  // namespace

int main(int argc, char** argv)
{
  double seconds = 20.0;
  int realtime_priority = 80;
  for (int i = 1; i < argc; ++i)
  {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc)
    {
      seconds = std::stod(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--realtime-priority") == 0 && i + 1 < argc)
    {
      realtime_priority = std::stoi(argv[++i]);
    }
    else
    {
      std::fprintf(stderr, "usage: command_age_bench [--seconds S] [--realtime-priority P]\n");
      return 2;
    }
  }
  struct Design
  {
    const char* name;
    bool paced;
  };
  // The first is the one the target is for; the second is the same design with the robot pacing on, for information.
  const Design designs[] = { { "wake", false }, { "paced", true } };
  bool all_pass = true;
  struct Robot
  {
    int step_ms;
    double floor_p99;
    std::vector<double> p99;  ///< per design
  };
  std::vector<Robot> robots;
  std::printf(
      "Command age at the robot's first use, on the URScript simulator's step clock (%.0f s per e-Series phase,\n"
      "%.0f s per CB3 phase, each in %d slices taking turns; commands at random moments, one every 1 to 2\n"
      "control periods)\n",
      seconds, 4 * seconds, ROUNDS);
  for (int step_ms : { 2, 8 })
  {
    std::printf("\n%s, %d ms step\n", step_ms == 2 ? "e-Series" : "CB3", step_ms);
    std::printf("  %-8s %9s %9s %9s %8s %10s %8s  %s\n", "design", "p50 [us]", "p99 [us]", "mean [us]", "made",
                "never read", "refused", "program");
    // As many commands per phase for both generations: CB3 phases last four times as long. The phases take turns in
    // ROUNDS slices, so that a busy moment of the machine falls on all of them alike.
    const double slice_seconds = seconds * step_ms / 2.0 / ROUNDS;
    Ages floor;
    std::vector<Ages> results(std::size(designs));
    std::string streaming_thread;
    for (int round = 0; round < ROUNDS; ++round)
    {
      DirectPath direct(step_ms);
      floor.add(measure(direct, step_ms, slice_seconds, 1000u + round, [&] { direct.idle(); }));
      for (std::size_t d = 0; d < std::size(designs); ++d)
      {
        DriverPath path(step_ms, realtime_priority, designs[d].paced);
        results[d].add(measure(path, step_ms, slice_seconds, 1000u + round));
        streaming_thread = path.streamingThread();
      }
    }
    auto print = [](const char* name, const Ages& ages) {
      std::printf("  %-8s %9.0f %9.0f %9.0f %8lu %10lu %8lu  %s\n", name, ages.percentile(0.5), ages.percentile(0.99),
                  ages.mean(), static_cast<unsigned long>(ages.made), static_cast<unsigned long>(ages.never_read),
                  static_cast<unsigned long>(ages.refused), ages.end_state.c_str());
    };
    print("floor", floor);
    for (std::size_t d = 0; d < std::size(designs); ++d)
    {
      print(designs[d].name, results[d]);
    }
    std::printf("  streaming thread: %s\n", streaming_thread.c_str());
    const Ages& paced = results.back();
    std::printf("  paced: %lu of %lu robot steps moved the streaming thread's cycles onto them\n",
                static_cast<unsigned long>(paced.paced_steps), static_cast<unsigned long>(paced.robot_steps));
    Robot robot{ step_ms, floor.percentile(0.99), {} };
    for (std::size_t d = 0; d < std::size(designs); ++d)
    {
      robot.p99.push_back(results[d].percentile(0.99));
    }
    robots.push_back(robot);
  }
  std::printf("\n");
  for (const Robot& robot : robots)
  {
    const double target = robot.floor_p99 + 100.0;
    const bool pass = robot.p99.front() <= target;
    all_pass = all_pass && pass;
    std::printf("%s %s: %s p99 %.0f us vs floor p99 + 100 us = %.0f us\n", pass ? "PASS" : "FAIL",
                robot.step_ms == 2 ? "e-Series" : "CB3", designs[0].name, robot.p99.front(), target);
    std::printf("  (paced, for information: p99 %.0f us, %s the target)\n", robot.p99.back(),
                robot.p99.back() <= target ? "within" : "above");
  }
  return all_pass ? 0 : 1;
}
