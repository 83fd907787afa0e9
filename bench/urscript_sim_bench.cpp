// Benchmark (not a test): does the URScript simulator hold its control step in real time while it runs the served
// program, so that the rostests on it are not flaky? For e-Series (2 ms) and CB3 (8 ms), without ROS:
//   floor: the PC side streams SERVOJ at the control rate to a bare loopback reader while an absolute-deadline sleep
//          loop at the step period measures how late this machine wakes a thread;
//   simulator: the same stream to the simulated controller running the served program.
// Prints, for each: step lateness p50/p99/max against the floor's, computation per step, late steps, steps run
// against the steps due, the process CPU share of both phases and their difference (the simulator's share), and
// PASS/FAIL per target. Exit status 1 when a target fails.
// Usage: urscript_sim_bench [--seconds S] (default 20 per phase)

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
#include "ur_reverse_interface/urscript_sim/controller.h"

namespace
{
namespace core = ur_reverse_interface::core;
namespace sim = ur_reverse_interface::urscript_sim;
namespace client = ur_reverse_interface::robot_client;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

double cpuSeconds()
{
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) / 1e6;
}

double percentile(std::vector<double> values, double fraction)
{
  if (values.empty())
  {
    return 0.0;
  }
  std::sort(values.begin(), values.end());
  const std::size_t index = std::min(
      values.size() - 1, static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(values.size()))) - 1);
  return values[index];
}

core::LogHandler quiet()
{
  return [](core::LogLevel level, const std::string& message) {
    if (level >= core::LogLevel::ERROR)
    {
      std::fprintf(stderr, "[pc] %s\n", message.c_str());
    }
  };
}

/// The PC side: the core::Driver the nodelet runs, on loopback ports.
struct PcSide
{
  explicit PcSide(int step_ms)
  {
    const std::chrono::milliseconds step(step_ms);
    core::DriverConfig config;
    config.step_time = step;
    config.bind_address = "127.0.0.1";
    config.log_handler = quiet();
    if (!core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, config.program_template).ok())
    {
      throw std::runtime_error("cannot read " ROBOT_PROGRAM_PATH);
    }
    driver = std::make_unique<core::Driver>(config);
    core::DriverSettings settings = core::DriverSettings::onLoopback(step);
    settings.streaming.realtime_priority = 0;
    const core::Status started = driver->configure(settings);
    if (!started.ok())
    {
      throw std::runtime_error(started.reason());
    }
    const core::DriverStatistics statistics = driver->statistics();
    reverse_port = statistics.reverse_port;
    script_sender_port = statistics.script_sender_port;
  }

  /// Streams a slow SERVOJ sine from @p start for @p seconds at the control rate, as a ROS controller would.
  void streamServoj(const core::Vector6d& start, double seconds, double rate)
  {
    const auto begin = Clock::now();
    const auto period = std::chrono::duration<double>(1.0 / rate);
    for (long i = 0; i * (1.0 / rate) < seconds; ++i)
    {
      std::this_thread::sleep_until(begin + std::chrono::duration_cast<Clock::duration>(period * i));
      core::Vector6d q = start;
      const double t = static_cast<double>(i) / rate;
      q[0] += 0.2 * std::sin(2.0 * M_PI * 0.25 * t);
      q[3] += 0.1 * (std::sin(2.0 * M_PI * 0.5 * t));
      const core::Status status = driver->setRealtimeCommand(core::ControlMode::SERVOJ, q);
      if (!status.ok())
      {
        ++refused_commands;
      }
    }
  }

  uint64_t refused_commands = 0;
  std::unique_ptr<core::Driver> driver;
  uint16_t reverse_port = 0;
  uint16_t script_sender_port = 0;
};

struct Phase
{
  std::vector<double> lateness_us;
  std::vector<double> computation_us;
  uint64_t steps = 0;
  uint64_t steps_due = 0;
  uint64_t late_steps = 0;
  double cpu_share = 0.0;
  uint64_t frames_read = 0;
  uint64_t refused_commands = 0;
  std::string end_state;
};

/// The floor: the same stream to a bare reader, and a sleep loop at the step period measuring wake-up lateness.
Phase floorPhase(int step_ms, double seconds)
{
  Phase phase;
  PcSide pc(step_ms);
  client::RobotSocket robot;
  std::string error;
  if (!robot.connect("127.0.0.1", pc.reverse_port, 2000ms, &error))
  {
    throw std::runtime_error("floor: cannot connect: " + error);
  }
  std::atomic<bool> done{ false };
  std::atomic<uint64_t> frames{ 0 };
  std::thread reader([&] {
    core::ReverseFrame frame;
    while (!done)
    {
      if (robot.readFrame(frame, 200ms) == client::ReadResult::OK)
      {
        ++frames;
      }
    }
  });
  std::this_thread::sleep_for(200ms);
  const double cpu_before = cpuSeconds();
  const auto wall_before = Clock::now();
  std::thread sleeper([&] {
    const auto period = std::chrono::milliseconds(step_ms);
    auto due = Clock::now();
    const auto end = due + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (due < end)
    {
      due += period;
      std::this_thread::sleep_until(due);
      const auto woke = Clock::now();
      phase.lateness_us.push_back(std::chrono::duration<double, std::micro>(woke - due).count());
      ++phase.steps;
      if (woke > due + period)
      {
        ++phase.late_steps;
      }
    }
  });
  pc.streamServoj(core::Vector6d{ 0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0 }, seconds, 1000.0 / step_ms);
  sleeper.join();
  const double wall = std::chrono::duration<double>(Clock::now() - wall_before).count();
  phase.cpu_share = (cpuSeconds() - cpu_before) / wall;
  phase.steps_due = static_cast<uint64_t>(std::llround(seconds * 1000.0 / step_ms));
  done = true;
  robot.interrupt();
  reader.join();
  phase.frames_read = frames;
  phase.end_state = "-";
  return phase;
}

Phase simulatorPhase(int step_ms, double seconds)
{
  Phase phase;
  PcSide pc(step_ms);
  std::mutex samples_mutex;
  bool recording = false;
  sim::ControllerConfig config;
  config.step_time = step_ms / 1000.0;
  sim::ControllerCallbacks callbacks;
  callbacks.on_step = [&](Clock::time_point due, Clock::time_point started, std::chrono::nanoseconds computation) {
    std::lock_guard<std::mutex> lock(samples_mutex);
    if (recording)
    {
      phase.lateness_us.push_back(std::chrono::duration<double, std::micro>(started - due).count());
      phase.computation_us.push_back(static_cast<double>(computation.count()) / 1000.0);
    }
  };
  std::atomic<uint64_t> frames{ 0 };
  callbacks.on_socket_read = [&](const std::string& socket, const std::vector<int32_t>&, uint64_t) {
    if (socket == "reverse_socket")
    {
      ++frames;
    }
  };
  sim::Controller controller(config, callbacks);
  std::string program;
  std::string error;
  if (!sim::requestProgram("127.0.0.1", pc.script_sender_port, 5s, 200ms, program, error))
  {
    throw std::runtime_error("simulator: " + error);
  }
  std::vector<sim::Diagnostic> diagnostics;
  if (!controller.load(program, "served program", diagnostics))
  {
    throw std::runtime_error("simulator refuses the program: " + diagnostics.front().toString());
  }
  controller.start();
  const auto connected_by = Clock::now() + 5s;
  while (!pc.driver->robotConnected() && Clock::now() < connected_by)
  {
    std::this_thread::sleep_for(10ms);
  }
  if (!pc.driver->robotConnected())
  {
    throw std::runtime_error("simulator: the program did not connect: " + controller.status().toString());
  }
  std::this_thread::sleep_for(200ms);
  const sim::ControllerStatistics before = controller.statistics();
  const double cpu_before = cpuSeconds();
  const auto wall_before = Clock::now();
  {
    std::lock_guard<std::mutex> lock(samples_mutex);
    recording = true;
  }
  const sim::JointVector q = controller.armState().positions;
  pc.streamServoj(core::Vector6d{ q[0], q[1], q[2], q[3], q[4], q[5] }, seconds, 1000.0 / step_ms);
  {
    std::lock_guard<std::mutex> lock(samples_mutex);
    recording = false;
  }
  const double wall = std::chrono::duration<double>(Clock::now() - wall_before).count();
  phase.cpu_share = (cpuSeconds() - cpu_before) / wall;
  const sim::ControllerStatistics after = controller.statistics();
  phase.steps = after.steps - before.steps;
  phase.steps_due = static_cast<uint64_t>(std::llround(wall * 1000.0 / step_ms));
  phase.late_steps = after.late_steps - before.late_steps;
  phase.frames_read = frames;
  phase.refused_commands = pc.refused_commands;
  phase.end_state = sim::toString(controller.status().state);
  controller.stop();
  return phase;
}

struct Target
{
  std::string name;
  bool pass;
  std::string detail;
};

}  // namespace

int main(int argc, char** argv)
{
  double seconds = 20.0;
  for (int i = 1; i < argc; ++i)
  {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc)
    {
      seconds = std::stod(argv[++i]);
    }
    else
    {
      std::fprintf(stderr, "usage: urscript_sim_bench [--seconds S]\n");
      return 2;
    }
  }
  std::vector<Target> targets;
  std::printf("URScript simulator running the served program, %.0f s per phase, SERVOJ streamed at the control rate\n",
              seconds);
  std::printf("%-10s %-9s %8s %8s %8s  %8s %8s %8s  %7s %7s %6s %9s  %s\n", "robot", "phase", "late p50", "p99", "max",
              "comp p50", "p99", "max", "steps", "due", "late", "CPU", "program");
  for (int step_ms : { 2, 8 })
  {
    const char* robot = step_ms == 2 ? "e-Series" : "CB3";
    Phase floor = floorPhase(step_ms, seconds);
    Phase simulated = simulatorPhase(step_ms, seconds);
    for (const Phase* phase : { &floor, &simulated })
    {
      std::printf("%-10s %-9s %8.1f %8.1f %8.1f  %8.1f %8.1f %8.1f  %7lu %7lu %6lu %8.1f%%  %s\n", robot,
                  phase == &floor ? "floor" : "simulator", percentile(phase->lateness_us, 0.5),
                  percentile(phase->lateness_us, 0.99), percentile(phase->lateness_us, 1.0),
                  percentile(phase->computation_us, 0.5), percentile(phase->computation_us, 0.99),
                  percentile(phase->computation_us, 1.0), static_cast<unsigned long>(phase->steps),
                  static_cast<unsigned long>(phase->steps_due), static_cast<unsigned long>(phase->late_steps),
                  100.0 * phase->cpu_share, phase->end_state.c_str());
    }
    const double step_us = step_ms * 1000.0;
    const double floor_p99 = percentile(floor.lateness_us, 0.99);
    const double sim_p99 = percentile(simulated.lateness_us, 0.99);
    char detail[256];
    std::snprintf(detail, sizeof(detail), "%.1f us vs floor %.1f us + 200 us", sim_p99, floor_p99);
    targets.push_back({ std::string(robot) + ": step lateness p99 within the floor's + 200 us",
                        sim_p99 <= floor_p99 + 200.0, detail });
    std::snprintf(detail, sizeof(detail), "%.1f us of a %.0f us step", percentile(simulated.computation_us, 0.99),
                  step_us);
    targets.push_back({ std::string(robot) + ": computation p99 below a quarter of the step",
                        percentile(simulated.computation_us, 0.99) < step_us / 4.0, detail });
    std::snprintf(detail, sizeof(detail), "%lu late of %lu", static_cast<unsigned long>(simulated.late_steps),
                  static_cast<unsigned long>(simulated.steps));
    targets.push_back(
        { std::string(robot) + ": no step started more than a step late", simulated.late_steps == 0, detail });
    std::snprintf(detail, sizeof(detail), "%lu run, %lu due", static_cast<unsigned long>(simulated.steps),
                  static_cast<unsigned long>(simulated.steps_due));
    targets.push_back({ std::string(robot) + ": steps run within 0.5 % of the steps due",
                        std::fabs(static_cast<double>(simulated.steps) - static_cast<double>(simulated.steps_due)) <=
                            0.005 * static_cast<double>(simulated.steps_due) + 1.0,
                        detail });
    targets.push_back(
        { std::string(robot) + ": the program kept running and took every command",
          simulated.end_state == "RUNNING" && simulated.refused_commands == 0,
          simulated.end_state + ", " + std::to_string(simulated.refused_commands) + " commands refused" });
    std::snprintf(detail, sizeof(detail), "%.1f %% of one core (simulator phase %.1f %%, floor %.1f %%)",
                  100.0 * (simulated.cpu_share - floor.cpu_share), 100.0 * simulated.cpu_share,
                  100.0 * floor.cpu_share);
    targets.push_back({ std::string(robot) + ": simulator CPU share (figure, no target)", true, detail });
  }
  bool all = true;
  std::printf("\n");
  for (const Target& target : targets)
  {
    std::printf("%s  %-62s %s\n", target.pass ? "PASS" : "FAIL", target.name.c_str(), target.detail.c_str());
    all = all && target.pass;
  }
  return all ? 0 : 1;
}
