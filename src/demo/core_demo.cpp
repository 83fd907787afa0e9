// Core-level demo: a ReverseInterface server and a loopback "robot" that connects to it like the robot program does
// and prints every frame it receives. The PC side sends a few commands of each kind, one refused command, and
// finally STOPPED, which ends the robot's loop. Exits 0 when the robot received exactly what was sent.

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"

namespace uri = ur_reverse_interface::core;
namespace fake = ur_reverse_interface::robot_client;
using namespace std::chrono_literals;

namespace
{
std::mutex print_mutex;

void print(const std::string& line)
{
  std::lock_guard<std::mutex> lock(print_mutex);
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

std::string describeFrame(const uri::ReverseFrame& frame, const uri::ReverseFrameBytes& raw)
{
  uri::ControlMode mode = uri::ControlMode::UNINITIALIZED;
  const bool known = uri::controlModeFromWire(frame[uri::FRAME_CONTROL_MODE_INDEX], mode);
  char text[512];
  int length = std::snprintf(text, sizeof(text), "timeout=%4d ms  mode=%-9s  fields 1-6 =", frame[0],
                             known ? uri::toString(mode) : "UNKNOWN");
  for (std::size_t i = 1; i <= 6; ++i)
  {
    length += std::snprintf(text + length, sizeof(text) - length, " %11d", frame[i]);
  }
  std::string line(text);
  line += "\n           bytes:";
  for (std::size_t i = 0; i < raw.size(); ++i)
  {
    char hex[4];
    std::snprintf(hex, sizeof(hex), "%s%02x", i % 4 == 0 ? " " : "", raw[i]);
    line += hex;
  }
  return line;
}

/// The robot's side: reads whole frames, each with the timeout the previous frame announced, until STOPPED.
class DemoRobot
{
public:
  explicit DemoRobot(uint16_t port) : thread_([this, port] { run(port); })
  {
  }

  ~DemoRobot()
  {
    thread_.join();
  }

  /// Waits until the robot has read @p count frames in total, or its loop ended.
  bool waitForFrames(std::size_t count, std::chrono::milliseconds timeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return frames_.size() >= count || finished_; }) &&
           frames_.size() >= count;
  }

  std::vector<uri::ReverseFrame> frames()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_;
  }

private:
  void run(uint16_t port)
  {
    fake::RobotSocket socket;
    std::string error;
    if (!socket.connect("127.0.0.1", port, 2s, &error))
    {
      print("robot: cannot connect: " + error);
      finish();
      return;
    }
    print("robot: connected to the reverse socket on port " + std::to_string(port));
    // The robot program's first read blocks; the demo bounds it so a broken build cannot hang.
    std::chrono::milliseconds read_timeout = 5s;
    while (true)
    {
      uri::ReverseFrame frame;
      uri::ReverseFrameBytes raw;
      const fake::ReadResult result = socket.readFrame(frame, read_timeout, &raw);
      if (result != fake::ReadResult::OK)
      {
        print(std::string("robot: read ended: ") + fake::toString(result) + "; the real robot would stop the arm");
        break;
      }
      print("robot got: " + describeFrame(frame, raw));
      {
        std::lock_guard<std::mutex> lock(mutex_);
        frames_.push_back(frame);
      }
      changed_.notify_all();
      if (frame[uri::FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(uri::ControlMode::STOPPED))
      {
        print("robot: STOPPED received, leaving the control loop");
        break;
      }
      // 0 means a blocking read; the demo still bounds it.
      read_timeout = frame[0] == 0 ? 5s : std::chrono::milliseconds(frame[0]) + 1s;
    }
    finish();
  }

  void finish()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      finished_ = true;
    }
    changed_.notify_all();
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<uri::ReverseFrame> frames_;
  bool finished_ = false;
  std::thread thread_;
};

}  // namespace

int main()
{
  uri::ReverseInterfaceConfig config;
  config.port = 0;
  config.bind_address = "127.0.0.1";
  config.step_time = uri::E_SERIES_STEP_TIME;
  config.log_handler = [](uri::LogLevel level, const std::string& message) {
    print(std::string("    [pc ") + uri::toString(level) + "] " + message);
  };

  std::mutex state_mutex;
  std::condition_variable state_changed;
  bool program_running = false;
  uri::ReverseInterface reverse_interface(config, [&](bool running, const uri::ConnectionInfo&) {
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      program_running = running;
    }
    state_changed.notify_all();
  });
  print("pc: reverse interface listening on port " + std::to_string(reverse_interface.port()) +
        " (step time 2 ms, e-Series)");

  DemoRobot robot(reverse_interface.port());
  {
    std::unique_lock<std::mutex> lock(state_mutex);
    if (!state_changed.wait_for(lock, 5s, [&] { return program_running; }))
    {
      print("pc: the demo robot did not connect");
      return 1;
    }
  }

  std::size_t expected_frames = 0;
  bool all_ok = true;
  auto expect = [&](const std::string& what, const std::function<bool()>& write, bool should_be_written) {
    print("\npc sends: " + what);
    const bool written = write();
    if (!written)
    {
      print("pc: the write was refused; nothing was sent");
    }
    if (written != should_be_written)
    {
      print("pc: UNEXPECTED: the write " + std::string(written ? "succeeded" : "failed"));
      all_ok = false;
    }
    if (written)
    {
      ++expected_frames;
      if (!robot.waitForFrames(expected_frames, 2s))
      {
        print("pc: UNEXPECTED: the robot did not receive the frame");
        all_ok = false;
      }
    }
  };

  const uri::Vector6d joints{ 0.0, -1.5707963, 1.5707963, -1.5707963, -1.5707963, 0.0 };
  const uri::Vector6d joint_speeds{ 0.1, -0.1, 0.05, 0.0, 0.0, 0.2 };
  const uri::Vector6d twist{ 0.05, 0.0, -0.02, 0.0, 0.0, 0.1 };
  const uri::Vector6d pose{ 0.4, -0.1, 0.3, 3.1415926, 0.0, 0.0 };
  const uri::Vector6d bad{ 0.0, std::nan(""), 0.0, 0.0, 0.0, 0.0 };

  using uri::ControlMode;
  expect(
      "SERVOJ joint positions (rad), default 20 ms timeout",
      [&] { return reverse_interface.write(&joints, ControlMode::SERVOJ); }, true);
  expect(
      "SERVOJ with a 500 ms timeout (clamped to 200 ms)",
      [&] { return reverse_interface.write(&joints, ControlMode::SERVOJ, 500ms); }, true);
  expect(
      "SPEEDJ joint velocities (rad/s)", [&] { return reverse_interface.write(&joint_speeds, ControlMode::SPEEDJ); },
      true);
  expect(
      "SPEEDL twist (m/s, rad/s), 1 ms timeout (raised to the 2 ms step)",
      [&] { return reverse_interface.write(&twist, ControlMode::SPEEDL, 1ms); }, true);
  expect(
      "POSE [x y z rx ry rz] (m, rad)", [&] { return reverse_interface.write(&pose, ControlMode::POSE); }, true);
  expect(
      "SERVOJ with a NaN joint", [&] { return reverse_interface.write(&bad, ControlMode::SERVOJ); }, false);
  expect(
      "FORWARD START, 3 points follow on the trajectory socket",
      [&] { return reverse_interface.writeTrajectoryControlMessage(uri::TrajectoryControlMessage::START, 3); }, true);
  expect(
      "FORWARD NOOP keepalive",
      [&] { return reverse_interface.writeTrajectoryControlMessage(uri::TrajectoryControlMessage::NOOP); }, true);
  expect(
      "FORWARD CANCEL",
      [&] { return reverse_interface.writeTrajectoryControlMessage(uri::TrajectoryControlMessage::CANCEL); }, true);
  expect(
      "FREEDRIVE START",
      [&] { return reverse_interface.writeFreedriveControlMessage(uri::FreedriveControlMessage::START); }, true);
  expect(
      "FREEDRIVE NOOP keepalive",
      [&] { return reverse_interface.writeFreedriveControlMessage(uri::FreedriveControlMessage::NOOP); }, true);
  expect(
      "FREEDRIVE STOP",
      [&] { return reverse_interface.writeFreedriveControlMessage(uri::FreedriveControlMessage::STOP); }, true);
  expect(
      "IDLE, blocking read (timeout 0)",
      [&] { return reverse_interface.write(nullptr, ControlMode::IDLE, uri::BLOCKING_READ); }, true);
  expect(
      "STOPPED: the robot program leaves its loop",
      [&] { return reverse_interface.write(nullptr, ControlMode::STOPPED); }, true);

  const uri::ReverseInterfaceStatistics statistics = reverse_interface.statistics();
  const std::size_t received = robot.frames().size();
  print("\nsummary: frames sent " + std::to_string(statistics.frames_sent) + ", frames received by the robot " +
        std::to_string(received) + ", refused writes " + std::to_string(statistics.rejected_writes) +
        ", failed writes " + std::to_string(statistics.failed_writes));
  if (!all_ok || received != statistics.frames_sent || statistics.rejected_writes != 1)
  {
    print("demo: FAILED");
    return 1;
  }
  print("demo: OK");
  return 0;
}
