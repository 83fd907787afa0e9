// Benchmark (not a test): the attacks of issue 12 replayed while a legitimate robot streams. The PC side is the
// core::Driver the nodelet runs, on loopback; the robot is the URScript simulator running the served program, with a
// SERVOJ stream at 500 Hz throughout. Phases, each beside the baseline phase of the same run:
//   baseline         streaming only;
//   pendant pause    the program paused for 2 s (threads stop, sockets stay open), then resumed;
//   service storm    four threads asking for a stop (an IDLE action) as fast as they can;
//   script sender    16 clients trickling one byte a second and 16 that request the program and never read, while
//                    the robot fetches its program again;
//   reconnect flood  1000 connections from another address to each of the three ports.
// Prints per phase: frames/s the robot read (the phase and its busiest second), the oldest frame the robot read (its
// age from the send) and how many were older than 50 ms, the driver's WARN/ERROR log lines, the program's state; the
// program fetch time under the script-sender attack against the baseline's; and the process's descriptors, threads and
// resident memory before and after. PASS/FAIL per target; exit status 1 when one fails.
// Usage: attack_bench [--seconds S] (default 5 per phase)

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "process_figures.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
#include "ur_reverse_interface/urscript_sim/controller.h"

namespace
{
namespace core = ur_reverse_interface::core;
namespace sim = ur_reverse_interface::urscript_sim;
using ur_reverse_interface::robot_client::RobotSocket;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr double STALE_MS = 50.0;

using ur_reverse_interface::bench::ProcessFigures;
using ur_reverse_interface::bench::readProcess;

/// What the robot read and when, matched with when each frame was sent (TCP keeps the order on one connection).
class FrameAges
{
public:
  void sent()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sent_at_.push_back(Clock::now());
  }

  void read()
  {
    const auto now = Clock::now();
    std::lock_guard<std::mutex> lock(mutex_);
    if (reads_ < sent_at_.size())
    {
      ages_ms_.push_back(std::chrono::duration<double, std::milli>(now - sent_at_[reads_]).count());
      read_at_.push_back(now);
    }
    ++reads_;
  }

  struct Window
  {
    std::size_t frames = 0;
    double seconds = 0.0;
    std::size_t busiest_second = 0;
    double oldest_ms = 0.0;
    std::size_t stale = 0;
  };

  /// The reads from @p from to @p to.
  Window between(Clock::time_point from, Clock::time_point to) const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Window window;
    window.seconds = std::chrono::duration<double>(to - from).count();
    std::size_t second_start = 0;
    for (std::size_t i = 0; i < read_at_.size(); ++i)
    {
      if (read_at_[i] < from || read_at_[i] >= to)
      {
        continue;
      }
      if (window.frames == 0)
      {
        second_start = i;
      }
      ++window.frames;
      window.oldest_ms = std::max(window.oldest_ms, ages_ms_[i]);
      window.stale += ages_ms_[i] > STALE_MS;
      while (read_at_[i] - read_at_[second_start] >= 1s)
      {
        ++second_start;
      }
      window.busiest_second = std::max(window.busiest_second, i - second_start + 1);
    }
    return window;
  }

  bool matched() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return reads_ <= sent_at_.size();
  }

private:
  mutable std::mutex mutex_;
  std::vector<Clock::time_point> sent_at_;
  std::vector<Clock::time_point> read_at_;
  std::vector<double> ages_ms_;
  std::size_t reads_ = 0;
};

/// Counts the driver's WARN and ERROR lines and prints them to stderr.
struct LogCounter
{
  std::atomic<uint64_t> lines{ 0 };
  core::LogHandler handler()
  {
    return [this](core::LogLevel level, const std::string& message) {
      if (level >= core::LogLevel::WARN)
      {
        ++lines;
        std::fprintf(stderr, "[pc] %s\n", message.c_str());
      }
    };
  }
};

bool fetchProgram(uint16_t port, double& seconds)
{
  const auto start = Clock::now();
  std::string program;
  std::string error;
  const bool fetched = sim::requestProgram("127.0.0.1", port, 10s, 200ms, program, error);
  // Less the quiet time requestProgram waits after the last byte.
  seconds = std::chrono::duration<double>(Clock::now() - start).count() - 0.2;
  if (!fetched)
  {
    std::printf("  program fetch failed: %s\n", error.c_str());
  }
  return fetched;
}

int failures = 0;
void verdict(bool pass, const std::string& what)
{
  std::printf("%s %s\n", pass ? "PASS" : "FAIL", what.c_str());
  failures += pass ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv)
{
  double phase_seconds = 5.0;
  for (int i = 1; i + 1 < argc; ++i)
  {
    if (std::strcmp(argv[i], "--seconds") == 0)
    {
      phase_seconds = std::max(3.0, std::atof(argv[i + 1]));
    }
  }
  const auto phase = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(phase_seconds));

  LogCounter log;
  FrameAges ages;
  core::DriverConfig config;
  config.step_time = core::E_SERIES_STEP_TIME;
  config.bind_address = "127.0.0.1";
  config.log_handler = log.handler();
  if (!core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, config.program_template).ok())
  {
    std::fprintf(stderr, "cannot read %s\n", ROBOT_PROGRAM_PATH);
    return 2;
  }
  core::DriverCallbacks callbacks;
  callbacks.on_frame_sent = [&](const core::ReverseFrame&) { ages.sent(); };
  core::Driver driver(config, callbacks);
  core::DriverSettings settings = core::DriverSettings::onLoopback(config.step_time);
  // The shipped scheduling (SCHED_FIFO where allowed): a normally scheduled streaming thread on a shared machine is at
  // times more than the robot's 20 ms read timeout late, and the program halts for that, not for an attack.
  const core::Status configured = driver.configure(settings);
  if (!configured.ok())
  {
    std::fprintf(stderr, "%s\n", configured.reason().c_str());
    return 2;
  }
  const core::DriverStatistics ports = driver.statistics();

  sim::ControllerConfig controller_config;
  controller_config.step_time = 0.002;
  sim::ControllerCallbacks controller_callbacks;
  controller_callbacks.on_socket_read = [&](const std::string& socket, const std::vector<int32_t>&, uint64_t) {
    if (socket == "reverse_socket")
    {
      ages.read();
    }
  };
  sim::Controller robot(controller_config, controller_callbacks);
  std::string program;
  std::string error;
  std::vector<sim::Diagnostic> diagnostics;
  if (!sim::requestProgram("127.0.0.1", ports.script_sender_port, 5s, 200ms, program, error) ||
      !robot.load(program, "served program", diagnostics) || !robot.start())
  {
    std::fprintf(stderr, "the simulated robot did not start: %s\n", error.c_str());
    return 2;
  }
  const auto connect_deadline = Clock::now() + 10s;
  while (!driver.trajectoryConnected() && Clock::now() < connect_deadline)
  {
    std::this_thread::sleep_for(1ms);
  }

  // The legitimate stream: a slow SERVOJ sine around where the arm is, at 500 Hz.
  std::atomic<bool> streaming{ true };
  std::atomic<uint64_t> refused_stream_commands{ 0 };
  const sim::JointVector home = robot.armState().positions;
  std::thread streamer([&] {
    const auto begin = Clock::now();
    for (long i = 0; streaming; ++i)
    {
      std::this_thread::sleep_until(begin + i * 2ms);
      core::Vector6d q{};
      for (std::size_t j = 0; j < 6; ++j)
      {
        q[j] = home[j];
      }
      q[0] += 0.05 * std::sin(2.0 * M_PI * 0.25 * static_cast<double>(i) * 0.002);
      if (!driver.setRealtimeCommand(core::ControlMode::SERVOJ, q).ok())
      {
        ++refused_stream_commands;
      }
    }
  });
  std::this_thread::sleep_for(1s);
  const ProcessFigures before = readProcess(::getpid());
  double baseline_fetch = 0.0;
  const bool baseline_fetched = fetchProgram(ports.script_sender_port, baseline_fetch);
  const uint64_t accepted_before = driver.statistics().reverse.server.accepted_connections;

  struct Result
  {
    std::string name;
    FrameAges::Window window;
    uint64_t log_lines = 0;
    /// Times the robot program fell behind (did not read what waited) in the phase, and steps it ran late.
    uint64_t times_behind = 0;
    uint64_t late_robot_steps = 0;
    std::string state;
  };
  std::vector<Result> results;
  const auto runPhase = [&](const std::string& name, const std::function<void(Clock::time_point end)>& attack) {
    const uint64_t lines_before = log.lines;
    const uint64_t behind_before = driver.statistics().reverse.robot_behind_episodes;
    const uint64_t late_before = robot.statistics().late_steps;
    const auto start = Clock::now();
    const auto end = start + phase;
    attack(end);
    std::this_thread::sleep_until(end);
    Result result;
    result.name = name;
    result.window = ages.between(start, Clock::now());
    result.log_lines = log.lines - lines_before;
    result.times_behind = driver.statistics().reverse.robot_behind_episodes - behind_before;
    result.late_robot_steps = robot.statistics().late_steps - late_before;
    result.state = robot.status().toString();
    results.push_back(result);
  };

  runPhase("baseline", [](Clock::time_point) {});
  runPhase("pendant pause", [&](Clock::time_point) {
    std::this_thread::sleep_for(500ms);
    robot.pause();
    std::this_thread::sleep_for(2s);
    robot.resume();
  });
  std::atomic<uint64_t> storm_calls{ 0 };
  std::atomic<uint64_t> storm_refused{ 0 };
  runPhase("service storm", [&](Clock::time_point end) {
    std::vector<std::thread> callers;
    for (int t = 0; t < 4; ++t)
    {
      callers.emplace_back([&] {
        while (Clock::now() < end)
        {
          if (!driver.stopMotion().ok())
          {
            ++storm_refused;
          }
          ++storm_calls;
          std::this_thread::sleep_for(1ms);
        }
      });
    }
    for (auto& caller : callers)
    {
      caller.join();
    }
  });
  double attacked_fetch = 0.0;
  bool attacked_fetched = false;
  runPhase("script sender", [&](Clock::time_point end) {
    std::vector<std::unique_ptr<RobotSocket>> tricklers;
    std::vector<std::unique_ptr<RobotSocket>> non_readers;
    const std::string request = "request_program\n";
    for (int i = 0; i < 16; ++i)
    {
      auto trickler = std::make_unique<RobotSocket>();
      if (trickler->connect("127.0.0.1", ports.script_sender_port, 2s))
      {
        tricklers.push_back(std::move(trickler));
      }
      auto non_reader = std::make_unique<RobotSocket>();
      if (non_reader->connect("127.0.0.1", ports.script_sender_port, 2s, nullptr, "", 4096))
      {
        non_reader->writeAll(reinterpret_cast<const uint8_t*>(request.data()), request.size());
        non_readers.push_back(std::move(non_reader));
      }
    }
    std::this_thread::sleep_for(500ms);
    attacked_fetched = fetchProgram(ports.script_sender_port, attacked_fetch);
    for (std::size_t byte = 0; Clock::now() + 1s < end; ++byte)
    {
      std::this_thread::sleep_for(1s);
      for (auto& trickler : tricklers)
      {
        trickler->writeAll(reinterpret_cast<const uint8_t*>(&request[byte % request.size()]), 1);
      }
    }
  });
  runPhase("reconnect flood", [&](Clock::time_point) {
    for (int i = 0; i < 1000; ++i)
    {
      for (const uint16_t port : { ports.reverse_port, ports.trajectory_port, ports.script_sender_port })
      {
        RobotSocket intruder;
        intruder.connect("127.0.0.1", port, 1s, nullptr, "127.0.0.2");
      }
    }
  });
  // With the stream still running, as before the attacks.
  std::this_thread::sleep_for(500ms);
  const ProcessFigures after = readProcess(::getpid());
  streaming = false;
  streamer.join();

  std::printf("%-16s %10s %10s %12s %12s %10s %12s %11s  %s\n", "phase", "frames/s", "busiest 1s", "oldest [ms]",
              ">50 ms old", "log lines", "robot behind", "late steps", "program");
  for (const Result& result : results)
  {
    std::printf("%-16s %10.1f %10zu %12.1f %12zu %10llu %12llu %11llu  %s\n", result.name.c_str(),
                static_cast<double>(result.window.frames) / result.window.seconds, result.window.busiest_second,
                result.window.oldest_ms, result.window.stale, static_cast<unsigned long long>(result.log_lines),
                static_cast<unsigned long long>(result.times_behind),
                static_cast<unsigned long long>(result.late_robot_steps), result.state.c_str());
  }
  std::printf("service storm: %llu stop calls, %llu refused (action queue full); program fetch %.3f s under the "
              "script-sender attack, %.3f s baseline\n",
              static_cast<unsigned long long>(storm_calls.load()),
              static_cast<unsigned long long>(storm_refused.load()), attacked_fetch, baseline_fetch);
  std::printf("process: descriptors %d -> %d, threads %d -> %d, resident %ld -> %ld kB\n", before.descriptors,
              after.descriptors, before.threads, after.threads, before.rss_kb, after.rss_kb);

  const Result& baseline = results.front();
  const double baseline_rate = static_cast<double>(baseline.window.frames) / baseline.window.seconds;
  verdict(ages.matched() && driver.statistics().reverse.server.accepted_connections == accepted_before,
          "the robot kept its connection through every phase (frame ages matched to sends)");
  for (const Result& result : results)
  {
    const double rate = static_cast<double>(result.window.frames) / result.window.seconds;
    const bool paused = result.name == "pendant pause";
    if (!paused)
    {
      verdict(rate > 0.9 * baseline_rate, result.name + ": the robot read " + std::to_string(static_cast<int>(rate)) +
                                              " frames/s (baseline " + std::to_string(static_cast<int>(baseline_rate)) +
                                              ")");
    }
    // A frame grows old only while it waits at a robot program that does not read (paused, or its own thread
    // stalled: the simulator's late steps), and at most max_frames_in_flight wait each time.
    verdict(result.window.stale <= core::DEFAULT_MAX_FRAMES_IN_FLIGHT * result.times_behind,
            result.name + ": " + std::to_string(result.window.stale) + " frames older than 50 ms read (oldest " +
                std::to_string(static_cast<int>(result.window.oldest_ms)) + " ms), at most " +
                std::to_string(core::DEFAULT_MAX_FRAMES_IN_FLIGHT) + " for each of the " +
                std::to_string(result.times_behind) + " times the robot fell behind");
    verdict(result.window.busiest_second <= 505, result.name + ": at most the control rate in any second (" +
                                                     std::to_string(result.window.busiest_second) + " frames)");
    verdict(result.log_lines <= static_cast<uint64_t>(4 * phase_seconds + 10),
            result.name + ": " + std::to_string(result.log_lines) + " WARN/ERROR lines in " +
                std::to_string(static_cast<int>(phase_seconds)) + " s (throttled)");
    verdict(result.state.rfind("RUNNING", 0) == 0, result.name + ": the program runs (" + result.state + ")");
  }
  verdict(baseline_fetched && attacked_fetched && attacked_fetch < baseline_fetch + 1.0,
          "the robot fetched its program under the script-sender attack within 1 s of the baseline");
  verdict(after.descriptors == before.descriptors && after.threads == before.threads,
          "no descriptor or thread left behind");
  verdict(after.rss_kb < before.rss_kb + 20 * 1024, "resident memory grew less than 20 MB");
  const core::ReverseInterfaceStatistics reverse = driver.statistics().reverse;
  std::printf("reverse interface: %llu frames held back for a robot behind, %llu times behind, most unread %u, %llu "
              "invalid read reports\n",
              static_cast<unsigned long long>(reverse.held_back_frames),
              static_cast<unsigned long long>(reverse.robot_behind_episodes), reverse.max_frames_in_flight_seen,
              static_cast<unsigned long long>(reverse.invalid_reports));
  verdict(reverse.robot_reports_reads && reverse.invalid_reports == 0,
          "the robot program reported every frame it read, and no report was out of step");
  verdict(refused_stream_commands == 0,
          "every streamed command was accepted (" + std::to_string(refused_stream_commands.load()) + " refused)");
  robot.stop();
  return failures == 0 ? 0 : 1;
}
