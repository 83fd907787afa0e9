#include "latency_probe.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sensor_msgs/JointState.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <boost/make_shared.hpp>
#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"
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

/// Blocking recv() until @p size bytes are in; false when the connection ended. The floor's reader and the
/// robot's reader both read this way, so that they differ in nothing but what is behind the socket.
bool receiveAll(int fd, uint8_t* data, std::size_t size)
{
  std::size_t got = 0;
  while (got < size)
  {
    const ssize_t n = ::recv(fd, data + got, size - got, 0);
    if (n <= 0)
    {
      return false;
    }
    got += static_cast<std::size_t>(n);
  }
  return true;
}

/// The floor: a bare blocking loopback TCP connection, 32 bytes written and read by a blocking reader thread.
class BareSocketPair
{
public:
  BareSocketPair()
  {
    const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t length = sizeof(address);
    ::bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof(address));
    ::listen(listener, 1);
    ::getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length);
    writer_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int one = 1;
    ::setsockopt(writer_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    ok_ = ::connect(writer_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
    reader_ = ::accept(listener, nullptr, nullptr);
    ::close(listener);
    ok_ = ok_ && reader_ >= 0;
  }
  ~BareSocketPair()
  {
    ::close(writer_);
    ::close(reader_);
  }
  bool ok() const
  {
    return ok_;
  }
  bool write()
  {
    const uint8_t frame[core::REVERSE_FRAME_BYTES] = {};
    return ::send(writer_, frame, sizeof(frame), MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof(frame));
  }
  /// Blocks until a whole frame is read; false when the connection ended.
  bool read()
  {
    uint8_t frame[core::REVERSE_FRAME_BYTES];
    return receiveAll(reader_, frame, sizeof(frame));
  }
  void shutdownReader()
  {
    ::shutdown(writer_, SHUT_RDWR);
  }

private:
  int writer_ = -1;
  int reader_ = -1;
  bool ok_ = false;
};

/// The robot's reverse socket, read with plain blocking recv() exactly like the floor's reader.
class BlockingRobotSocket
{
public:
  bool connect(uint16_t port)
  {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = htons(port);
    return fd_ >= 0 && ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  }
  ~BlockingRobotSocket()
  {
    close();
  }
  /// Blocks until a whole frame is read; false when the connection ended.
  bool readFrame(core::ReverseFrame& frame)
  {
    core::ReverseFrameBytes bytes;
    if (!receiveAll(fd_, bytes.data(), bytes.size()))
    {
      return false;
    }
    frame = core::decodeReverseFrame(bytes);
    return true;
  }
  /// Ends a blocked readFrame() on another thread.
  void shutdown()
  {
    ::shutdown(fd_, SHUT_RDWR);
  }
  void close()
  {
    if (fd_ >= 0)
    {
      ::close(fd_);
      fd_ = -1;
    }
  }

private:
  int fd_ = -1;
};

LatencySummary summarize(std::vector<int64_t> latencies, int missing)
{
  LatencySummary summary;
  summary.missing = missing;
  summary.measured = static_cast<int>(latencies.size());
  if (latencies.empty())
  {
    return summary;
  }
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
  return summary;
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
                     LatencySummary& summary, LatencySummary& floor, std::string& error)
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

  robot_client::RobotSocket trajectory;
  BlockingRobotSocket reverse;
  if (!trajectory.connect("127.0.0.1", static_cast<uint16_t>(trajectory_port), 2s, &error))
  {
    return false;
  }
  if (!reverse.connect(static_cast<uint16_t>(reverse_port)))
  {
    error = "cannot connect to the reverse port " + std::to_string(reverse_port);
    return false;
  }
  ros::Publisher publisher = nh.advertise<sensor_msgs::JointState>(options.driver + "/joint_command", 1);
  core::ReverseFrame first;
  if (!reverse.readFrame(first) || !waitFor([&] { return publisher.getNumSubscribers() > 0; }, 10s, stop))
  {
    error = "the driver neither sent a keepalive nor subscribed to joint_command";
    return false;
  }

  const std::size_t count = static_cast<std::size_t>(options.samples);
  std::vector<Clock::time_point> published(count + 1);
  std::vector<Clock::time_point> received(count + 1);
  std::thread reader([&] {
    core::ReverseFrame frame;
    while (reverse.readFrame(frame))
    {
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

  // The floor is measured in the same run, interleaved: a bare socket frame half-way between two commands.
  BareSocketPair bare;
  if (!bare.ok())
  {
    error = "cannot open the bare loopback socket for the floor";
    reverse.shutdown();
    reader.join();
    return false;
  }
  std::vector<Clock::time_point> bare_written(count + 1);
  std::vector<Clock::time_point> bare_read(count + 1);
  std::atomic<std::size_t> bare_index{ 0 };
  std::thread bare_reader([&] {
    while (bare.read())
    {
      const std::size_t index = bare_index;
      if (index > 0 && index <= count)
      {
        bare_read[index] = Clock::now();
      }
    }
  });

  const std::vector<std::string> names = mapping::defaultJointNames();
  const auto interval = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / options.rate));
  Clock::time_point next = Clock::now();
  std::size_t sent = 0;
  for (std::size_t number = 1; number <= count && !stop && ros::ok(); ++number)
  {
    auto message = boost::make_shared<sensor_msgs::JointState>();
    message->name = names;
    message->position = { static_cast<double>(number) / core::MULT_JOINTSTATE, 0, 0, 0, 0, 0 };
    published[number] = Clock::now();
    publisher.publish(sensor_msgs::JointState::ConstPtr(message));
    sent = number;
    // After a stall of this thread, no catch-up burst: a command that a newer one supersedes before it could be
    // sent is streaming working as meant, and would be counted as missing here.
    next = std::max(next + interval, published[number] + interval / 2);
    std::this_thread::sleep_until(published[number] + interval / 4);
    bare_index = number;
    bare_written[number] = Clock::now();
    bare.write();
    std::this_thread::sleep_until(next);
  }
  std::this_thread::sleep_for(200ms);
  reverse.shutdown();
  reader.join();
  bare.shutdownReader();
  bare_reader.join();
  reverse.close();
  trajectory.close();

  std::ofstream file;
  if (!options.output.empty())
  {
    file.open(options.output);
    if (!file)
    {
      error = "cannot write " + options.output;
      return false;
    }
    file << "# latency_ns floor_ns (-1: never read)\n";
  }
  std::vector<int64_t> latencies;
  std::vector<int64_t> floor_latencies;
  int missing = 0;
  auto nanoseconds = [](Clock::time_point from, Clock::time_point to) -> int64_t {
    return to == Clock::time_point{} ? -1 : std::chrono::duration_cast<std::chrono::nanoseconds>(to - from).count();
  };
  for (std::size_t number = 1; number <= sent; ++number)
  {
    const int64_t latency = nanoseconds(published[number], received[number]);
    const int64_t floor_latency = nanoseconds(bare_written[number], bare_read[number]);
    file << latency << " " << floor_latency << "\n";
    if (latency < 0)
    {
      ++missing;
    }
    else
    {
      latencies.push_back(latency);
    }
    if (floor_latency >= 0)
    {
      floor_latencies.push_back(floor_latency);
    }
  }
  summary = summarize(latencies, missing);
  floor = summarize(floor_latencies, static_cast<int>(sent - floor_latencies.size()));
  if (!options.done_param.empty())
  {
    ros::param::set(options.done_param, true);
  }
  return true;
}

}  // namespace bench
}  // namespace ur_reverse_interface
