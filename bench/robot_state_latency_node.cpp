// Benchmark node (bench/robot_state.launch): RTDE package -> joint_states latency of the driver nodelet. This node is
// the robot: a simulated controller's RTDE interface fed by a thread that makes one state every 2 ms, the number of
// each state in its first joint position (1 urad per state) and its making time kept. The driver nodelet (robot_ip
// 127.0.0.1, rtde_port of this node) reads it and publishes joint_states, which this node receives over TCPROS. The
// floor, in the same run: a bare core::RtdeClient in this node reading the same states (the RTDE hop alone). Prints
// p50/p99 of both and the targets (PASS/FAIL): the driver's p50 within the floor's + 300 us, its p99 within the
// floor's + 1 ms (a publish and a TCPROS hop on a shared machine). Writes the lines to ~output and exits.

#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/transport/rtde_client.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace
{
using namespace ur_reverse_interface;
using Clock = std::chrono::steady_clock;

constexpr double STATE_NUMBER_STEP = 1e-6;

int64_t nowNs()
{
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

double percentile(std::vector<double> values, double p)
{
  if (values.empty())
  {
    return NAN;
  }
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<std::size_t>(p * static_cast<double>(values.size())))];
}
}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "robot_state_latency");
  ros::NodeHandle private_nh("~");
  const int samples = private_nh.param<int>("samples", 10000);
  const int port = private_nh.param<int>("rtde_port", 30924);
  const std::string output = private_nh.param<std::string>("output", "");

  urscript_sim::RtdeServerConfig server_config;
  server_config.port = static_cast<uint16_t>(port);
  urscript_sim::RtdeServer server(server_config);

  const std::size_t capacity = static_cast<std::size_t>(samples) + 2000;
  std::vector<std::atomic<int64_t>> made_ns(capacity);
  std::mutex mutex;
  std::vector<double> driver_us;
  std::vector<double> floor_us;
  std::atomic<bool> measuring{ false };
  const auto numberOf = [&](double position) {
    return static_cast<int64_t>(std::llround(position / STATE_NUMBER_STEP));
  };
  const auto record = [&](double position, std::vector<double>& into) {
    const int64_t received = nowNs();
    const int64_t number = numberOf(position);
    if (!measuring || number <= 0 || static_cast<std::size_t>(number) >= capacity || made_ns[number] == 0)
    {
      return;
    }
    std::lock_guard<std::mutex> lock(mutex);
    into.push_back(static_cast<double>(received - made_ns[number]) / 1000.0);
  };

  ros::NodeHandle nh;
  ros::Subscriber joint_states = nh.subscribe<sensor_msgs::JointState>(
      "/joint_states", 1000,
      [&](const sensor_msgs::JointState::ConstPtr& message) {
        if (!message->position.empty())
        {
          record(message->position[0], driver_us);
        }
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::AsyncSpinner spinner(1);
  spinner.start();

  core::RtdeClientConfig client_config;
  client_config.robot_ip = "127.0.0.1";
  client_config.port = server.port();
  client_config.log_handler = [](core::LogLevel, const std::string&) {};
  core::RtdeClient::Callbacks callbacks;
  callbacks.on_state = [&](const core::rtde::RobotState& state) { record(state.actual_q[0], floor_us); };
  core::RtdeClient floor_client(client_config, callbacks);

  // The robot: one state every 2 ms on an absolute schedule.
  urscript_sim::RobotSnapshot snapshot;
  snapshot.program = urscript_sim::ProgramState::RUNNING;
  int64_t number = 0;
  auto next = Clock::now();
  const auto step = std::chrono::microseconds(2000);
  const auto publishOne = [&] {
    ++number;
    snapshot.step = static_cast<uint64_t>(number);
    snapshot.time = 0.002 * static_cast<double>(number);
    snapshot.arm.positions[0] = STATE_NUMBER_STEP * static_cast<double>(number);
    snapshot.arm.measured_positions[0] = snapshot.arm.positions[0];  // what RTDE's actual_q reports
    if (static_cast<std::size_t>(number) < capacity)
    {
      made_ns[number] = nowNs();
    }
    server.publish(snapshot);
  };
  // Until the driver and the floor stream (at most 30 s), then the measured states.
  const auto ready_by = Clock::now() + std::chrono::seconds(30);
  while (ros::ok() && Clock::now() < ready_by &&
         !(floor_client.isStreaming() && joint_states.getNumPublishers() > 0 &&
           server.statistics().streaming_clients >= 2))
  {
    std::this_thread::sleep_until(next += step);
    publishOne();
  }
  for (int i = 0; i < 500 && ros::ok(); ++i)
  {
    std::this_thread::sleep_until(next += step);
    publishOne();
  }
  measuring = true;
  for (int i = 0; i < samples && ros::ok() && static_cast<std::size_t>(number) + 1 < capacity; ++i)
  {
    std::this_thread::sleep_until(next += step);
    publishOne();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  measuring = false;

  std::lock_guard<std::mutex> lock(mutex);
  const double floor_p50 = percentile(floor_us, 0.5);
  const double floor_p99 = percentile(floor_us, 0.99);
  const double driver_p50 = percentile(driver_us, 0.5);
  const double driver_p99 = percentile(driver_us, 0.99);
  std::ostringstream lines;
  char line[256];
  std::snprintf(line, sizeof line, "RTDE state -> received, %d states at 500 Hz (us):\n", samples);
  lines << line;
  std::snprintf(line, sizeof line, "  %-34s %8s %8s %8s\n", "", "p50", "p99", "received");
  lines << line;
  std::snprintf(line, sizeof line, "  %-34s %8.0f %8.0f %8zu\n", "floor: a bare RTDE client", floor_p50, floor_p99,
                floor_us.size());
  lines << line;
  std::snprintf(line, sizeof line, "  %-34s %8.0f %8.0f %8zu\n", "driver: joint_states over TCPROS", driver_p50,
                driver_p99, driver_us.size());
  lines << line;
  const bool complete = driver_us.size() >= static_cast<std::size_t>(samples) * 99 / 100;
  const bool p50_ok = complete && driver_p50 <= floor_p50 + 300.0;
  const bool p99_ok = complete && driver_p99 <= floor_p99 + 1000.0;
  std::snprintf(line, sizeof line, "%s joint_states p50 %.0f us vs floor p50 + 300 us = %.0f us%s\n",
                p50_ok ? "PASS" : "FAIL", driver_p50, floor_p50 + 300.0, complete ? "" : " (states missing)");
  lines << line;
  std::snprintf(line, sizeof line, "%s joint_states p99 %.0f us vs floor p99 + 1000 us = %.0f us\n",
                p99_ok ? "PASS" : "FAIL", driver_p99, floor_p99 + 1000.0);
  lines << line;
  std::fputs(lines.str().c_str(), stdout);
  if (!output.empty())
  {
    std::ofstream(output) << lines.str();
  }
  spinner.stop();
  ros::shutdown();
  return p50_ok && p99_ok ? 0 : 1;
}
