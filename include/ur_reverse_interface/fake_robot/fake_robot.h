/**
 * @file fake_robot.h
 * @brief A robot on the PC: does what urscript/external_control.urscript does on the arm, for demos and tests.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "ur_reverse_interface/core/frame_codec.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol.h"
#include "ur_reverse_interface/fake_robot/robot_socket.h"

namespace ur_reverse_interface
{
namespace fake_robot
{
/// Settings of a FakeRobot.
struct FakeRobotConfig
{
  /// The PC's address.
  std::string pc_address = "127.0.0.1";
  /// When not 0, the program is first requested from this script-sender port, checked for completeness, and the
  /// reverse and trajectory ports are taken from it, as the real robot does.
  uint16_t script_sender_port = 0;
  /// Ports to connect to when no program is requested.
  uint16_t reverse_port = core::DEFAULT_REVERSE_PORT;
  uint16_t trajectory_port = core::DEFAULT_TRAJECTORY_PORT;
  /// The simulated control period.
  std::chrono::milliseconds step_time = core::E_SERIES_STEP_TIME;
  /// After a halt (read timeout) or a lost connection, wait this long and start again, like an operator pressing play.
  std::chrono::milliseconds restart_pause{ 1000 };
  /// Whether to start again after STOPPED too; the real program simply ends.
  bool restart_after_stopped = false;
  /// SERVOJ follows its target at most this fast, rad/s.
  double max_joint_speed = 3.0;
  core::Vector6d initial_joint_positions{ 0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0 };
  core::LogHandler log_handler;
};

/// What the fake robot is doing, as a snapshot.
struct FakeRobotState
{
  bool connected = false;
  bool stopped = false;
  bool freedrive = false;
  bool trajectory_running = false;
  core::ControlMode mode = core::ControlMode::UNINITIALIZED;
  core::Vector6d joint_positions{};
  core::Vector6d joint_velocities{};
  /// Last SPEEDL twist and POSE target received.
  core::Vector6d last_twist{};
  core::Vector6d last_pose{};
};

/// Counters of a FakeRobot.
struct FakeRobotStatistics
{
  uint64_t frames_received = 0;
  uint64_t programs_received = 0;
  uint64_t connections = 0;
  /// Read timeouts: the real robot would stop the arm and halt.
  uint64_t halts = 0;
  uint64_t trajectory_points_received = 0;
  uint64_t trajectories_succeeded = 0;
  uint64_t trajectories_canceled = 0;
  uint64_t trajectories_failed = 0;
};

/**
 * @brief Connects to the driver like the robot program and simulates the arm.
 *
 * Reads whole frames, each with the timeout the previous frame announced (the first read blocks); on a timeout it
 * halts: disconnects, reports it, and starts again after restart_pause. On STOPPED it leaves its loop. SERVOJ tracks
 * the target under max_joint_speed, SPEEDJ integrates the velocities, SPEEDL and POSE are recorded, FORWARD executes
 * the announced points over their durations and sends the result, CANCEL stops and sends CANCELED, FREEDRIVE holds.
 * Runs its own threads; every public function may be called from any thread.
 */
class FakeRobot
{
public:
  /// Called on the robot's thread with every frame it read and its arrival time.
  using FrameCallback =
      std::function<void(const core::ReverseFrame& frame, std::chrono::system_clock::time_point received)>;

  FakeRobot(FakeRobotConfig config, FrameCallback frame_callback = {});
  /// Stops all threads and closes the connections.
  ~FakeRobot();

  FakeRobot(const FakeRobot&) = delete;
  FakeRobot& operator=(const FakeRobot&) = delete;

  /// Starts connecting (no-op when running).
  void start();
  /// Disconnects and stops (no-op when stopped).
  void stop();

  /// Stops reading frames for @p duration while staying connected, to test that the driver copes (and, past the
  /// read timeout, that the robot halts).
  void pauseReading(std::chrono::milliseconds duration);

  FakeRobotState state() const;
  FakeRobotStatistics statistics() const;

private:
  void run();
  bool connectSession();
  bool requestProgram(uint16_t& reverse_port, uint16_t& trajectory_port);
  void readFrames();
  void handleFrame(const core::ReverseFrame& frame);
  void startTrajectory(int32_t point_count);
  void endTrajectory(core::TrajectoryResult result, bool join);
  void runTrajectory(int32_t point_count, uint64_t generation);
  void simulate();
  void closeSession();
  bool sleepWhileRunning(std::chrono::milliseconds duration);
  void log(core::LogLevel level, const std::string& message) const;

  const FakeRobotConfig config_;
  const FrameCallback frame_callback_;

  std::atomic<bool> running_{ false };
  std::thread robot_thread_;
  std::thread simulation_thread_;
  std::thread trajectory_thread_;
  std::mutex wake_mutex_;
  std::condition_variable wake_;

  RobotSocket reverse_socket_;
  RobotSocket trajectory_socket_;
  std::mutex trajectory_write_mutex_;

  mutable std::mutex state_mutex_;
  FakeRobotState state_;
  core::Vector6d servo_target_{};
  uint64_t trajectory_generation_ = 0;
  std::chrono::steady_clock::time_point resume_reading_at_;

  mutable std::mutex statistics_mutex_;
  FakeRobotStatistics statistics_;
};

}  // namespace fake_robot
}  // namespace ur_reverse_interface
