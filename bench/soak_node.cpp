// Soak benchmark (bench/run_soak.sh; not part of the tests): a driver streams at 500 Hz to a robot that reconnects
// every reconnect_period seconds for duration seconds. This node is both the motion source (JointState at the control
// rate) and the robot. After each connection it compares the frames the driver counted as sent (its diagnostics)
// with the frames the robot read, and at start and end it reads the driver process's memory, descriptors and threads
// from /proc. Prints a table and PASS/FAIL; exits 1 when a check fails.
//
// Parameters (private): driver (namespace, default /driver), driver_node (the process's node name, default
// /soak_manager), duration (600 s), reconnect_period (30 s), rate (500 Hz).

#include <arpa/inet.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <netinet/in.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sys/socket.h>
#include <unistd.h>
#include <xmlrpcpp/XmlRpc.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../test/rostest/node_pid.h"
#include "process_figures.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace
{
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace core = ur_reverse_interface::core;

using ur_reverse_interface::bench::ProcessFigures;
using ur_reverse_interface::bench::readProcess;
using ur_reverse_interface::rostest_helpers::nodePid;

/// The robot's two sockets; the reverse one read with blocking recv().
class Robot
{
public:
  bool connect(int trajectory_port, int reverse_port)
  {
    trajectory_ = connectTo(trajectory_port);
    reverse_ = connectTo(reverse_port);
    return trajectory_ >= 0 && reverse_ >= 0;
  }
  /// Reads frames until the driver closes the connection; counts them.
  void readUntilClosed()
  {
    uint8_t buffer[4096];
    std::size_t bytes = 0;
    ssize_t n = 0;
    while ((n = ::recv(reverse_, buffer, sizeof(buffer), 0)) > 0)
    {
      bytes += static_cast<std::size_t>(n);
    }
    frames_ = bytes / core::REVERSE_FRAME_BYTES;
    partial_bytes_ = bytes % core::REVERSE_FRAME_BYTES;
  }
  /// Says goodbye like a robot program that ends: no more writes. The driver then closes; the reader drains.
  void hangUp()
  {
    ::shutdown(reverse_, SHUT_WR);
    ::shutdown(trajectory_, SHUT_WR);
  }
  void close()
  {
    ::close(reverse_);
    ::close(trajectory_);
    reverse_ = trajectory_ = -1;
  }
  uint64_t frames() const
  {
    return frames_;
  }
  std::size_t partialBytes() const
  {
    return partial_bytes_;
  }

private:
  static int connectTo(int port)
  {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = htons(static_cast<uint16_t>(port));
    if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0)
    {
      if (fd >= 0)
      {
        ::close(fd);
      }
      return -1;
    }
    return fd;
  }
  int trajectory_ = -1;
  int reverse_ = -1;
  uint64_t frames_ = 0;
  std::size_t partial_bytes_ = 0;
};

/// The driver's cumulative "frames sent" from /diagnostics, with the time of the message it came from.
class SentCounter
{
public:
  explicit SentCounter(ros::NodeHandle& nh)
  {
    subscriber_ = nh.subscribe("/diagnostics", 10, &SentCounter::onDiagnostics, this);
  }
  /// Waits for a diagnostics message received after @p after; its frames-sent value, or -1.
  int64_t freshValue(Clock::time_point after, std::chrono::seconds timeout)
  {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline && ros::ok())
    {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (received_ > after)
        {
          return value_;
        }
      }
      std::this_thread::sleep_for(20ms);
    }
    return -1;
  }

private:
  void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& message)
  {
    for (const auto& status : message->status)
    {
      for (const auto& entry : status.values)
      {
        if (entry.key == "frames sent")
        {
          std::lock_guard<std::mutex> lock(mutex_);
          value_ = std::stoll(entry.value);
          received_ = Clock::now();
        }
      }
    }
  }
  ros::Subscriber subscriber_;
  std::mutex mutex_;
  int64_t value_ = -1;
  Clock::time_point received_{};
};

}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "soak");
  ros::NodeHandle nh;
  ros::NodeHandle private_nh("~");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const std::string driver = private_nh.param<std::string>("driver", "/driver");
  const std::string driver_node = private_nh.param<std::string>("driver_node", "/soak_manager");
  const double duration = private_nh.param<double>("duration", 600.0);
  const double reconnect_period = private_nh.param<double>("reconnect_period", 30.0);
  const double rate = private_nh.param<double>("rate", 500.0);

  int reverse_port = 0;
  int trajectory_port = 0;
  const auto port_deadline = Clock::now() + 30s;
  while (!(ros::param::get(driver + "/bound_ports/reverse", reverse_port) &&
           ros::param::get(driver + "/bound_ports/trajectory", trajectory_port)))
  {
    if (Clock::now() > port_deadline || !ros::ok())
    {
      std::fprintf(stderr, "soak: the driver %s published no bound_ports\n", driver.c_str());
      return 2;
    }
    std::this_thread::sleep_for(50ms);
  }
  const int pid = nodePid(driver_node);
  if (pid <= 0)
  {
    std::fprintf(stderr, "soak: cannot find the pid of %s\n", driver_node.c_str());
    return 2;
  }

  ros::Publisher publisher = nh.advertise<sensor_msgs::JointState>(driver + "/joint_command", 1);
  std::atomic<bool> publishing{ true };
  std::thread motion([&] {
    const std::vector<std::string> names = ur_reverse_interface::mapping::defaultJointNames();
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate));
    const auto start = Clock::now();
    auto next = start;
    while (publishing && ros::ok())
    {
      sensor_msgs::JointState message;
      message.name = names;
      const double t = std::chrono::duration<double>(Clock::now() - start).count();
      message.position = { 0.2 * std::sin(t), -1.0, 1.0, 0, 0.1 * std::cos(t), 0 };
      publisher.publish(message);
      next += period;
      std::this_thread::sleep_until(next);
    }
  });

  SentCounter sent_counter(nh);
  std::printf("soak: %.0f s at %.0f Hz, a reconnect every %.0f s; driver process %s (pid %d)\n", duration, rate,
              reconnect_period, driver_node.c_str(), pid);
  std::printf("%-5s %12s %12s %10s %8s\n", "conn", "sent", "received", "missing", "partial");
  std::fflush(stdout);
  int failures = 0;
  ProcessFigures start_figures;
  const auto soak_start = Clock::now();
  const auto soak_end =
      soak_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(duration));
  int connection = 0;
  while (Clock::now() < soak_end && ros::ok())
  {
    ++connection;
    const int64_t sent_before = sent_counter.freshValue(Clock::now(), 10s);
    if (connection == 1)
    {
      start_figures = readProcess(pid);  // no robot connected, the driver warmed up by its start
    }
    Robot robot;
    if (!robot.connect(trajectory_port, reverse_port))
    {
      std::printf("%-5d connect failed\n", connection);
      ++failures;
      break;
    }
    std::thread reader([&] { robot.readUntilClosed(); });
    const auto connected_until = std::min(
        soak_end,
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(reconnect_period)));
    std::this_thread::sleep_until(connected_until);
    robot.hangUp();
    reader.join();
    robot.close();
    const int64_t sent_after = sent_counter.freshValue(Clock::now() + 100ms, 10s);
    const int64_t sent = sent_before >= 0 && sent_after >= 0 ? sent_after - sent_before : -1;
    const int64_t missing = sent >= 0 ? sent - static_cast<int64_t>(robot.frames()) : -1;
    std::printf("%-5d %12ld %12lu %10ld %8zu\n", connection, static_cast<long>(sent),
                static_cast<unsigned long>(robot.frames()), static_cast<long>(missing), robot.partialBytes());
    std::fflush(stdout);
    const double expected = rate * reconnect_period;
    if (sent < 0 || missing != 0 || robot.partialBytes() != 0 ||
        (Clock::now() < soak_end && static_cast<double>(robot.frames()) < 0.9 * expected))
    {
      ++failures;
    }
  }
  publishing = false;
  motion.join();
  const ProcessFigures end_figures = readProcess(pid);

  std::printf("\ndriver process     %12s %12s\n", "start", "end");
  std::printf("resident memory kB %12ld %12ld\n", start_figures.rss_kb, end_figures.rss_kb);
  std::printf("descriptors        %12d %12d\n", start_figures.descriptors, end_figures.descriptors);
  std::printf("threads            %12d %12d\n", start_figures.threads, end_figures.threads);
  const bool memory_ok = end_figures.rss_kb >= 0 && end_figures.rss_kb - start_figures.rss_kb <= 4096;
  const bool descriptors_ok = end_figures.descriptors == start_figures.descriptors;
  const bool threads_ok = end_figures.threads == start_figures.threads;
  std::printf("\n%s every connection: frames sent = frames received, none partial\n", failures == 0 ? "PASS" : "FAIL");
  std::printf("%s resident memory grew by at most 4 MB\n", memory_ok ? "PASS" : "FAIL");
  std::printf("%s descriptor count unchanged\n", descriptors_ok ? "PASS" : "FAIL");
  std::printf("%s thread count unchanged\n", threads_ok ? "PASS" : "FAIL");
  spinner.stop();
  ros::shutdown();
  return failures == 0 && memory_ok && descriptors_ok && threads_ok ? 0 : 1;
}
