// Benchmark (not a test): does the streaming loop keep one setpoint per robot step, with no backlog, when the robot's
// clock is not the PC's? The URScript simulator runs the served program in real time with a clock that runs
// --clock-ppm slower than the PC's (a real robot's crystal is off by tens of ppm) and serves RTDE from its arm; a
// core::Driver reads it and streams SERVOJ setpoints that a publisher renews every 2 ms. Two designs, each on a fresh
// cell, in the same run:
//   robot-paced: each RTDE state moves the loop's regular cycle onto the robot's step (the driver's design);
//   PC clock:    the same driver with pace_streaming off (the baseline).
// Per design: robot steps, frames sent and read per step, steps in which the robot read no new frame, the frames
// waiting unread at the robot (the most seen, and once a minute), frames held back for a robot behind.
// Targets (PASS/FAIL, exit status 1 on FAIL): robot-paced sends one frame per robot step (within 0.1 % of the steps),
// has at most 3 frames unread at the robot in a sample taken once a minute (one on its way, one whose read report is
// on its way back, one new-input frame: no backlog), and leaves no more steps without a new frame than the PC clock.
// Usage: robot_pacing_bench [--seconds S] (per design, default 600) [--clock-ppm P] (default 100)
//        [--step-ms M] (the robot's step: 2 e-Series, the default, or 8 CB3)

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace
{
using namespace ur_reverse_interface;
namespace sim = ur_reverse_interface::urscript_sim;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Figures
{
  uint64_t robot_steps = 0;
  uint64_t frames_sent = 0;
  uint64_t frames_read = 0;
  uint64_t steps_without_new_frame = 0;
  uint32_t most_unread = 0;
  uint64_t held_back = 0;
  uint64_t late_robot_steps = 0;
  bool paced = false;
  std::vector<uint32_t> unread_each_minute;
  std::string end_state;
};

Figures measure(bool pace, double seconds, double clock_ppm, int step_ms)
{
  sim::RtdeServerConfig rtde_config;
  rtde_config.port = 0;
  rtde_config.step_time = step_ms / 1000.0;
  rtde_config.version_major = step_ms < 8 ? 5 : 3;
  sim::RtdeServer rtde(rtde_config);

  std::atomic<bool> measuring{ false };
  std::atomic<uint64_t> reads{ 0 };
  std::atomic<uint64_t> starved{ 0 };
  std::atomic<uint64_t> last_read_step{ 0 };
  sim::ControllerConfig config;
  config.step_time = step_ms / 1000.0;
  config.real_time_per_step = config.step_time * (1.0 + clock_ppm * 1e-6);
  sim::ControllerCallbacks callbacks;
  callbacks.on_robot_state = [&](const sim::RobotSnapshot& snapshot) { rtde.publish(snapshot); };
  callbacks.on_socket_read = [&](const std::string& socket, const std::vector<int32_t>& values, uint64_t step) {
    if (socket != "reverse_socket" || values.size() != 8 || !measuring)
    {
      return;
    }
    ++reads;
    const uint64_t previous = last_read_step.exchange(step);
    if (previous != 0 && step > previous + 1)
    {
      starved += step - previous - 1;
    }
  };
  sim::Controller controller(config, callbacks);
  controller.runClock();

  core::DriverConfig driver_config;
  driver_config.step_time = std::chrono::milliseconds(step_ms);
  driver_config.bind_address = "127.0.0.1";
  if (!core::loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, driver_config.program_template).ok())
  {
    throw std::runtime_error("cannot read " ROBOT_PROGRAM_PATH);
  }
  driver_config.log_handler = [](core::LogLevel level, const std::string& message) {
    if (level >= core::LogLevel::ERROR)
    {
      std::fprintf(stderr, "[pc] %s\n", message.c_str());
    }
  };
  core::Driver driver(driver_config);
  core::DriverSettings settings = core::DriverSettings::onLoopback(driver_config.step_time);
  settings.robot_ip = "127.0.0.1";
  settings.robot_state.enabled = true;
  settings.robot_state.port = rtde.port();
  settings.robot_state.pace_streaming = pace;
  // The longest read timeout: on a shared machine a 20 ms stall of the PC halts the program with the shipped one,
  // which ends the measurement; this benchmark is about the frames per step, not the PC's deadline.
  settings.streaming.robot_receive_timeout = core::MAX_REALTIME_READ_TIMEOUT;
  if (!driver.configure(settings).ok())
  {
    throw std::runtime_error("the driver did not start");
  }
  std::string program;
  std::string error;
  if (!sim::requestProgram("127.0.0.1", driver.statistics().script_sender_port, 5s, 200ms, program, error))
  {
    throw std::runtime_error("cannot fetch the program: " + error);
  }
  std::vector<sim::Diagnostic> diagnostics;
  if (!controller.load(program, "served program", diagnostics) || !controller.start())
  {
    throw std::runtime_error("the simulator refuses the program");
  }
  const auto connected_by = Clock::now() + 5s;
  while (!(driver.trajectoryConnected() && driver.robotState()) && Clock::now() < connected_by)
  {
    std::this_thread::sleep_for(5ms);
  }
  if (!driver.trajectoryConnected())
  {
    throw std::runtime_error("the program did not connect: " + controller.status().toString());
  }

  const sim::JointVector start = controller.armState().positions;
  core::Vector6d q{};
  for (std::size_t i = 0; i < 6; ++i)
  {
    q[i] = start[i];
  }
  // Settle on a stream first, then count.
  auto next = Clock::now();
  const auto command = [&](double t) {
    core::Vector6d target = q;
    target[0] += 0.05 * std::sin(2.0 * M_PI * 0.2 * t);
    (void)driver.setRealtimeCommand(core::ControlMode::SERVOJ, target);
  };
  const auto begin = Clock::now();
  for (; Clock::now() < begin + 1s; next += 2ms)
  {
    std::this_thread::sleep_until(next);
    command(std::chrono::duration<double>(Clock::now() - begin).count());
  }
  Figures figures;
  const core::DriverStatistics before = driver.statistics();
  const uint64_t steps_before = controller.stepCount();
  const uint64_t late_before = controller.statistics().late_steps;
  measuring = true;
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  auto next_minute = Clock::now() + 60s;
  while (Clock::now() < end)
  {
    std::this_thread::sleep_until(next);
    next += 2ms;
    command(std::chrono::duration<double>(Clock::now() - begin).count());
    if (Clock::now() >= next_minute)
    {
      next_minute += 60s;
      figures.unread_each_minute.push_back(driver.statistics().reverse.frames_in_flight);
    }
  }
  measuring = false;
  const core::DriverStatistics after = driver.statistics();
  figures.robot_steps = controller.stepCount() - steps_before;
  figures.frames_sent = after.reverse.frames_sent - before.reverse.frames_sent;
  figures.frames_read = reads;
  figures.steps_without_new_frame = starved;
  figures.most_unread = after.reverse.max_frames_in_flight_seen;
  figures.held_back = after.reverse.held_back_frames - before.reverse.held_back_frames;
  figures.late_robot_steps = controller.statistics().late_steps - late_before;
  figures.paced = after.robot_paced;
  figures.end_state = sim::toString(controller.status().state);
  if (controller.status().state != sim::ProgramState::RUNNING)
  {
    const std::vector<std::string> messages = controller.messages();
    for (std::size_t i = messages.size() > 10 ? messages.size() - 10 : 0; i < messages.size(); ++i)
    {
      std::fprintf(stderr, "[robot] %s\n", messages[i].c_str());
    }
    std::fprintf(stderr, "[robot] %s\n", controller.status().toString().c_str());
  }
  controller.stop();
  return figures;
}

void print(const char* name, const Figures& f)
{
  const double steps = static_cast<double>(std::max<uint64_t>(1, f.robot_steps));
  std::printf("  %-12s %9llu %9llu %8.4f %9llu %10llu %7u %9llu %6llu  %s%s\n", name,
              static_cast<unsigned long long>(f.robot_steps), static_cast<unsigned long long>(f.frames_sent),
              static_cast<double>(f.frames_sent) / steps, static_cast<unsigned long long>(f.frames_read),
              static_cast<unsigned long long>(f.steps_without_new_frame), f.most_unread,
              static_cast<unsigned long long>(f.held_back), static_cast<unsigned long long>(f.late_robot_steps),
              f.end_state.c_str(), f.paced ? ", paced" : "");
  std::printf("  %-12s frames unread at the robot, once a minute:", "");
  for (uint32_t unread : f.unread_each_minute)
  {
    std::printf(" %u", unread);
  }
  std::printf("\n");
}
}  // namespace

int main(int argc, char** argv)
{
  double seconds = 600.0;
  double clock_ppm = 100.0;
  int step_ms = 2;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    if (std::strcmp(argv[i], "--seconds") == 0)
    {
      seconds = std::atof(argv[i + 1]);
    }
    else if (std::strcmp(argv[i], "--clock-ppm") == 0)
    {
      clock_ppm = std::atof(argv[i + 1]);
    }
    else if (std::strcmp(argv[i], "--step-ms") == 0)
    {
      step_ms = std::atoi(argv[i + 1]);
    }
  }
  if (step_ms != 2 && step_ms != 8)
  {
    std::fprintf(stderr, "robot_pacing_bench: --step-ms is 2 (e-Series) or 8 (CB3)\n");
    return 2;
  }
  std::printf("Robot-paced streaming against the PC clock: %s (%d ms), the robot's clock %.0f ppm slow, %.0f s "
              "per design, SERVOJ renewed every 2 ms\n\n",
              step_ms == 2 ? "e-Series" : "CB3", step_ms, clock_ppm, seconds);
  const Figures paced = measure(true, seconds, clock_ppm, step_ms);
  const Figures clock = measure(false, seconds, clock_ppm, step_ms);
  std::printf("  design       robot steps frames sent per step frames read no new frame unread held back late\n");
  print("robot-paced", paced);
  print("PC clock", clock);
  const double excess = std::fabs(static_cast<double>(paced.frames_sent) - static_cast<double>(paced.robot_steps));
  const bool one_per_step = excess <= 0.001 * static_cast<double>(paced.robot_steps);
  // Unread: frames sent and not yet reported read. One on its way to the robot, one whose read report is on its way
  // back and one new-input frame make 3 without any backlog; a backlog grows beyond.
  // The most seen includes the machine's own stalls (late robot steps); a backlog shows in the samples taken once a
  // minute, which must all stay within 3.
  bool no_backlog = !paced.unread_each_minute.empty() || seconds < 60.0;
  for (uint32_t unread : paced.unread_each_minute)
  {
    no_backlog = no_backlog && unread <= 3;
  }
  const bool fewer_missed = paced.steps_without_new_frame <= clock.steps_without_new_frame;
  std::printf("\n%s robot-paced: %.0f frames off one per step (at most %.0f)\n", one_per_step ? "PASS" : "FAIL", excess,
              0.001 * static_cast<double>(paced.robot_steps));
  std::printf(
      "%s robot-paced: at most 3 frames unread at the robot in every minute's sample (no backlog; the most seen "
      "at any moment: %u)\n",
      no_backlog ? "PASS" : "FAIL", paced.most_unread);
  std::printf("%s robot-paced: %llu steps without a new frame, the PC clock %llu\n", fewer_missed ? "PASS" : "FAIL",
              static_cast<unsigned long long>(paced.steps_without_new_frame),
              static_cast<unsigned long long>(clock.steps_without_new_frame));
  const bool ran_through = paced.end_state == "RUNNING";
  std::printf("%s robot-paced: the program ran to the end (%s)\n", ran_through ? "PASS" : "FAIL",
              paced.end_state.c_str());
  return one_per_step && no_backlog && fewer_missed && ran_through ? 0 : 1;
}
