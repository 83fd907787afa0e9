// Benchmark of the ROS-free core on loopback, each figure beside its floor measured in the same run:
//   latency    core write -> robot read, against a bare blocking socket writing 32 bytes;
//   streaming  lateness of each send against its deadline at 125/500/1000 Hz, idle and with the other core busy,
//              against a bare absolute-deadline sleep loop with the same scheduling, the two alternating in
//              one-second slices; longest gap between frames;
//   throughput frames per second the core sustains to a reading robot;
//   cpu        driver CPU time per second of streaming at 500 Hz.
// Prints a table and PASS/FAIL per target, writes JSON and gnuplot data next to --output.
//
//   ros        JointState publish() -> robot read through the driver nodelet, (a) publisher in the same manager and
//              (b) in its own node, from the latency probes' files (--ros-latency-dir), each with its own floor;
//              (c) as (a) with a neighbour nodelet allocating and publishing at 1 kHz in the manager, and that
//              neighbour's own latency alone and beside the driver (bench/neighbour.launch).
//
// Usage: streaming_bench [--seconds N] [--samples N] [--output PREFIX] [--ros-latency-dir DIR]

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/streaming/streaming_loop.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"

namespace
{
namespace core = ur_reverse_interface::core;
using ur_reverse_interface::robot_client::ReadResult;
using ur_reverse_interface::robot_client::RobotSocket;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

struct Percentiles
{
  double p50 = 0, p99 = 0, p999 = 0, max = 0;  // microseconds
};

Percentiles percentiles(std::vector<int64_t> nanoseconds)
{
  Percentiles result;
  if (nanoseconds.empty())
  {
    return result;
  }
  std::sort(nanoseconds.begin(), nanoseconds.end());
  auto at = [&](double fraction) {
    const std::size_t index = std::min(nanoseconds.size() - 1, static_cast<std::size_t>(fraction * nanoseconds.size()));
    return static_cast<double>(nanoseconds[index]) / 1000.0;
  };
  result.p50 = at(0.5);
  result.p99 = at(0.99);
  result.p999 = at(0.999);
  result.max = static_cast<double>(nanoseconds.back()) / 1000.0;
  return result;
}

int64_t nanosecondsBetween(Clock::time_point from, Clock::time_point to)
{
  return std::chrono::duration_cast<std::chrono::nanoseconds>(to - from).count();
}

double processCpuSeconds()
{
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-6;
}

core::LogHandler quiet()
{
  return [](core::LogLevel level, const std::string& message) {
    if (level == core::LogLevel::ERROR)
    {
      std::fprintf(stderr, "[bench] %s\n", message.c_str());
    }
  };
}

/// A reverse interface on a free loopback port with a robot connected to it.
struct Loopback
{
  /// @param step_time the robot's control period the interface checks frames for.
  explicit Loopback(std::chrono::milliseconds step_time = core::E_SERIES_STEP_TIME)
  {
    core::ReverseInterfaceConfig config;
    config.step_time = step_time;
    config.port = 0;
    config.bind_address = "127.0.0.1";
    config.log_handler = quiet();
    config.write_timeout = 200ms;
    std::atomic<bool> connected{ false };
    server = std::make_unique<core::ReverseInterface>(
        config, [&connected](bool running, const core::ConnectionInfo&) { connected = running; });
    std::string error;
    if (!robot.connect("127.0.0.1", server->port(), 2s, &error))
    {
      std::fprintf(stderr, "cannot connect: %s\n", error.c_str());
      std::exit(2);
    }
    while (!connected)
    {
      std::this_thread::sleep_for(1ms);
    }
    connection_id = server->robotConnection().id;
  }
  std::unique_ptr<core::ReverseInterface> server;
  RobotSocket robot;
  uint64_t connection_id = 0;
};

/// (c) the floor: a plain blocking TCP socket on loopback writing 32 bytes to a blocking reader.
std::vector<int64_t> socketFloorLatency(int samples)
{
  const int listener = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  listen(listener, 1);
  getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length);
  const int writer = socket(AF_INET, SOCK_STREAM, 0);
  connect(writer, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  const int reader = accept(listener, nullptr, nullptr);
  const int one = 1;
  setsockopt(writer, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  std::vector<Clock::time_point> sent(samples), received(samples);
  std::thread reading([&] {
    uint8_t frame[32];
    for (int i = 0; i < samples; ++i)
    {
      std::size_t got = 0;
      while (got < sizeof(frame))
      {
        const ssize_t n = recv(reader, frame + got, sizeof(frame) - got, 0);
        if (n <= 0)
        {
          return;
        }
        got += static_cast<std::size_t>(n);
      }
      received[i] = Clock::now();
    }
  });
  uint8_t frame[32] = {};
  for (int i = 0; i < samples; ++i)
  {
    sent[i] = Clock::now();
    if (send(writer, frame, sizeof(frame), MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof(frame)))
    {
      break;
    }
    std::this_thread::sleep_for(100us);
  }
  reading.join();
  close(writer);
  close(reader);
  close(listener);
  std::vector<int64_t> latencies;
  for (int i = 0; i < samples; ++i)
  {
    latencies.push_back(nanosecondsBetween(sent[i], received[i]));
  }
  return latencies;
}

/// ReverseInterface::write() to the robot having read the whole frame.
std::vector<int64_t> coreLatency(int samples)
{
  Loopback loopback;
  std::vector<Clock::time_point> sent(samples), received(samples);
  std::thread reading([&] {
    for (int i = 0; i < samples; ++i)
    {
      core::ReverseFrame frame;
      if (loopback.robot.readFrame(frame, 2s) != ReadResult::OK)
      {
        return;
      }
      received[i] = Clock::now();
    }
  });
  const core::Vector6d values{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
  for (int i = 0; i < samples; ++i)
  {
    sent[i] = Clock::now();
    loopback.server->write(&values, core::ControlMode::SERVOJ);
    std::this_thread::sleep_for(100us);
  }
  reading.join();
  std::vector<int64_t> latencies;
  for (int i = 0; i < samples; ++i)
  {
    latencies.push_back(nanosecondsBetween(sent[i], received[i]));
  }
  return latencies;
}

/// Keeps the other core busy: Debian's stress-ng when installed, a spinning thread otherwise.
class Load
{
public:
  explicit Load(double seconds)
  {
    if (std::system("command -v stress-ng >/dev/null 2>&1") == 0)
    {
      const std::string command =
          "stress-ng --cpu 1 --timeout " + std::to_string(static_cast<int>(seconds) + 1) + "s >/dev/null 2>&1 &";
      used_stress_ng_ = std::system(command.c_str()) == 0;
    }
    if (!used_stress_ng_)
    {
      spinner_ = std::thread([this] {
        volatile uint64_t counter = 0;
        while (!stop_)
        {
          ++counter;
        }
      });
    }
  }
  ~Load()
  {
    stop_ = true;
    if (spinner_.joinable())
    {
      spinner_.join();
    }
    if (used_stress_ng_)
    {
      (void)std::system("pkill -f 'stress-ng --cpu 1' >/dev/null 2>&1");
    }
  }
  const char* kind() const
  {
    return used_stress_ng_ ? "stress-ng --cpu 1" : "spinning thread";
  }

private:
  bool used_stress_ng_ = false;
  std::atomic<bool> stop_{ false };
  std::thread spinner_;
};

struct StreamingRun
{
  double rate = 0;
  bool loaded = false;
  bool fifo_requested = false;
  std::string realtime;
  Percentiles lateness;
  Percentiles floor_lateness;
  uint64_t late_cycles = 0;
  uint64_t cycles = 0;
  double longest_gap_ms = 0;
  double cpu_percent = 0;
  std::vector<int64_t> lateness_samples;
};

/// The bare floor: an absolute-deadline sleep loop at the same rate and scheduling.
std::vector<int64_t> sleepLoopLateness(double rate, double seconds, bool fifo)
{
  std::vector<int64_t> lateness;
  std::thread loop([&] {
    if (fifo)
    {
      core::applyRealtimeSettings(80, true, false);  // as the streaming thread asks for
    }
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate));
    auto deadline = Clock::now();
    const auto end = deadline + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (deadline < end)
    {
      deadline += period;
      const auto since_epoch = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.time_since_epoch());
      timespec target{ static_cast<time_t>(since_epoch.count() / 1000000000),
                       static_cast<long>(since_epoch.count() % 1000000000) };
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &target, nullptr);
      lateness.push_back(nanosecondsBetween(deadline, Clock::now()));
    }
  });
  loop.join();
  return lateness;
}

StreamingRun streaming(double rate, double seconds, bool loaded, bool fifo)
{
  StreamingRun run;
  run.rate = rate;
  run.loaded = loaded;
  run.fifo_requested = fifo;
  std::unique_ptr<Load> load = loaded ? std::make_unique<Load>(2 * seconds + 2) : nullptr;

  Loopback loopback(std::chrono::milliseconds(1));  // the loop below streams to a 1 ms robot
  core::StreamingConfig config;
  config.control_rate = rate;
  // At least three periods, as the loop requires (20 ms down to 150 Hz).
  config.robot_receive_timeout = std::max(std::chrono::milliseconds(20),
                                          std::chrono::milliseconds(static_cast<int64_t>(std::ceil(3000.0 / rate))));
  config.realtime_priority = fifo ? 80 : 0;
  config.lock_memory = fifo;
  core::StreamingLoop loop(
      config, std::chrono::milliseconds(1),  // a robot that reads every millisecond, so that 1 kHz is allowed
      // The production path: the checked frame goes out without a second check.
      [&](const core::CheckedFrame& frame, uint64_t id) { return loopback.server->writeFrame(frame, id); }, quiet());
  std::vector<int64_t>& lateness = run.lateness_samples;
  lateness.reserve(static_cast<std::size_t>(rate * seconds * 1.2));
  loop.setCycleObserver([&](Clock::time_point deadline, Clock::time_point woke) {
    if (lateness.size() < lateness.capacity())
    {
      lateness.push_back(nanosecondsBetween(deadline, woke));
    }
  });
  loop.setRobotConnected(true, loopback.connection_id);
  std::atomic<bool> done{ false };
  std::atomic<uint64_t> slice_number{ 0 };
  int64_t longest_gap = 0;
  std::thread reader([&] {
    Clock::time_point previous{};
    uint64_t previous_slice = 0;
    while (!done)
    {
      core::ReverseFrame frame;
      const ReadResult result = loopback.robot.readFrame(frame, 200ms);
      if (result == ReadResult::TIMED_OUT)
      {
        continue;  // a floor slice: the loop is paused
      }
      if (result != ReadResult::OK)
      {
        break;
      }
      const auto now = Clock::now();
      const uint64_t slice = slice_number;
      if (previous != Clock::time_point{} && frame[7] == 1 && slice == previous_slice)
      {
        longest_gap = std::max(longest_gap, nanosecondsBetween(previous, now));
      }
      previous = now;
      previous_slice = slice;
    }
  });
  std::thread feeder([&] {
    const core::Vector6d values{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
    while (!done)
    {
      (void)loop.setRealtimeCommand(core::ControlMode::SERVOJ, values);
      std::this_thread::sleep_for(10ms);
    }
  });
  auto threadCpu = [](std::thread& thread) {
    clockid_t clock = 0;
    timespec now{};
    pthread_getcpuclockid(thread.native_handle(), &clock);
    clock_gettime(clock, &now);
    return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
  };
  std::this_thread::sleep_for(50ms);  // the first setpoint is in
  // The floor and the loop alternate in one-second slices, so that both see the same neighbours.
  const int slices = std::max(1, static_cast<int>(std::lround(seconds)));
  const auto slice_length = std::chrono::duration<double>(seconds / slices);
  std::vector<int64_t> floor_samples;
  double driver_cpu = 0;
  for (int k = 0; k < slices; ++k)
  {
    const std::vector<int64_t> floor_slice = sleepLoopLateness(rate, slice_length.count(), fifo);
    floor_samples.insert(floor_samples.end(), floor_slice.begin(), floor_slice.end());
    ++slice_number;
    const double others_before = threadCpu(reader) + threadCpu(feeder);
    const double process_before = processCpuSeconds();
    loop.start();
    std::this_thread::sleep_for(slice_length);
    loop.stop();
    // Driver CPU: everything but the robot's reader and the command feeder, which stand for the other side.
    driver_cpu += (processCpuSeconds() - process_before) - (threadCpu(reader) + threadCpu(feeder) - others_before);
  }
  done = true;
  feeder.join();
  reader.join();
  run.floor_lateness = percentiles(floor_samples);
  run.realtime = loop.realtimeStatus().summary;
  run.lateness = percentiles(lateness);
  run.late_cycles = loop.statistics().late_cycles;
  run.cycles = loop.statistics().cycles;
  run.longest_gap_ms = static_cast<double>(longest_gap) / 1e6;
  run.cpu_percent = 100.0 * std::max(0.0, driver_cpu) / seconds;
  return run;
}

struct Throughput
{
  double written_per_second = 0;
  double read_per_second = 0;
  uint64_t backlog = 0;
};

Throughput throughput(double seconds)
{
  Loopback loopback;
  std::atomic<uint64_t> read{ 0 };
  std::atomic<bool> done{ false };
  std::thread reader([&] {
    std::vector<uint8_t> buffer(64 * 1024);
    while (!done)
    {
      std::size_t got = 0;
      if (loopback.robot.readSome(buffer.data(), buffer.size(), got, 200ms) == ReadResult::OK)
      {
        read += got;
      }
    }
  });
  const core::Vector6d values{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
  uint64_t written = 0;
  const auto begin = Clock::now();
  const auto end = begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < end)
  {
    if (loopback.server->write(&values, core::ControlMode::SERVOJ))
    {
      ++written;
    }
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - begin).count();
  const uint64_t frames_read = read / core::REVERSE_FRAME_BYTES;
  done = true;
  reader.join();
  Throughput result;
  result.written_per_second = static_cast<double>(written) / elapsed;
  result.read_per_second = static_cast<double>(frames_read) / elapsed;
  result.backlog = written - frames_read;
  return result;
}

/// One latency probe's output (bench/latency_probe.h): per command its latency and the floor sample beside it.
struct RosLatency
{
  bool present = false;
  Percentiles latency;
  Percentiles floor;
  std::size_t commands = 0;
  std::size_t missing = 0;
  std::vector<int64_t> samples;
};

RosLatency readRosLatency(const std::string& path)
{
  RosLatency result;
  std::ifstream file(path);
  if (!file)
  {
    return result;
  }
  std::vector<int64_t> floor_samples;
  std::string line;
  while (std::getline(file, line))
  {
    if (line.empty() || line[0] == '#')
    {
      continue;
    }
    std::istringstream fields(line);
    int64_t latency = -1;
    int64_t floor = -1;
    fields >> latency >> floor;
    ++result.commands;
    if (latency < 0)
    {
      ++result.missing;
    }
    else
    {
      result.samples.push_back(latency);
    }
    if (floor >= 0)
    {
      floor_samples.push_back(floor);
    }
  }
  result.present = result.commands > 0;
  result.latency = percentiles(result.samples);
  result.floor = percentiles(floor_samples);
  return result;
}

std::string json(const Percentiles& p)
{
  std::ostringstream text;
  text << "{\"p50_us\": " << p.p50 << ", \"p99_us\": " << p.p99 << ", \"p999_us\": " << p.p999
       << ", \"max_us\": " << p.max << "}";
  return text.str();
}

}  // namespace

int main(int argc, char** argv)
{
  double seconds = 30.0;
  int samples = 10000;
  std::string output = "bench/results/streaming";
  std::string ros_latency_dir;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string option = argv[i];
    if (option == "--seconds")
      seconds = std::stod(argv[i + 1]);
    else if (option == "--samples")
      samples = std::stoi(argv[i + 1]);
    else if (option == "--output")
      output = argv[i + 1];
    else if (option == "--ros-latency-dir")
      ros_latency_dir = argv[i + 1];
  }
  std::vector<std::string> verdicts;
  int failures = 0;
  auto verdict = [&](bool pass, const std::string& what) {
    verdicts.push_back(std::string(pass ? "PASS " : "FAIL ") + what);
    failures += pass ? 0 : 1;
  };

  std::printf("== latency, %d samples ==\n", samples);
  const auto floor_samples = socketFloorLatency(samples);
  const auto core_samples = coreLatency(samples);
  const Percentiles floor = percentiles(floor_samples);
  const Percentiles core_latency = percentiles(core_samples);
  std::printf("%-34s %9s %9s %9s %9s\n", "", "p50 us", "p99 us", "p99.9 us", "max us");
  std::printf("%-34s %9.1f %9.1f %9.1f %9.1f\n", "floor: bare socket 32 bytes", floor.p50, floor.p99, floor.p999,
              floor.max);
  std::printf("%-34s %9.1f %9.1f %9.1f %9.1f   (p99 x%.2f of floor)\n", "core: ReverseInterface::write",
              core_latency.p50, core_latency.p99, core_latency.p999, core_latency.max,
              core_latency.p99 / std::max(0.001, floor.p99));
  verdict(core_latency.p99 <= floor.p99 + 50.0, "core write latency p99 <= floor p99 + 50 us");

  // Through ROS: measured by the latency probes (bench/latency.launch), each with its floor interleaved.
  RosLatency same_manager;
  RosLatency separate_node;
  RosLatency with_neighbour;
  if (!ros_latency_dir.empty())
  {
    same_manager = readRosLatency(ros_latency_dir + "/latency_same_manager.txt");
    separate_node = readRosLatency(ros_latency_dir + "/latency_separate_node.txt");
    std::printf("\n== latency through ROS: JointState publish() -> robot read, floor interleaved in the same run ==\n");
    std::printf("%-34s %9s %9s %9s %9s\n", "", "p50 us", "p99 us", "p99.9 us", "max us");
    // A latency probe's row and the row of its floor.
    const auto print_probe = [](const char* name, const RosLatency& run) {
      if (!run.present)
      {
        std::printf("%-34s no data (the probe did not run)\n", name);
        return;
      }
      std::printf("%-34s %9.1f %9.1f %9.1f %9.1f   (p99 x%.2f of floor; %zu commands, %zu missing)\n", name,
                  run.latency.p50, run.latency.p99, run.latency.p999, run.latency.max,
                  run.latency.p99 / std::max(0.001, run.floor.p99), run.commands, run.missing);
      std::printf("%-34s %9.1f %9.1f %9.1f %9.1f\n", "    its floor: bare socket 32 bytes", run.floor.p50,
                  run.floor.p99, run.floor.p999, run.floor.max);
    };
    // The ROS latency target: p99 within its floor's p99 + 150 us over 10000 commands or more, none missing.
    const auto probe_target_holds = [](const RosLatency& run) {
      return run.present && run.commands >= 10000 && run.missing == 0 && run.latency.p99 <= run.floor.p99 + 150.0;
    };
    print_probe("(a) publisher in the manager", same_manager);
    print_probe("(b) publisher in its own node", separate_node);
    verdict(probe_target_holds(same_manager),
            "latency (a) publisher in the manager: p99 <= floor p99 + 150 us over >= 10000 commands, none missing "
            "(the streaming thread sends; the command age at the robot is bench/command_age_bench's target)");

    // A neighbour in the same manager (bench/neighbour.launch): a nodelet allocating and publishing at 1 kHz.
    with_neighbour = readRosLatency(ros_latency_dir + "/latency_with_neighbour.txt");
    const RosLatency neighbour_alone = readRosLatency(ros_latency_dir + "/neighbour_alone.txt");
    const RosLatency neighbour_beside = readRosLatency(ros_latency_dir + "/neighbour_with_driver.txt");
    std::printf("\n== a neighbour nodelet in the driver's manager: allocates 4 KiB and publishes at 1 kHz ==\n");
    std::printf("%-34s %9s %9s %9s %9s\n", "", "p50 us", "p99 us", "p99.9 us", "max us");
    print_probe("(c) driver, publisher in manager", with_neighbour);
    for (const auto& [name, run] :
         { std::pair<const char*, const RosLatency&>{ "neighbour alone", neighbour_alone },
           std::pair<const char*, const RosLatency&>{ "neighbour beside the driver", neighbour_beside } })
    {
      if (!run.present)
      {
        std::printf("%-34s no data (the neighbour did not run)\n", name);
        continue;
      }
      std::printf("%-34s %9.1f %9.1f %9.1f %9.1f   publish -> own callback (%zu messages, %zu lost)\n", name,
                  run.latency.p50, run.latency.p99, run.latency.p999, run.latency.max, run.commands, run.missing);
      std::printf("%-34s %9.1f %9.1f %9.1f %9.1f   lateness of its 1 kHz tick\n", "", run.floor.p50, run.floor.p99,
                  run.floor.p999, run.floor.max);
    }
    verdict(probe_target_holds(with_neighbour),
            "latency (c) with a 1 kHz neighbour in the manager: p99 <= floor p99 + 150 us over >= 10000 commands, "
            "none missing");
    verdict(neighbour_alone.present && neighbour_beside.present && neighbour_alone.missing == 0 &&
                neighbour_beside.missing == 0,
            "the neighbour ran alone and beside the driver and got every message of its own back");
  }

  std::printf("\n== streaming timing, %.0f s per run ==\n", seconds);
  std::printf("%-7s %-7s %-5s %10s %10s %10s %10s %10s %9s %11s  %s\n", "rate", "load", "fifo", "p50 us", "p99 us",
              "p99.9 us", "max us", "floor p99", "late", "max gap ms", "thread");
  std::vector<StreamingRun> runs;
  for (const bool fifo : { true, false })
  {
    for (const bool loaded : { false, true })
    {
      for (const double rate : { 125.0, 500.0, 1000.0 })
      {
        StreamingRun run = streaming(rate, seconds, loaded, fifo);
        std::printf("%-7.0f %-7s %-5s %10.1f %10.1f %10.1f %10.1f %10.1f %9lu %11.2f  %s\n", rate,
                    loaded ? "busy" : "idle", fifo ? "yes" : "no", run.lateness.p50, run.lateness.p99,
                    run.lateness.p999, run.lateness.max, run.floor_lateness.p99,
                    static_cast<unsigned long>(run.late_cycles), run.longest_gap_ms, run.realtime.c_str());
        std::fflush(stdout);
        runs.push_back(std::move(run));
      }
    }
  }
  for (const StreamingRun& run : runs)
  {
    const std::string name = std::to_string(static_cast<int>(run.rate)) + " Hz " + (run.loaded ? "busy" : "idle") +
                             (run.fifo_requested ? " fifo" : " normal");
    verdict(run.lateness.p99 <= run.floor_lateness.p99 + 50.0, "streaming p99 lateness <= floor p99 + 50 us, " + name);
    verdict(run.longest_gap_ms < 20.0, "longest gap < 20 ms (robot_receive_timeout), " + name);
    if (run.rate == 500.0 && run.loaded && run.realtime.rfind("SCHED_FIFO", 0) == 0)
    {
      verdict(static_cast<double>(run.late_cycles) <= 0.001 * static_cast<double>(run.cycles),
              "late cycles <= 0.1 % at 500 Hz, busy, SCHED_FIFO granted");
    }
  }

  std::printf("\n== throughput and cpu ==\n");
  const Throughput sustained = throughput(std::min(seconds, 5.0));
  std::printf("throughput: written %.0f frames/s, read %.0f frames/s, backlog at the end %lu frames\n",
              sustained.written_per_second, sustained.read_per_second, static_cast<unsigned long>(sustained.backlog));
  verdict(sustained.read_per_second >= 20000.0 && sustained.backlog < 0.01 * sustained.written_per_second,
          ">= 20000 frames/s sustained with no backlog");
  double cpu = 0;
  for (const StreamingRun& run : runs)
  {
    if (run.rate == 500.0 && !run.loaded && run.fifo_requested)
    {
      cpu = run.cpu_percent;
    }
  }
  std::printf("cpu: driver %.2f %% of one core at 500 Hz (idle machine)\n", cpu);
  verdict(cpu <= 5.0, "<= 5 % of one core at 500 Hz");
  if (!ros_latency_dir.empty())
  {
    // The whole nodelet process (bench/nodelet_cpu.launch): a manager with one driver beside a bare manager.
    std::ifstream file(ros_latency_dir + "/nodelet_cpu.txt");
    std::string phase;
    double driver_manager = -1.0;
    double bare_manager = -1.0;
    bool idle_seen = false;
    double idle_driver_manager = -1.0;
    while (file >> phase)
    {
      if (phase[0] == '#' || phase == "action_server")
      {
        std::string rest;
        std::getline(file, rest);
        continue;
      }
      file >> driver_manager >> bare_manager;
      std::printf("cpu: nodelet process, %-9s manager with the driver %.2f %%, bare manager %.2f %% of one core%s\n",
                  phase.c_str(), driver_manager, bare_manager,
                  phase == "streaming" ? " (SERVOJ and RTDE at 500 Hz, joint_states published)" : " (no robot)");
      if (phase == "idle")
      {
        idle_seen = true;
        idle_driver_manager = driver_manager;
      }
    }
    if (!idle_seen)
    {
      std::printf("cpu: nodelet process: no data (bench/nodelet_cpu.launch did not run)\n");
    }
    verdict(idle_seen && idle_driver_manager >= 0.0 && idle_driver_manager < 1.0,
            "nodelet process idle (a manager with one driver, no robot) < 1 % of one core");
  }

  std::printf("\n== targets ==\n");
  for (const std::string& line : verdicts)
  {
    std::printf("%s\n", line.c_str());
  }

  std::ofstream out(output + ".json");
  out << "{\n  \"latency\": {\"floor\": " << json(floor) << ", \"core\": " << json(core_latency);
  for (const auto& [name, run] : { std::pair<const char*, const RosLatency&>{ "same_manager", same_manager },
                                   std::pair<const char*, const RosLatency&>{ "separate_node", separate_node },
                                   std::pair<const char*, const RosLatency&>{ "with_neighbour", with_neighbour } })
  {
    if (run.present)
    {
      out << ", \"" << name << "\": {\"latency\": " << json(run.latency) << ", \"floor\": " << json(run.floor)
          << ", \"commands\": " << run.commands << ", \"missing\": " << run.missing << "}";
    }
  }
  out << "},\n";
  out << "  \"streaming\": [\n";
  for (std::size_t i = 0; i < runs.size(); ++i)
  {
    const StreamingRun& run = runs[i];
    out << "    {\"rate_hz\": " << run.rate << ", \"loaded\": " << (run.loaded ? "true" : "false")
        << ", \"fifo_requested\": " << (run.fifo_requested ? "true" : "false") << ", \"thread\": \"" << run.realtime
        << "\", \"lateness\": " << json(run.lateness) << ", \"floor_lateness\": " << json(run.floor_lateness)
        << ", \"late_cycles\": " << run.late_cycles << ", \"cycles\": " << run.cycles
        << ", \"longest_gap_ms\": " << run.longest_gap_ms << ", \"cpu_percent\": " << run.cpu_percent << "}"
        << (i + 1 < runs.size() ? ",\n" : "\n");
  }
  out << "  ],\n  \"throughput\": {\"written_per_s\": " << sustained.written_per_second
      << ", \"read_per_s\": " << sustained.read_per_second << ", \"backlog\": " << sustained.backlog << "},\n";
  out << "  \"failures\": " << failures << "\n}\n";
  // Columns: core, bare socket, (a) same manager, (b) separate node; "?" where a series has fewer samples.
  std::ofstream histogram(output + "_latency.dat");
  const std::size_t rows = std::max({ core_samples.size(), same_manager.samples.size(), separate_node.samples.size() });
  auto column = [](const std::vector<int64_t>& samples, std::size_t i) {
    return i < samples.size() ? std::to_string(static_cast<double>(samples[i]) / 1000.0) : std::string("?");
  };
  for (std::size_t i = 0; i < rows; ++i)
  {
    histogram << column(core_samples, i) << " " << column(floor_samples, i) << " " << column(same_manager.samples, i)
              << " " << column(separate_node.samples, i) << "\n";
  }
  std::ofstream lateness(output + "_lateness.dat");
  for (const StreamingRun& run : runs)
  {
    if (run.rate == 500.0 && run.loaded && run.fifo_requested)
    {
      for (std::size_t i = 0; i < run.lateness_samples.size(); ++i)
      {
        lateness << static_cast<double>(i) / run.rate << " " << static_cast<double>(run.lateness_samples[i]) / 1000.0
                 << "\n";
      }
    }
  }
  std::printf("\nwrote %s.json, %s_latency.dat, %s_lateness.dat\n", output.c_str(), output.c_str(), output.c_str());
  return failures == 0 ? 0 : 1;
}
