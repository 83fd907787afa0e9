#include "latency_probe.h"

#include <sensor_msgs/JointState.h>

#include <algorithm>
#include <boost/make_shared.hpp>
#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include "ur_reverse_interface/core/protocol.h"
#include "ur_reverse_interface/fake_robot/robot_socket.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace bench
{
namespace
{
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

bool waitFor(const std::function<bool()>& condition, std::chrono::seconds timeout, const std::atomic<bool>& stop)
{
  const auto deadline = Clock::now() + timeout;
  while (!condition())
  {
    if (Clock::now() > deadline || stop || !ros::ok())
    {
      return false;
    }
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

}  // namespace

LatencyProbeOptions readLatencyProbeOptions(const ros::NodeHandle& private_nh)
{
  LatencyProbeOptions options;
  private_nh.param<std::string>("driver", options.driver, options.driver);
  private_nh.param<int>("samples", options.samples, options.samples);
  private_nh.param<double>("rate", options.rate, options.rate);
  private_nh.param<std::string>("output", options.output, options.output);
  private_nh.param<std::string>("wait_for_param", options.wait_for_param, "");
  private_nh.param<std::string>("done_param", options.done_param, "");
  return options;
}

bool runLatencyProbe(ros::NodeHandle& nh, const LatencyProbeOptions& options, const std::atomic<bool>& stop,
                     LatencySummary& summary, std::string& error)
{
  if (options.samples <= 0 || options.samples > 1000000 || !(options.rate > 0 && options.rate <= 1000))
  {
    error = "samples must be in [1, 1e6] and rate in (0, 1000] Hz";
    return false;
  }
  if (!options.wait_for_param.empty() &&
      !waitFor([&] { return ros::param::param<bool>(options.wait_for_param, false); }, 600s, stop))
  {
    error = "gave up waiting for " + options.wait_for_param;
    return false;
  }
  int reverse_port = 0;
  int trajectory_port = 0;
  if (!waitFor(
          [&] {
            return ros::param::get(options.driver + "/bound_ports/reverse", reverse_port) &&
                   ros::param::get(options.driver + "/bound_ports/trajectory", trajectory_port);
          },
          30s, stop))
  {
    error = "the driver " + options.driver + " published no bound_ports within 30 s";
    return false;
  }

  fake_robot::RobotSocket trajectory;
  fake_robot::RobotSocket reverse;
  if (!trajectory.connect("127.0.0.1", static_cast<uint16_t>(trajectory_port), 2s, &error) ||
      !reverse.connect("127.0.0.1", static_cast<uint16_t>(reverse_port), 2s, &error))
  {
    return false;
  }
  ros::Publisher publisher = nh.advertise<sensor_msgs::JointState>(options.driver + "/joint_command", 1);
  core::ReverseFrame first;
  if (reverse.readFrame(first, 2000ms) != fake_robot::ReadResult::OK ||
      !waitFor([&] { return publisher.getNumSubscribers() > 0; }, 10s, stop))
  {
    error = "the driver neither sent a keepalive nor subscribed to joint_command";
    return false;
  }

  const std::size_t count = static_cast<std::size_t>(options.samples);
  std::vector<Clock::time_point> published(count + 1);
  std::vector<Clock::time_point> received(count + 1);
  std::atomic<bool> reading{ true };
  std::thread reader([&] {
    while (reading)
    {
      core::ReverseFrame frame;
      const fake_robot::ReadResult result = reverse.readFrame(frame, 200ms);
      if (result == fake_robot::ReadResult::TIMED_OUT)
      {
        continue;
      }
      if (result != fake_robot::ReadResult::OK)
      {
        return;
      }
      const auto now = Clock::now();
      // Joint 1 carries the command's number; repeats of a setpoint carry it again and are not counted.
      const int32_t number = frame[1];
      if (frame[7] == static_cast<int32_t>(core::ControlMode::SERVOJ) && number > 0 &&
          static_cast<std::size_t>(number) <= count && received[number] == Clock::time_point{})
      {
        received[number] = now;
      }
    }
  });

  const std::vector<std::string> names = mapping::defaultJointNames();
  const auto interval = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / options.rate));
  const auto start = Clock::now();
  std::size_t sent = 0;
  for (std::size_t number = 1; number <= count && !stop && ros::ok(); ++number)
  {
    auto message = boost::make_shared<sensor_msgs::JointState>();
    message->name = names;
    message->position = { static_cast<double>(number) / core::MULT_JOINTSTATE, 0, 0, 0, 0, 0 };
    published[number] = Clock::now();
    publisher.publish(sensor_msgs::JointState::ConstPtr(message));
    sent = number;
    std::this_thread::sleep_until(start + static_cast<int64_t>(number) * interval);
  }
  std::this_thread::sleep_for(200ms);
  reading = false;
  reader.join();
  reverse.close();
  trajectory.close();

  std::vector<int64_t> latencies;
  std::ofstream file;
  if (!options.output.empty())
  {
    file.open(options.output);
    if (!file)
    {
      error = "cannot write " + options.output;
      return false;
    }
  }
  summary = LatencySummary{};
  for (std::size_t number = 1; number <= sent; ++number)
  {
    if (received[number] == Clock::time_point{})
    {
      ++summary.missing;
      file << -1 << "\n";
      continue;
    }
    const int64_t latency =
        std::chrono::duration_cast<std::chrono::nanoseconds>(received[number] - published[number]).count();
    latencies.push_back(latency);
    file << latency << "\n";
  }
  summary.measured = static_cast<int>(latencies.size());
  if (!latencies.empty())
  {
    std::sort(latencies.begin(), latencies.end());
    auto at = [&](double fraction) {
      return static_cast<double>(
                 latencies[std::min(latencies.size() - 1, static_cast<std::size_t>(fraction * latencies.size()))]) /
             1000.0;
    };
    summary.p50 = at(0.5);
    summary.p99 = at(0.99);
    summary.p999 = at(0.999);
    summary.max = static_cast<double>(latencies.back()) / 1000.0;
  }
  if (!options.done_param.empty())
  {
    ros::param::set(options.done_param, true);
  }
  return true;
}

}  // namespace bench
}  // namespace ur_reverse_interface
