/**
 * @file driver.h
 * @brief One robot's PC side, wired in one place and free of ROS: the reverse interface, the trajectory point
 *        interface, the script sender, the script command interface, the streaming loop, and the rules between them.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/confirmation_watch.h"
#include "ur_reverse_interface/core/driver/driver_settings.h"
#include "ur_reverse_interface/core/driver/driver_statistics.h"
#include "ur_reverse_interface/core/driver/headless_program_sender.h"
#include "ur_reverse_interface/core/driver/robot_state_link.h"
#include "ur_reverse_interface/core/driver/server_generation.h"
#include "ur_reverse_interface/core/driver/server_supervisor.h"
#include "ur_reverse_interface/core/driver/tool_contact_link.h"
#include "ur_reverse_interface/core/driver/trajectory_link.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/streaming/streaming_loop.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"
#include "ur_reverse_interface/core/transport/script_sender.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

namespace ur_reverse_interface
{
namespace core
{

/// What the driver tells its owner. Each is called on a driver thread and must not call back into the Driver.
struct DriverCallbacks
{
  /// The robot program connected to the reverse socket (true) or left it, or the servers went (false).
  std::function<void(bool connected)> on_robot_program_state;
  /// A trajectory ended. @p reason empty: the robot reported @p result; else FAILURE from the driver, because the
  /// robot can no longer report (it disconnected, the servers restarted or stopped) or because the robot's safety
  /// system stopped it (a result the robot still sends for it is then ignored). @p owner: the tag executeTrajectory()
  /// was given for this trajectory (the trajectory ledger keeps it with the trajectory). One call per started
  /// trajectory, on the I/O thread, one at a time; those of one set of servers in the order they started. At a
  /// safety stop or an unanswered CANCEL the servers' shared lock is held: it must not call the Driver. configure(),
  /// stopServers() and the destructor wait for the FAILUREs of the servers they close: their caller must not hold a
  /// lock this callback takes.
  std::function<void(TrajectoryResult result, const std::string& reason, uint64_t owner)> on_trajectory_result;
  /// @p owner's trajectory started (its START is queued); @p replaced: the owner of the trajectory it replaces on the
  /// robot (the robot ends that one, CANCELED), nothing when none ran. On the thread that called executeTrajectory(),
  /// before it returns, with the driver's trajectory lock and the servers' shared lock held: no other trajectory
  /// starts until it returns, and it must not call the Driver.
  std::function<void(uint64_t owner, std::optional<uint64_t> replaced)> on_trajectory_started;
  /// Every frame written to the robot, on the thread that wrote it, one call at a time; must not block.
  std::function<void(const ReverseFrame& frame)> on_frame_sent;
  /// The servers started (with the ports they bound) or stopped (all ports 0).
  std::function<void(const ServerPorts& ports)> on_servers_changed;
  /// A tool contact detection ended. @p reason empty: the robot reported @p result (SUCCESS: contact, the driver is
  /// now IN_CONTACT; CANCELED: ended without one); else CANCELED from the driver, because the robot can no longer
  /// report (it disconnected, or the servers restarted). On the I/O thread (configure() and stopServers() wait for
  /// it there), one at a time: results come in order, each before the next tool contact request is decided.
  std::function<void(ToolContactResult result, const std::string& reason)> on_tool_contact_result;
  /// Every usable robot state the RTDE interface sent (RobotStateScreen: none with a NaN or infinite value, none out
  /// of order), on the I/O thread, with whether the driver holds motion for a safety stop; must not block.
  std::function<void(const rtde::RobotState& state, bool safety_stopped)> on_robot_state;
  /// The robot state stream started (true) or ended (false, with the reason); the client connects again by itself.
  std::function<void(bool streaming, const std::string& reason)> on_robot_state_stream;
};

/**
 * @brief One robot's PC side: owns and wires the servers the robot program connects to, the streaming loop that
 *        writes to the reverse socket, and (headless mode) the sending of the program; enforces the rules between
 *        them.
 *
 * The rules: a trajectory needs the program on both sockets; its points go before the START frame that announces
 * them, and two trajectories never interleave; a new robot connection drops every command meant for the previous
 * one; a trajectory that can no longer get a result from the robot (disconnect, server restart) ends with FAILURE
 * and the reason; a result while no trajectory runs is counted, not passed on; a change of any setting but the
 * streaming ones restarts the servers (the program must reconnect). Script commands go at once to the program's
 * current connection, never queued. Tool contact: once the robot reports a contact the running command is dropped
 * (the robot holds) and motion commands are refused until endToolContact(); a detection the robot can no longer
 * report on ends with CANCELED and the reason. With the robot state enabled, a safety stop the robot reports (RTDE
 * safety mode other than NORMAL or REDUCED) ends the running trajectories with FAILURE and the reason (a CANCEL goes to
 * the robot), drops the running command and refuses motion until the robot is back in NORMAL or REDUCED.
 *
 * A composition root with no lock or timer of its own (it makes the I/O thread its parts share): ServerSupervisor (the
 * servers' life), RobotStateLink (the robot's state, the safety stop, pacing), TrajectoryLink and ToolContactLink (what
 * runs on the servers and how it ends), HeadlessProgramSender; it wires their events and answers for the rules between
 * them.
 *
 * Threads: commands may come from any thread, concurrently; they take the servers' lock shared
 * (ServerSupervisor::withServers()), a restart exclusively. One I/O thread ("ur_io") runs every server's connections
 * and the RTDE client, delivers connection changes, results and the robot's state, retries a failed server start,
 * watches the robot's answers and sends the program in headless mode; the streaming loop has its own thread
 * ("ur_stream"). Which trajectory a result is for is the streaming loop's TrajectoryLedger's to say.
 * doc/threading.md has the lock order.
 */
class Driver : private ServerGenerationEvents, private ServerSupervisorEvents
{
public:
  using Clock = StreamingLoop::Clock;

  /// @throws std::invalid_argument for an empty program template or a step time outside [1, 200] ms.
  explicit Driver(DriverConfig config, DriverCallbacks callbacks = {});
  /// Stops the timers, the loop, the servers and the I/O thread; the ports are free when it returns.
  ~Driver();

  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  /**
   * @brief Applies @p settings: only the streaming ones changed: from the next cycle; else new servers (outstanding
   *        trajectories end with FAILURE). A start that fails (a port in use) is retried every retry_interval.
   * @return failure, changing nothing, for streaming settings the robot cannot live with (validateStreamingConfig());
   *         failure with the reason when the servers could not start: a port in use (retried), or program settings the
   *         robot program cannot run with, such as a robot_software_version too old for it (the servers stay down
   *         until settings that work come).
   */
  Status configure(const DriverSettings& settings);
  /// Stops the servers, the loop and the RTDE client until the next configure(); trajectories in progress end with
  /// FAILURE.
  void stopServers();

  /// Streams a realtime setpoint (SERVOJ, SPEEDJ, SPEEDL, POSE); @p received starts the deadman.
  Status setRealtimeCommand(ControlMode mode, const Vector6d& values, Clock::time_point received = Clock::now());
  /**
   * @brief Sends @p points on the trajectory socket, then START with their number. Needs the program on both sockets.
   * @param owner the caller's tag for this trajectory (0: none), passed back with its result (on_trajectory_result)
   *        and taken by cancelTrajectoryOf(). The streaming loop's ledger records it with the START, under one lock, so
   *        even a result that comes before this returns carries it.
   */
  Status executeTrajectory(const std::vector<TrajectoryPoint>& points, uint64_t owner = 0);
  /// Sends CANCEL for whatever trajectory runs.
  Status cancelTrajectory();
  /// Sends CANCEL only if the newest trajectory that has not ended is @p owner's (0: one started without a tag).
  /// Success without sending anything when it ended, a newer one replaced it, or no servers run (nothing of @p owner's
  /// is left to cancel: what ran on servers that went ends with FAILURE); no trajectory can start between the check
  /// and the CANCEL. Owners should tag each trajectory anew.
  Status cancelTrajectoryOf(uint64_t owner);
  Status setFreedrive(bool active);
  /// IDLE: no motion.
  Status stopMotion();
  /// STOPPED: the robot program exits.
  Status stopProgram();
  /// Sends the program for the running servers to robot_ip's secondary interface now (blocking, bounded).
  Status sendProgramToRobot();

  /// @name Script commands (ScriptCommandInterface): checked, then sent at once; failure with the reason, nothing sent.
  /// @{
  Status zeroFtSensor();
  Status setPayload(double mass, const Vector3d& center_of_gravity);
  Status setTargetPayload(const TargetPayload& payload);
  Status setToolVoltage(int32_t volts);
  Status setGravity(const Vector3d& gravity);
  Status setTcpOffset(const Vector6d& tcp_offset);
  Status startForceMode(const ForceModeParameters& parameters);
  Status endForceMode();
  Status setFrictionCompensation(bool enabled);
  Status setFrictionScales(const Vector6d& viscous, const Vector6d& coulomb);
  Status ftRtdeInputEnable(const FtRtdeInput& input);
  /// @}

  /// @name Tool contact (ToolContact): decided on the I/O thread, sent on the caller's thread with no lock held that
  /// the I/O thread waits for, so they wait for the I/O thread: not to be called with a lock held that a callback
  /// takes.
  /// @{
  /// Starts tool contact detection (OFF to WATCHING); refused while a detection is on, the tool is in contact or
  /// another tool contact request is being sent.
  Status startToolContact();
  /**
   * @brief Ends tool contact detection: WATCHING to ENDING (the robot answers CANCELED, or SUCCESS if a contact came
   *        first), or IN_CONTACT to OFF (the robot follows motion frames again; the next command starts from rest).
   */
  Status endToolContact();
  /// endToolContact() for a watch only (an action's cancel): refused once the robot reported a contact, which then
  /// holds until endToolContact().
  Status cancelToolContact();
  /// @}
  ToolContactState toolContactState() const;

  /// The newest usable robot state (RobotStateScreen) of the RTDE stream that runs; nothing otherwise (disabled, not
  /// connected, lost, none usable yet).
  std::optional<rtde::RobotState> robotState() const;
  /// The robot's safety system holds it (see DriverStatistics::safety_stopped).
  bool safetyStopped() const;

  bool robotConnected() const;
  /// The program is on both sockets: a trajectory may start.
  bool trajectoryConnected() const;
  /// The program is on the script command socket.
  bool scriptCommandConnected() const;
  /// The mode of the last frame sent; TOOL_IN_CONTACT while the tool is in contact.
  ControlMode activeMode() const;
  DriverStatistics statistics() const;
  std::chrono::milliseconds stepTime() const
  {
    return config_.step_time;
  }

private:
  /// @name The supervisor's events (ServerSupervisorEvents).
  /// @{
  const char* safetyStopReason() const override;
  void onServersStarted(ServerGeneration& servers, const DriverSettings& settings) override;
  void onServersRetired() override;
  void onServersClosed(const std::vector<uint64_t>& lost, bool stopped) override;
  void onFailedStartClosed() override;
  /// @}
  /// @name The servers' events (ServerGenerationEvents), on the I/O thread; the frames sent on the streaming thread.
  /// @{
  void onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id) override;
  void onTrajectoryResult(ServerGeneration& generation, TrajectoryResult result) override;
  void onTrajectorySocketClosed(ServerGeneration& generation) override;
  void onToolContactResult(ServerGeneration& generation, ToolContactResult result) override;
  void onScriptCommandSocketClosed(ServerGeneration& generation) override;
  void onFrameSent(const ReverseFrame& frame) override;
  /// @}
  /// @name The robot state link's callbacks, on the I/O thread.
  /// @{
  /// A usable state marks a robot step: the loop follows it while it streams at the robot's control rate.
  bool onRobotStep(Clock::time_point now);
  void onSafetyStopForgotten();
  /// The safety state changed to @p stopped (safety mode @p mode): trajectories, the running command and the hold.
  void onSafetyChange(bool stopped, int32_t mode);
  /// @}
  /// Applies the newest accepted robot state settings (off once stopServers() ran) on the I/O thread and waits for it;
  /// no lock held. The last of several callers applies the newest settings, so no lock serializes them.
  Status applyRobotStateSettings();
  template <typename Action>
  Status withLoop(Action&& action);
  template <typename Action>
  Status withScriptCommands(Action&& action);
  void log(LogLevel level, const std::string& message) const;

  const DriverConfig config_;
  const DriverCallbacks callbacks_;
  /// The robot's I/O thread: every server's connections, the timers, the RTDE client, the headless program send.
  /// Stopped last.
  std::shared_ptr<IoThread> io_thread_;
  /// The servers and the settings they follow; commands run in its withServers(). The parts below use it.
  std::unique_ptr<ServerSupervisor> servers_;
  /// The robot's state over RTDE, the safety stop and robot pacing, on the I/O thread (its getters wait for it).
  std::unique_ptr<RobotStateLink> robot_state_;
  /// Trajectories: started one at a time, cancelled, each ended for its owner.
  std::unique_ptr<TrajectoryLink> trajectories_;
  /// Tool contact detection, on the I/O thread (its state and counters from any thread).
  std::unique_ptr<ToolContactLink> tool_contact_;
  /// Headless mode's program send, and the one asked for (sendProgramToRobot()).
  std::unique_ptr<HeadlessProgramSender> headless_program_;
  /// The counters over the driver's life; statistics() fills in the rest of its snapshot.
  DriverStatistics counters_;
};

}  // namespace core
}  // namespace ur_reverse_interface
