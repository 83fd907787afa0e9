// Benchmark node (bench/nodelet_cpu.launch): the CPU of the whole nodelet process, a manager with one driver loaded
// beside a bare manager in the same run, so what the driver adds is told from what any manager costs. Two phases:
//   idle       no robot: nothing connects, no RTDE interface answers (the driver's RTDE client retries), no goal;
//   streaming  this node is the robot: a simulated controller's RTDE interface sending a state every 2 ms (the driver
//              publishes joint_states), the robot program's reverse and trajectory sockets (every frame read), and a
//              JointState command at 500 Hz on joint_command (SERVOJ at 500 Hz).
// The trajectory action server is built where control_msgs is found; the node says whether it runs. CPU: utime +
// stime of each manager's process (all its threads) from /proc over the phase, in % of one core. Prints the table and
// the target (idle under 1 % of a core), writes "<phase> <driver %> <bare %>" lines to ~output for streaming_bench to
// print beside its core figure, and exits.

#include <ros/master.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../test/rostest/node_pid.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
#include "ur_reverse_interface/ros/command_mapping.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace
{
using namespace ur_reverse_interface;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using rostest_helpers::nodePid;

/// utime + stime of process @p pid (all its threads), s; -1 when it cannot be read.
double cpuSeconds(int pid)
{
  std::ifstream file("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!std::getline(file, stat))
  {
    return -1.0;
  }
  // The command name may hold spaces: the fields are counted after its closing parenthesis.
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  std::string field;
  unsigned long long utime = 0;
  unsigned long long stime = 0;
  for (int index = 3; fields >> field; ++index)
  {
    if (index == 14)
    {
      utime = std::stoull(field);
    }
    else if (index == 15)
    {
      stime = std::stoull(field);
      break;
    }
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

struct PhaseCpu
{
  double driver_percent = -1.0;
  double bare_percent = -1.0;
};

/// Both managers' CPU over @p seconds from now, in % of one core.
PhaseCpu measure(int driver_pid, int bare_pid, double seconds)
{
  const double driver_before = cpuSeconds(driver_pid);
  const double bare_before = cpuSeconds(bare_pid);
  const auto start = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  PhaseCpu cpu;
  cpu.driver_percent = 100.0 * (cpuSeconds(driver_pid) - driver_before) / elapsed;
  cpu.bare_percent = 100.0 * (cpuSeconds(bare_pid) - bare_before) / elapsed;
  return cpu;
}

int boundPort(const std::string& driver, const std::string& which)
{
  int port = 0;
  const auto deadline = Clock::now() + 30s;
  while (ros::ok() && Clock::now() < deadline && !(ros::param::get(driver + "/bound_ports/" + which, port) && port > 0))
  {
    std::this_thread::sleep_for(50ms);
  }
  return port;
}

bool topicExists(const std::string& name)
{
  ros::master::V_TopicInfo topics;
  ros::master::getTopics(topics);
  for (const ros::master::TopicInfo& topic : topics)
  {
    if (topic.name == name)
    {
      return true;
    }
  }
  return false;
}
}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "nodelet_cpu");
  ros::NodeHandle private_nh("~");
  const double seconds = private_nh.param<double>("seconds", 20.0);
  const int rtde_port = private_nh.param<int>("rtde_port", 30926);
  const std::string driver = private_nh.param<std::string>("driver", "/driver");
  const std::string output = private_nh.param<std::string>("output", "");
  ros::AsyncSpinner spinner(1);
  spinner.start();

  // The driver is up once its servers bound their ports.
  const int reverse_port = boundPort(driver, "reverse");
  const int trajectory_port = boundPort(driver, "trajectory");
  const int driver_pid = nodePid(private_nh.param<std::string>("driver_manager", "/driver_manager"));
  const int bare_pid = nodePid(private_nh.param<std::string>("bare_manager", "/bare_manager"));
  if (reverse_port <= 0 || trajectory_port <= 0 || driver_pid <= 0 || bare_pid <= 0)
  {
    std::fprintf(stderr, "nodelet_cpu: no driver (ports %d, %d) or no managers (pids %d, %d)\n", reverse_port,
                 trajectory_port, driver_pid, bare_pid);
    return 1;
  }
  const bool action_server = topicExists(driver + "/follow_joint_trajectory/status");
  std::this_thread::sleep_for(2s);  // past the load's own work
  const PhaseCpu idle = measure(driver_pid, bare_pid, seconds);

  // The robot.
  urscript_sim::RtdeServerConfig rtde_config;
  rtde_config.port = static_cast<uint16_t>(rtde_port);
  urscript_sim::RtdeServer rtde(rtde_config);
  std::atomic<bool> running{ true };
  std::thread controller([&] {
    urscript_sim::RobotSnapshot snapshot;
    snapshot.program = urscript_sim::ProgramState::RUNNING;
    auto next = Clock::now();
    while (running)
    {
      std::this_thread::sleep_until(next += 2ms);
      ++snapshot.step;
      snapshot.time = 0.002 * static_cast<double>(snapshot.step);
      rtde.publish(snapshot);
    }
  });
  robot_client::RobotSocket trajectory_socket;
  robot_client::RobotSocket reverse_socket;
  std::string error;
  if (!trajectory_socket.connect("127.0.0.1", static_cast<uint16_t>(trajectory_port), 2000ms, &error) ||
      !reverse_socket.connect("127.0.0.1", static_cast<uint16_t>(reverse_port), 2000ms, &error))
  {
    std::fprintf(stderr, "nodelet_cpu: cannot connect as the robot program: %s\n", error.c_str());
    running = false;
    controller.join();
    return 1;
  }
  std::atomic<uint64_t> frames{ 0 };
  std::thread reader([&] {
    core::ReverseFrame frame;
    while (running)
    {
      if (reverse_socket.readFrame(frame, 100ms) == robot_client::ReadResult::OK)
      {
        ++frames;
      }
    }
  });
  ros::NodeHandle nh;
  ros::Publisher commands = nh.advertise<sensor_msgs::JointState>(driver + "/joint_command", 10);
  std::atomic<uint64_t> joint_states{ 0 };
  ros::Subscriber states = nh.subscribe<sensor_msgs::JointState>(
      "/joint_states", 100, [&](const sensor_msgs::JointState::ConstPtr&) { ++joint_states; });
  std::thread commander([&] {
    sensor_msgs::JointState command;
    command.name = mapping::defaultJointNames();
    command.position = { 0.0, -1.57, 1.57, -1.57, -1.57, 0.0 };
    auto next = Clock::now();
    while (running)
    {
      std::this_thread::sleep_until(next += 2ms);
      command.header.stamp = ros::Time::now();
      commands.publish(command);
    }
  });
  // Until commands and states flow, then a settling second.
  const auto ready_by = Clock::now() + 30s;
  while (ros::ok() && Clock::now() < ready_by && (joint_states.load() < 500 || frames.load() < 500))
  {
    std::this_thread::sleep_for(100ms);
  }
  std::this_thread::sleep_for(1s);
  const uint64_t frames_before = frames;
  const uint64_t states_before = joint_states;
  const auto streaming_start = Clock::now();
  const PhaseCpu streaming = measure(driver_pid, bare_pid, seconds);
  const double streamed = std::chrono::duration<double>(Clock::now() - streaming_start).count();
  const double frame_rate = static_cast<double>(frames - frames_before) / streamed;
  const double state_rate = static_cast<double>(joint_states - states_before) / streamed;
  running = false;
  commander.join();
  reader.join();
  controller.join();

  std::printf("\n== the nodelet process's CPU: a manager with one driver beside a bare manager, same run ==\n");
  std::printf("trajectory action server: %s\n", action_server ? "built and advertised" : "not built (no control_msgs)");
  std::printf("%-44s %15s %13s %11s\n", "", "driver manager", "bare manager", "difference");
  std::printf("%-44s %13.2f %% %11.2f %% %9.2f %%\n", "idle (no robot, no goal)", idle.driver_percent,
              idle.bare_percent, idle.driver_percent - idle.bare_percent);
  std::printf("%-44s %13.2f %% %11.2f %% %9.2f %%\n", "streaming SERVOJ 500 Hz, RTDE 500 Hz", streaming.driver_percent,
              streaming.bare_percent, streaming.driver_percent - streaming.bare_percent);
  std::printf("   (%.0f frames/s read by the robot, %.0f joint_states/s received)\n", frame_rate, state_rate);
  const bool idle_target = idle.driver_percent >= 0.0 && idle.driver_percent < 1.0;
  std::printf("%s idle manager with the driver under 1 %% of a core\n", idle_target ? "PASS" : "FAIL");
  if (!output.empty())
  {
    std::ofstream file(output);
    file << "# phase driver_manager_percent bare_manager_percent\n";
    file << "idle " << idle.driver_percent << ' ' << idle.bare_percent << '\n';
    file << "streaming " << streaming.driver_percent << ' ' << streaming.bare_percent << '\n';
    file << "action_server " << (action_server ? 1 : 0) << '\n';
  }
  ros::shutdown();
  return idle_target ? 0 : 1;
}
