#include "ur_reverse_interface/fake_robot/fake_robot.h"

#include <algorithm>
#include <cmath>
#include <regex>
#include <string>

namespace ur_reverse_interface
{
namespace fake_robot
{
namespace
{
using namespace std::chrono_literals;
using core::ControlMode;

constexpr std::chrono::milliseconds CONNECT_TIMEOUT{ 2000 };
constexpr std::chrono::milliseconds POINT_READ_TIMEOUT{ 1000 };
/// The program is complete when nothing more arrives for this long after its first byte.
constexpr std::chrono::milliseconds PROGRAM_QUIET_TIME{ 300 };

core::Vector6d frameValues(const core::ReverseFrame& frame)
{
  core::Vector6d values;
  for (std::size_t i = 0; i < 6; ++i)
  {
    values[i] = core::scaleFromWire(frame[core::FRAME_FIRST_VALUE_INDEX + i]);
  }
  return values;
}

bool findInteger(const std::string& program, const std::string& name, long& value)
{
  std::smatch match;
  if (!std::regex_search(program, match, std::regex("(^|\\n)" + name + " = (-?[0-9]+)\\n")))
  {
    return false;
  }
  value = std::stol(match[2]);
  return true;
}

}  // namespace

FakeRobot::FakeRobot(FakeRobotConfig config, FrameCallback frame_callback)
  : config_(std::move(config)), frame_callback_(std::move(frame_callback))
{
  state_.joint_positions = config_.initial_joint_positions;
  servo_target_ = config_.initial_joint_positions;
}

FakeRobot::~FakeRobot()
{
  stop();
}

void FakeRobot::log(core::LogLevel level, const std::string& message) const
{
  core::logTo(config_.log_handler, level, "fake robot: " + message);
}

void FakeRobot::start()
{
  if (running_.exchange(true))
  {
    return;
  }
  robot_thread_ = std::thread([this] { run(); });
  simulation_thread_ = std::thread([this] { simulate(); });
}

void FakeRobot::stop()
{
  if (!running_.exchange(false))
  {
    return;
  }
  wake_.notify_all();
  reverse_socket_.interrupt();
  trajectory_socket_.interrupt();
  robot_thread_.join();
  simulation_thread_.join();
}

bool FakeRobot::sleepWhileRunning(std::chrono::milliseconds duration)
{
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_.wait_for(lock, duration, [this] { return !running_; });
  return running_;
}

void FakeRobot::pauseReading(std::chrono::milliseconds duration)
{
  std::lock_guard<std::mutex> lock(state_mutex_);
  resume_reading_at_ = std::chrono::steady_clock::now() + duration;
}

FakeRobotState FakeRobot::state() const
{
  std::lock_guard<std::mutex> lock(state_mutex_);
  return state_;
}

FakeRobotStatistics FakeRobot::statistics() const
{
  std::lock_guard<std::mutex> lock(statistics_mutex_);
  return statistics_;
}

void FakeRobot::run()
{
  while (running_)
  {
    if (connectSession())
    {
      readFrames();
      closeSession();
    }
    bool stopped = false;
    {
      std::lock_guard<std::mutex> lock(state_mutex_);
      stopped = state_.stopped;
    }
    if (stopped && !config_.restart_after_stopped)
    {
      log(core::LogLevel::INFO, "the program ended after STOPPED; not starting again");
      std::unique_lock<std::mutex> lock(wake_mutex_);
      wake_.wait(lock, [this] { return !running_; });
      return;
    }
    if (!sleepWhileRunning(config_.restart_pause))
    {
      return;
    }
    log(core::LogLevel::INFO, "pressing play again");
  }
}

bool FakeRobot::requestProgram(uint16_t& reverse_port, uint16_t& trajectory_port)
{
  RobotSocket sender;
  std::string error;
  if (!sender.connect(config_.pc_address, config_.script_sender_port, CONNECT_TIMEOUT, &error))
  {
    log(core::LogLevel::WARN, "cannot request the program: " + error);
    return false;
  }
  const std::string request = "request_program\n";
  if (!sender.writeAll(reinterpret_cast<const uint8_t*>(request.data()), request.size()))
  {
    log(core::LogLevel::WARN, "cannot send the program request");
    return false;
  }
  std::string program;
  std::array<uint8_t, 4096> buffer;
  std::chrono::milliseconds wait = CONNECT_TIMEOUT;
  while (running_)
  {
    std::size_t received = 0;
    const ReadResult result = sender.readSome(buffer.data(), buffer.size(), received, wait);
    if (result != ReadResult::OK)
    {
      break;
    }
    program.append(reinterpret_cast<const char*>(buffer.data()), received);
    wait = PROGRAM_QUIET_TIME;
  }
  long reverse = 0;
  long trajectory = 0;
  long mult = 0;
  std::string problem;
  if (program.empty())
  {
    problem = "no program arrived";
  }
  else if (program.back() != '\n')
  {
    problem = "the program does not end with a newline";
  }
  else if (program.find("{{") != std::string::npos)
  {
    problem = "the program has an unfilled placeholder";
  }
  else if (!findInteger(program, "REVERSE_PORT", reverse) || !findInteger(program, "TRAJECTORY_PORT", trajectory) ||
           !findInteger(program, "MULT_JOINTSTATE", mult))
  {
    problem = "the program does not define REVERSE_PORT, TRAJECTORY_PORT and MULT_JOINTSTATE";
  }
  else if (mult != core::MULT_JOINTSTATE || reverse <= 0 || reverse > 65535 || trajectory <= 0 || trajectory > 65535)
  {
    problem = "the program's constants are wrong";
  }
  if (!problem.empty())
  {
    log(core::LogLevel::ERROR, "refusing the program (" + std::to_string(program.size()) + " bytes): " + problem);
    return false;
  }
  reverse_port = static_cast<uint16_t>(reverse);
  trajectory_port = static_cast<uint16_t>(trajectory);
  {
    std::lock_guard<std::mutex> lock(statistics_mutex_);
    ++statistics_.programs_received;
  }
  log(core::LogLevel::INFO, "received the program (" + std::to_string(program.size()) + " bytes)");
  return true;
}

bool FakeRobot::connectSession()
{
  uint16_t reverse_port = config_.reverse_port;
  uint16_t trajectory_port = config_.trajectory_port;
  if (config_.script_sender_port != 0 && !requestProgram(reverse_port, trajectory_port))
  {
    return false;
  }
  std::string error;
  if (!trajectory_socket_.connect(config_.pc_address, trajectory_port, CONNECT_TIMEOUT, &error) ||
      !reverse_socket_.connect(config_.pc_address, reverse_port, CONNECT_TIMEOUT, &error))
  {
    log(core::LogLevel::WARN, "cannot connect: " + error);
    trajectory_socket_.close();
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    state_.connected = true;
    state_.stopped = false;
    state_.mode = ControlMode::UNINITIALIZED;
  }
  {
    std::lock_guard<std::mutex> lock(statistics_mutex_);
    ++statistics_.connections;
  }
  log(core::LogLevel::INFO, "connected to reverse port " + std::to_string(reverse_port) + " and trajectory port " +
                                std::to_string(trajectory_port));
  return true;
}

void FakeRobot::closeSession()
{
  // A halted program reports nothing: cut the trajectory socket first, which also ends a pending point read.
  trajectory_socket_.interrupt();
  endTrajectory(core::TrajectoryResult::CANCELED, true);
  reverse_socket_.close();
  trajectory_socket_.close();
  if (trajectory_thread_.joinable())
  {
    trajectory_thread_.join();
  }
  std::lock_guard<std::mutex> lock(state_mutex_);
  state_.connected = false;
  state_.freedrive = false;
  state_.joint_velocities = core::Vector6d{};
}

void FakeRobot::readFrames()
{
  // The first read blocks; every later one waits as long as the previous frame said (0: blocks as well).
  std::chrono::milliseconds read_timeout{ 0 };
  while (running_)
  {
    std::chrono::steady_clock::time_point resume;
    {
      std::lock_guard<std::mutex> lock(state_mutex_);
      resume = resume_reading_at_;
    }
    if (std::chrono::steady_clock::now() < resume)
    {
      sleepWhileRunning(std::chrono::ceil<std::chrono::milliseconds>(resume - std::chrono::steady_clock::now()));
      continue;
    }
    if (read_timeout.count() == 0)
    {
      while (running_ && !reverse_socket_.waitReadable(100ms) && reverse_socket_.isOpen())
      {
      }
      if (!running_)
      {
        return;
      }
    }
    core::ReverseFrame frame;
    const ReadResult result = reverse_socket_.readFrame(frame, read_timeout.count() == 0 ? 1000ms : read_timeout);
    if (result == ReadResult::TIMED_OUT)
    {
      {
        std::lock_guard<std::mutex> lock(statistics_mutex_);
        ++statistics_.halts;
      }
      log(core::LogLevel::WARN, "no frame within " + std::to_string(read_timeout.count()) +
                                    " ms: stopping the arm and halting, as the robot program does");
      return;
    }
    if (result != ReadResult::OK)
    {
      if (running_)
      {
        log(core::LogLevel::INFO, std::string("the reverse socket ended: ") + toString(result));
      }
      return;
    }
    {
      std::lock_guard<std::mutex> lock(statistics_mutex_);
      ++statistics_.frames_received;
    }
    if (frame_callback_)
    {
      frame_callback_(frame, std::chrono::system_clock::now());
    }
    handleFrame(frame);
    if (frame[core::FRAME_CONTROL_MODE_INDEX] == static_cast<int32_t>(ControlMode::STOPPED))
    {
      log(core::LogLevel::INFO, "STOPPED: leaving the control loop");
      return;
    }
    read_timeout = std::chrono::milliseconds(std::max(0, frame[core::FRAME_READ_TIMEOUT_INDEX]));
  }
}

void FakeRobot::handleFrame(const core::ReverseFrame& frame)
{
  ControlMode mode = ControlMode::UNINITIALIZED;
  if (!core::controlModeFromWire(frame[core::FRAME_CONTROL_MODE_INDEX], mode) || core::isStatusOnlyMode(mode))
  {
    log(core::LogLevel::ERROR,
        "received an invalid control mode " + std::to_string(frame[core::FRAME_CONTROL_MODE_INDEX]));
    return;
  }
  ControlMode previous = ControlMode::UNINITIALIZED;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    previous = state_.mode;
    state_.mode = mode;
    if (previous == ControlMode::FREEDRIVE && mode != ControlMode::FREEDRIVE)
    {
      state_.freedrive = false;
    }
  }
  if (previous == ControlMode::FORWARD && mode != ControlMode::FORWARD)
  {
    // Leaving FORWARD mid-trajectory cancels it, as the robot program does.
    endTrajectory(core::TrajectoryResult::CANCELED, true);
  }
  const core::Vector6d values = frameValues(frame);
  switch (mode)
  {
    case ControlMode::SERVOJ: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      servo_target_ = values;
      break;
    }
    case ControlMode::SPEEDJ: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      state_.joint_velocities = values;
      break;
    }
    case ControlMode::SPEEDL: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      state_.last_twist = values;
      break;
    }
    case ControlMode::POSE: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      state_.last_pose = values;
      break;
    }
    case ControlMode::FORWARD:
      if (frame[1] == static_cast<int32_t>(core::TrajectoryControlMessage::START))
      {
        startTrajectory(frame[2]);
      }
      else if (frame[1] == static_cast<int32_t>(core::TrajectoryControlMessage::CANCEL))
      {
        endTrajectory(core::TrajectoryResult::CANCELED, true);
      }
      break;
    case ControlMode::FREEDRIVE: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      if (frame[1] == static_cast<int32_t>(core::FreedriveControlMessage::START))
      {
        state_.freedrive = true;
      }
      else if (frame[1] == static_cast<int32_t>(core::FreedriveControlMessage::STOP))
      {
        state_.freedrive = false;
      }
      break;
    }
    case ControlMode::STOPPED: {
      std::lock_guard<std::mutex> lock(state_mutex_);
      state_.stopped = true;
      break;
    }
    default:
      break;
  }
}

void FakeRobot::startTrajectory(int32_t point_count)
{
  endTrajectory(core::TrajectoryResult::CANCELED, true);  // a new trajectory replaces a running one
  if (trajectory_thread_.joinable())
  {
    trajectory_thread_.join();
  }
  uint64_t generation = 0;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    state_.trajectory_running = true;
    generation = ++trajectory_generation_;
  }
  trajectory_thread_ = std::thread([this, point_count, generation] { runTrajectory(point_count, generation); });
}

void FakeRobot::endTrajectory(core::TrajectoryResult result, bool join)
{
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (!state_.trajectory_running)
    {
      return;
    }
    state_.trajectory_running = false;
    ++trajectory_generation_;
  }
  if (join && trajectory_thread_.joinable() && trajectory_thread_.get_id() != std::this_thread::get_id())
  {
    trajectory_thread_.join();
  }
  uint8_t bytes[core::TRAJECTORY_RESULT_BYTES];
  const int32_t value = static_cast<int32_t>(result);
  core::encodeFields(&value, 1, bytes);
  {
    std::lock_guard<std::mutex> lock(trajectory_write_mutex_);
    trajectory_socket_.writeAll(bytes, sizeof(bytes));
  }
  std::lock_guard<std::mutex> lock(statistics_mutex_);
  (result == core::TrajectoryResult::SUCCESS    ? statistics_.trajectories_succeeded
   : result == core::TrajectoryResult::CANCELED ? statistics_.trajectories_canceled
                                                : statistics_.trajectories_failed)++;
}

void FakeRobot::runTrajectory(int32_t point_count, uint64_t generation)
{
  auto current = [&] {
    std::lock_guard<std::mutex> lock(state_mutex_);
    return running_ && trajectory_generation_ == generation;
  };
  core::TrajectoryResult result = core::TrajectoryResult::SUCCESS;
  int32_t read = 0;
  // Every announced point is read, even after a cancel, so that the next trajectory starts at its own first point.
  for (; read < point_count; ++read)
  {
    core::TrajectoryPointBytes bytes;
    if (trajectory_socket_.readExact(bytes.data(), bytes.size(), POINT_READ_TIMEOUT) != ReadResult::OK)
    {
      log(core::LogLevel::ERROR,
          "trajectory point " + std::to_string(read) + " of " + std::to_string(point_count) + " did not arrive");
      result = core::TrajectoryResult::FAILURE;
      break;
    }
    {
      std::lock_guard<std::mutex> lock(statistics_mutex_);
      ++statistics_.trajectory_points_received;
    }
    core::TrajectoryPoint point;
    if (!core::decodeTrajectoryPoint(core::decodeTrajectoryPointFields(bytes), point).ok())
    {
      log(core::LogLevel::ERROR, "trajectory point " + std::to_string(read) + " is malformed");
      result = core::TrajectoryResult::FAILURE;
      continue;
    }
    if (!current() || result != core::TrajectoryResult::SUCCESS)
    {
      continue;
    }
    // Move linearly in joint space over the segment's duration; Cartesian points are only timed.
    core::Vector6d start;
    {
      std::lock_guard<std::mutex> lock(state_mutex_);
      start = state_.joint_positions;
    }
    const auto begin = std::chrono::steady_clock::now();
    const double duration = std::max(point.duration, 0.0);
    double elapsed = 0.0;
    while (elapsed < duration && current())
    {
      std::this_thread::sleep_for(config_.step_time);
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
      const double fraction = std::min(1.0, elapsed / duration);
      if (point.type != core::TrajectoryPointType::CARTESIAN)
      {
        std::lock_guard<std::mutex> lock(state_mutex_);
        for (std::size_t j = 0; j < 6; ++j)
        {
          state_.joint_positions[j] = start[j] + (point.positions[j] - start[j]) * fraction;
        }
      }
    }
  }
  bool report = false;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    report = state_.trajectory_running && trajectory_generation_ == generation;
  }
  if (report)
  {
    endTrajectory(result, false);
  }
}

void FakeRobot::simulate()
{
  const double dt = std::chrono::duration<double>(config_.step_time).count();
  auto next = std::chrono::steady_clock::now();
  while (running_)
  {
    next += config_.step_time;
    std::this_thread::sleep_until(next);
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (!state_.connected || state_.trajectory_running)
    {
      continue;
    }
    switch (state_.mode)
    {
      case ControlMode::SERVOJ:
        for (std::size_t j = 0; j < 6; ++j)
        {
          const double step = std::clamp(servo_target_[j] - state_.joint_positions[j], -config_.max_joint_speed * dt,
                                         config_.max_joint_speed * dt);
          state_.joint_positions[j] += step;
          state_.joint_velocities[j] = step / dt;
        }
        break;
      case ControlMode::SPEEDJ:
        for (std::size_t j = 0; j < 6; ++j)
        {
          state_.joint_positions[j] += state_.joint_velocities[j] * dt;
        }
        break;
      default:
        state_.joint_velocities = core::Vector6d{};
        servo_target_ = state_.joint_positions;
        break;
    }
  }
}

}  // namespace fake_robot
}  // namespace ur_reverse_interface
