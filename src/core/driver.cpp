#include "ur_reverse_interface/core/driver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "format_number.h"
#include "ur_reverse_interface/core/read_timeout.h"
#include "ur_reverse_interface/core/spline_speed.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr const char* LOST_ON_DISCONNECT =
    "the robot program disconnected while the trajectory ran (protective stop, stop on the pendant, program halt, or "
    "the network); the robot did not report a result";
constexpr const char* LOST_ON_RESTART =
    "the driver restarted its servers for new settings while the trajectory ran; the robot program must reconnect";
constexpr const char* LOST_ON_STOP = "the driver stopped its servers while the trajectory ran";
constexpr const char* CONTACT_LOST_ON_DISCONNECT =
    "the robot program left the script command socket while tool contact detection was on; the robot did not report";
constexpr const char* CONTACT_LOST_ON_STOP = "the driver stopped its servers while tool contact detection was on";
constexpr const char* SAFETY_STOP_REASON =
    "the robot's safety system stopped it (see its safety mode); motion waits until it is NORMAL or REDUCED again";

std::string yesNo(bool value)
{
  return value ? "yes" : "no";
}
}  // namespace

/// The driver's timers and its headless program send, on the I/O thread and touched there only.
struct Driver::Timers
{
  Timers(IoThread& io_thread, Driver& driver)
    : start_retry(io_thread, [&driver] { driver.retryStart(); }),
      cancel_answers(io_thread, [&driver] { driver.onCancelAnswersDue(); }),
      tool_contact_answer(io_thread, [&driver] { driver.onToolContactAnswerDue(); }),
      program_send_retry(io_thread, [&driver] { driver.sendProgram(); })
  {
  }

  IoTimer start_retry;
  /// Due when the robot's answers to a CANCEL are, and its answer to the END of tool contact (ConfirmationWatch).
  IoTimer cancel_answers;
  IoTimer tool_contact_answer;
  IoTimer program_send_retry;
  /// Headless mode: the program to send, for the servers of which generation, to which address.
  uint64_t program_generation = 0;
  RobotProgramSettings program;
  std::string program_robot_ip;
  ProgramSend program_send;
  /// Set by the destructor: nothing is armed or started any more.
  bool closed = false;
};

namespace
{
void armOrCancel(IoTimer& timer, const std::optional<IoTimer::Clock::time_point>& due)
{
  if (due)
  {
    timer.armAt(*due);
  }
  else
  {
    timer.cancel();
  }
}
}  // namespace

Driver::Driver(DriverConfig config, DriverCallbacks callbacks)
  : config_(std::move(config)), callbacks_(std::move(callbacks)), program_send_throttle_(std::chrono::seconds(10))
{
  if (config_.program_template.empty())
  {
    throw std::invalid_argument("the driver needs a robot program template; it is empty");
  }
  if (config_.step_time < std::chrono::milliseconds(1) || config_.step_time > std::chrono::milliseconds(200))
  {
    throw std::invalid_argument("step_time " + std::to_string(config_.step_time.count()) +
                                " ms is outside [1, 200] ms");
  }
  io_thread_ = std::make_shared<IoThread>("ur_io", config_.log_handler);
  timers_ = std::make_unique<Timers>(*io_thread_, *this);
  RobotStateLink::Callbacks link;
  link.on_safety_change = [this](bool stopped, int32_t mode) { onSafetyChange(stopped, mode); };
  link.on_safety_stop_forgotten = [this] { onSafetyStopForgotten(); };
  link.on_robot_step = [this](Clock::time_point now) { return onRobotStep(now); };
  link.on_state = callbacks_.on_robot_state;
  link.on_stream = callbacks_.on_robot_state_stream;
  robot_state_ = std::make_unique<RobotStateLink>(io_thread_, config_.step_time, config_.log_handler, link);
  ToolContact::Callbacks contact;
  contact.on_result = callbacks_.on_tool_contact_result;
  contact.on_answer_due = [this](ToolContact::Clock::time_point) {
    io_thread_->post([this] { armToolContactAnswer(); });
  };
  tool_contact_ =
      std::make_unique<ToolContact>(config_.step_time, DEFAULT_CONFIRMATION_TIMEOUT, config_.log_handler, contact);
}

Driver::~Driver()
{
  io_thread_->runAndWait([this] {
    timers_->closed = true;
    timers_->start_retry.cancel();
    timers_->cancel_answers.cancel();
    timers_->tool_contact_answer.cancel();
    timers_->program_send_retry.cancel();
    timers_->program_send.cancel("the driver is shutting down");
  });
  stopServers();
  // Nothing uses the thread any more: what is still pending there is only the completions of what was closed.
  io_thread_->stop();
}

void Driver::log(LogLevel level, const std::string& message) const
{
  logTo(config_.log_handler, level, message);
}

Status Driver::configure(const DriverSettings& settings)
{
  // All of it before anything changes: a refused value leaves the running servers, the connected robot and the
  // settings in effect as they were.
  struct Check
  {
    const char* what;
    Status status;
    /// Why nothing runs when the refused settings were the first (nothing in effect to keep).
    const char* stopped_because;
  };
  const Check checks[] = {
    { "the streaming settings", validateStreamingConfig(settings.streaming, config_.step_time),
      "refused the streaming settings: " },
    { "the robot program settings", validateRobotProgramTuning(settings.program),
      "script sender: the robot program is not usable: " },
    { "the robot state settings", validateRobotStateSettings(settings), "refused the robot state settings: " },
    { "the confirmation timeout", validateConfirmationTimeout(settings), "refused the confirmation timeout: " },
  };
  for (const auto& [what, status, stopped_because] : checks)
  {
    if (!status.ok())
    {
      ++counters_.refused_settings;
      const std::string refusal = std::string("refused ") + what + ": " + status.reason();
      bool running = false;
      {
        std::unique_lock<std::shared_mutex> lock(servers_mutex_);
        running = servers_ != nullptr;
        if (!running)
        {
          start_error_ = stopped_because + status.reason();
        }
      }
      log(LogLevel::ERROR,
          refusal + (running ? "; the previous settings stay in effect" : "; the servers stay stopped"));
      return status;
    }
  }
  // Held for the whole call: the servers and the RTDE client end up on the same, newest settings.
  std::lock_guard<std::mutex> config_lock(robot_state_config_mutex_);
  Status result = Status::success();
  bool restart = false;
  RetiredServers retired;
  {
    std::unique_lock<std::shared_mutex> lock(servers_mutex_);
    if (servers_ && !settings.needsNewServers(settings_))
    {
      result = servers_->loop().setConfig(settings.streaming);
      if (!result.ok())
      {
        return result;
      }
      settings_ = settings;
      servers_->loop().setConfirmationTimeout(settings.confirmation_timeout);
      tool_contact_->setConfirmationTimeout(settings.confirmation_timeout);
    }
    else
    {
      if (servers_)
      {
        log(LogLevel::INFO, "restarting the servers for the new settings; the robot program must reconnect");
        retired = retireServersLocked();
      }
      settings_ = settings;
      tool_contact_->setConfirmationTimeout(settings.confirmation_timeout);  // the new servers' loop takes it too
      wanted_ = true;
      restart = true;
    }
  }
  if (restart)
  {
    closeRetiredServers(std::move(retired), LOST_ON_RESTART);
    RetiredServers failed_start;
    {
      std::unique_lock<std::shared_mutex> lock(servers_mutex_);
      // A start retry may have started them meanwhile, with these settings.
      result = servers_ ? Status::success() : startServersLocked(settings_, failed_start);
    }
    closeFailedStart(std::move(failed_start));
  }
  const Status client = robot_state_->apply(settings.robot_state, settings.robot_ip, true);
  return result.ok() ? client : result;
}

void Driver::stopServers()
{
  std::lock_guard<std::mutex> config_lock(robot_state_config_mutex_);
  DriverSettings without_robot_state;
  RetiredServers retired;
  {
    std::unique_lock<std::shared_mutex> lock(servers_mutex_);
    without_robot_state = settings_;
    wanted_ = false;  // a start retry that is due finds nothing to start
    start_error_.clear();
    retired = retireServersLocked();
  }
  closeRetiredServers(std::move(retired), LOST_ON_STOP);
  without_robot_state.robot_state.enabled = false;
  // A safety stop seen last still holds the next servers until a fresh state says otherwise.
  (void)robot_state_->apply(without_robot_state.robot_state, without_robot_state.robot_ip, false);
}

bool Driver::onRobotStep(Clock::time_point now)
{
  const double step = std::chrono::duration<double>(config_.step_time).count();
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && std::fabs(settings_.streaming.control_rate * step - 1.0) < 1e-6 &&
         servers_->loop().onRobotStep(now);
}

void Driver::onSafetyStopForgotten()
{
  std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
  if (servers_)
  {
    servers_->loop().releaseMotion(MotionHold::SAFETY_STOP);
  }
  log(LogLevel::WARN, "the robot state is no longer read: motion is no longer held for the safety stop last seen");
}

void Driver::onSafetyChange(bool stopped, int32_t mode)
{
  std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
  const std::string mode_name = rtde::safetyModeName(mode);
  if (!stopped)
  {
    if (servers_)
    {
      servers_->loop().releaseMotion(MotionHold::SAFETY_STOP);
    }
    safety_release_log_throttle_.log(config_.log_handler, LogLevel::INFO, [&] {
      return "the robot's safety mode is " + mode_name + " again: motion commands are accepted";
    });
    return;
  }
  ++counters_.safety_stops;
  std::vector<uint64_t> abandoned;
  if (servers_)
  {
    servers_->loop().holdMotion(SAFETY_STOP_REASON, MotionHold::SAFETY_STOP);
    abandoned = servers_->loop().abandonTrajectories();
  }
  safety_stop_log_throttle_.log(config_.log_handler, LogLevel::ERROR, [&] {
    return "the robot's safety system stopped it (safety mode " + mode_name +
           "): the running command is dropped and motion commands are refused until it is NORMAL or REDUCED again";
  });
  failTrajectories(abandoned, "the robot stopped in safety mode " + mode_name + " while the trajectory ran",
                   counters_.trajectories_ended_by_safety_stop);
}

std::optional<rtde::RobotState> Driver::robotState() const
{
  return robot_state_->state();
}

bool Driver::safetyStopped() const
{
  return robot_state_->safetyStopped();
}

Status Driver::startServersLocked(const DriverSettings& settings, RetiredServers& failed_start)
{
  RobotProgramSettings program = settings.program;
  program.reverse_port = 1;  // the bound ports are filled in once known
  program.trajectory_port = 1;
  program.script_command_port = 1;
  program.step_time = config_.step_time;
  const Status usable = validateRobotProgramSettings(program);
  if (!usable.ok())
  {
    // Not retried: only other settings can help.
    ++counters_.failed_server_starts;
    const std::string error = "script sender: the robot program is not usable: " + usable.reason();
    if (start_error_ != error)
    {
      log(LogLevel::ERROR, "cannot start the servers: " + error + "; waiting for settings the program can run with");
    }
    start_error_ = error;
    return Status::failure("cannot start the servers: " + start_error_);
  }
  ServerGenerationSettings generation_settings;
  generation_settings.settings = settings;
  generation_settings.step_time = config_.step_time;
  generation_settings.bind_address = config_.bind_address;
  generation_settings.program_template = config_.program_template;
  generation_settings.safety_stop_reason = robot_state_->safetyStopped() ? SAFETY_STOP_REASON : nullptr;
  generation_settings.io_thread = io_thread_;
  generation_settings.log_handler = config_.log_handler;
  ServerGenerationEvents& events = *this;
  auto servers = std::make_unique<ServerGeneration>(std::move(generation_settings), events);
  try
  {
    servers->start();
  }
  catch (const std::exception& error)
  {
    // A robot may have connected to a server that had started: it is gone with the servers (closed by the caller,
    // with no lock held).
    failed_start.robot_was_connected = servers->robotConnected();
    failed_start.servers = std::move(servers);
    ++counters_.failed_server_starts;
    if (start_error_ != error.what())
    {
      log(LogLevel::ERROR, std::string("cannot start the servers: ") + error.what() + "; retrying every " +
                               std::to_string(config_.retry_interval.count()) + " ms");
    }
    start_error_ = error.what();
    scheduleStartRetry(config_.retry_interval);
    return Status::failure("cannot start the servers: " + start_error_);
  }

  servers_ = std::move(servers);
  const uint64_t generation = ++servers_generation_;
  start_error_.clear();
  ++counters_.server_starts;
  const ServerPorts ports = servers_->ports();
  log(LogLevel::INFO, "ready: reverse port " + std::to_string(ports.reverse) + ", trajectory port " +
                          std::to_string(ports.trajectory) + ", script command port " +
                          std::to_string(ports.script_command) + ", script sender port " +
                          std::to_string(ports.script_sender) + ", streaming at " +
                          std::to_string(settings.streaming.control_rate) + " Hz");
  if (callbacks_.on_servers_changed)
  {
    callbacks_.on_servers_changed(ports);
  }
  if (config_.headless_mode)
  {
    if (settings.robot_ip.empty())
    {
      log(LogLevel::ERROR, "headless_mode needs robot_ip, the address to send the robot program to; not sending it");
    }
    else
    {
      requestProgramSend(generation, servers_->program(), settings.robot_ip);
    }
  }
  return Status::success();
}

Driver::RetiredServers Driver::retireServersLocked()
{
  RetiredServers retired;
  if (!servers_)
  {
    return retired;
  }
  // The servers go without their disconnect callbacks, so the loop is told here.
  retired.lost = servers_->loop().setRobotConnected(false);
  retired.servers = std::move(servers_);
  ++servers_generation_;  // a headless program send for them is not retried
  io_thread_->post([this] {
    if (!timers_->closed)
    {
      timers_->program_send_retry.cancel();
      timers_->program_send.cancel("the servers it was for are gone");
    }
  });
  return retired;
}

void Driver::closeRetiredServers(RetiredServers retired, const std::string& why)
{
  if (!retired.servers)
  {
    return;
  }
  retired.servers.reset();
  tool_contact_->lost(why == LOST_ON_STOP ? CONTACT_LOST_ON_STOP
                                          : "the driver restarted its servers while tool contact detection was on",
                      nullptr);
  if (callbacks_.on_servers_changed)
  {
    callbacks_.on_servers_changed(ServerPorts{});
  }
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(false);
  }
  if (!retired.lost.empty())
  {
    // On the I/O thread, where every other result is delivered: the owner gets them one at a time, in order.
    io_thread_->runAndWait([&] { failTrajectories(retired.lost, why, counters_.trajectories_lost); });
  }
}

void Driver::closeFailedStart(RetiredServers failed_start)
{
  failed_start.servers.reset();
  if (failed_start.robot_was_connected && callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(false);
  }
}

void Driver::onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id)
{
  const std::vector<uint64_t> lost = generation.loop().setRobotConnected(connected, connection_id);
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(connected);
  }
  failTrajectories(lost, LOST_ON_DISCONNECT, counters_.trajectories_lost);
}

void Driver::onTrajectoryResult(ServerGeneration& generation, TrajectoryResult result)
{
  const ResultClaim claim = generation.loop().onTrajectoryResult(result);
  if (claim.whose == ResultOwner::RUNNING)
  {
    deliverTrajectoryResult(result, "", claim.owner);
    return;
  }
  if (claim.whose == ResultOwner::ABANDONED)
  {
    log(LogLevel::INFO, std::string("the robot reported ") + toString(result) +
                            " for a trajectory the driver had already ended (a safety stop, or a CANCEL it had not "
                            "answered in time)");
    return;
  }
  // Counted, not passed on: nothing the PC started is waiting for it.
  ++counters_.unexpected_trajectory_results;
  unexpected_result_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
    return std::string("the robot reported a trajectory result (") + toString(result) +
           ") while none was running; ignored";
  });
}

void Driver::onTrajectorySocketClosed(ServerGeneration& generation)
{
  // No result can come on a closed trajectory socket: what runs is ended here, and a CANCEL goes to the robot program
  // in case its reverse socket is still open. Usually the whole program goes (this socket first or the reverse one):
  // one reason for both.
  failTrajectories(generation.loop().abandonTrajectories(false), LOST_ON_DISCONNECT, counters_.trajectories_lost);
}

void Driver::onToolContactResult(ServerGeneration& generation, ToolContactResult result)
{
  tool_contact_->onResult(result, generation);
}

void Driver::onScriptCommandSocketClosed(ServerGeneration& generation)
{
  tool_contact_->lost(CONTACT_LOST_ON_DISCONNECT, &generation);
}

void Driver::onFrameSent(const ReverseFrame& frame)
{
  if (callbacks_.on_frame_sent)
  {
    callbacks_.on_frame_sent(frame);
  }
}

void Driver::failTrajectories(const std::vector<uint64_t>& owners, const std::string& reason, Counter& counted_in)
{
  if (owners.empty())
  {
    return;
  }
  counted_in += owners.size();
  log(LogLevel::WARN, std::to_string(owners.size()) + " trajectory(ies) in progress: FAILURE, " + reason);
  for (const uint64_t owner : owners)
  {
    deliverTrajectoryResult(TrajectoryResult::FAILURE, reason, owner);
  }
}

void Driver::deliverTrajectoryResult(TrajectoryResult result, const std::string& reason, uint64_t owner)
{
  if (callbacks_.on_trajectory_result)
  {
    callbacks_.on_trajectory_result(result, reason, owner);
  }
}

Status Driver::serversDown() const
{
  return Status::failure(start_error_.empty() ? std::string("the servers are stopped")
                                              : "the servers are not running: " + start_error_);
}

template <typename Action>
Status Driver::withLoop(Action&& action)
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ ? action(servers_->loop()) : serversDown();
}

template <typename Action>
Status Driver::withScriptCommands(Action&& action)
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ ? action(servers_->scriptCommands()) : serversDown();
}

Status Driver::setRealtimeCommand(ControlMode mode, const Vector6d& values, Clock::time_point received)
{
  return withLoop([&](StreamingLoop& loop) { return loop.setRealtimeCommand(mode, values, received); });
}

Status Driver::executeTrajectory(const std::vector<TrajectoryPoint>& points, uint64_t owner)
{
  if (points.empty() || points.size() > static_cast<std::size_t>(std::numeric_limits<int32_t>::max()))
  {
    ++counters_.refused_trajectories;
    return Status::failure("a trajectory needs between 1 and 2^31-1 points, not " + std::to_string(points.size()));
  }
  std::lock_guard<std::mutex> one_trajectory_at_a_time(trajectory_mutex_);
  // A spline segment the arm cannot follow is refused before anything is sent (the robot program refuses it too, but
  // only when it comes to it, after the points before it have moved the arm). The first segment starts at the arm's
  // target only when the arm rests there: one that replaces a running trajectory starts where the robot stops that.
  const std::optional<rtde::RobotState> state = robotState();
  const bool at_rest =
      state && state->has(rtde::OutputVariable::TARGET_Q) && rtde::jointTargetsAtRest(*state).value_or(false);
  const Status status = withLoop([&](StreamingLoop& loop) {
    std::optional<Vector6d> arm_target;
    if (at_rest && loop.outstandingTrajectories() == 0)
    {
      arm_target = state->target_q;
    }
    const Status feasible = checkSplineSpeeds(points, arm_target, settings_.program.max_joint_speed);
    if (!feasible.ok())
    {
      log(LogLevel::ERROR, "trajectory refused, nothing was sent: " + feasible.reason());
      return feasible;
    }
    const bool reverse = servers_->reverseInterface().isRobotConnected();
    const bool trajectory = servers_->trajectoryInterface().isRobotConnected();
    if (!reverse || !trajectory)
    {
      return Status::failure("the robot program is not connected to both sockets (reverse: " + yesNo(reverse) +
                             ", trajectory: " + yesNo(trajectory) + ")");
    }
    // Its place first: points whose START never follows would wait in the robot's socket for the next trajectory.
    uint64_t reverse_connection = 0;
    const Status reserved = loop.reserveTrajectoryStart(reverse_connection);
    if (!reserved.ok())
    {
      return reserved;
    }
    // The points go to the trajectory connection of the program that holds the reservation, and only there.
    const uint64_t trajectory_connection = servers_->trajectoryInterface().robotConnection().id;
    if (trajectory_connection == 0 || !loop.trajectoryStartReserved(reverse_connection))
    {
      loop.releaseTrajectoryStart(reverse_connection);
      return Status::failure("the robot program reconnected while the trajectory was being sent; nothing was sent");
    }
    // The points go before START: the robot reads them only after the START frame, which announces their number.
    const Status written = servers_->trajectoryInterface().sendTrajectoryPoints(points, trajectory_connection);
    if (!written.ok())
    {
      loop.releaseTrajectoryStart(reverse_connection);
      return written;
    }
    // The owner is in the loop's ledger with the START, so even a result that comes at once finds it.
    std::optional<uint64_t> replaced;
    const Status started =
        loop.startReservedTrajectory(static_cast<int32_t>(points.size()), reverse_connection, owner, &replaced);
    if (started.ok())
    {
      if (replaced)
      {
        log(LogLevel::INFO, "trajectory replaced: owner " + std::to_string(*replaced) + "'s by owner " +
                                std::to_string(owner) + "'s (0: no owner); the robot ends the one replaced (CANCELED)");
      }
      if (callbacks_.on_trajectory_started)
      {
        callbacks_.on_trajectory_started(owner, replaced);
      }
    }
    else
    {
      // The robot program reconnected or motion was held during the write, or START could not be queued: its points
      // must not wait for the next trajectory's START.
      servers_->trajectoryInterface().dropConnection(
          trajectory_connection, "the START of the trajectory just sent cannot follow its points (" + started.reason() +
                                     "); its points must not be executed by the next trajectory");
    }
    return started;
  });
  if (status.ok())
  {
    ++counters_.trajectories_started;
  }
  else
  {
    ++counters_.refused_trajectories;
  }
  return status;
}

Status Driver::cancelTrajectory()
{
  return withLoop([this](StreamingLoop& loop) { return cancelOn(loop); });
}

Status Driver::cancelOn(StreamingLoop& loop)
{
  const Status sent = loop.cancelTrajectory();
  if (sent.ok())
  {
    io_thread_->post([this] { armCancelAnswers(); });
  }
  return sent;
}

Status Driver::cancelTrajectoryOf(uint64_t owner)
{
  std::lock_guard<std::mutex> no_start_meanwhile(trajectory_mutex_);
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  if (!servers_ || servers_->loop().newestOutstandingTrajectory() != owner)
  {
    return Status::success();  // nothing of the owner's is left to cancel
  }
  return cancelOn(servers_->loop());
}

Status Driver::setFreedrive(bool active)
{
  return withLoop([active](StreamingLoop& loop) { return loop.setFreedrive(active); });
}

Status Driver::stopMotion()
{
  return withLoop([](StreamingLoop& loop) { return loop.stopMotion(); });
}

Status Driver::stopProgram()
{
  return withLoop([](StreamingLoop& loop) { return loop.stopProgram(); });
}

Status Driver::sendProgramToRobot()
{
  RobotProgramSettings program;
  std::string robot_ip;
  {
    std::shared_lock<std::shared_mutex> lock(servers_mutex_);
    if (!servers_)
    {
      return serversDown();
    }
    program = servers_->program();
    robot_ip = servers_->robotIp();
  }
  if (robot_ip.empty())
  {
    return Status::failure("sending the program to the robot needs robot_ip");
  }
  const Status sent =
      sendProgramToSecondaryInterface(robot_ip, config_.program_template, program, config_.secondary_interface_port,
                                      config_.secondary_interface_timeout);
  countProgramSend(sent, robot_ip);
  return sent;
}

Status Driver::zeroFtSensor()
{
  return withScriptCommands([](ScriptCommandInterface& commands) { return commands.zeroFtSensor(); });
}

Status Driver::setPayload(double mass, const Vector3d& center_of_gravity)
{
  return withScriptCommands(
      [&](ScriptCommandInterface& commands) { return commands.setPayload(mass, center_of_gravity); });
}

Status Driver::setTargetPayload(const TargetPayload& payload)
{
  return withScriptCommands([&](ScriptCommandInterface& commands) { return commands.setTargetPayload(payload); });
}

Status Driver::setToolVoltage(int32_t volts)
{
  return withScriptCommands([volts](ScriptCommandInterface& commands) { return commands.setToolVoltage(volts); });
}

Status Driver::setGravity(const Vector3d& gravity)
{
  return withScriptCommands([&](ScriptCommandInterface& commands) { return commands.setGravity(gravity); });
}

Status Driver::setTcpOffset(const Vector6d& tcp_offset)
{
  return withScriptCommands([&](ScriptCommandInterface& commands) { return commands.setTcpOffset(tcp_offset); });
}

Status Driver::startForceMode(const ForceModeParameters& parameters)
{
  return withScriptCommands([&](ScriptCommandInterface& commands) { return commands.startForceMode(parameters); });
}

Status Driver::endForceMode()
{
  return withScriptCommands([](ScriptCommandInterface& commands) { return commands.endForceMode(); });
}

Status Driver::setFrictionCompensation(bool enabled)
{
  return withScriptCommands(
      [enabled](ScriptCommandInterface& commands) { return commands.setFrictionCompensation(enabled); });
}

Status Driver::setFrictionScales(const Vector6d& viscous, const Vector6d& coulomb)
{
  return withScriptCommands(
      [&](ScriptCommandInterface& commands) { return commands.setFrictionScales(viscous, coulomb); });
}

Status Driver::ftRtdeInputEnable(const FtRtdeInput& input)
{
  return withScriptCommands([&](ScriptCommandInterface& commands) { return commands.ftRtdeInputEnable(input); });
}

Status Driver::startToolContact()
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return tool_contact_->start(servers_.get(), serversDown().reason());
}

Status Driver::endToolContact()
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return tool_contact_->end(servers_.get(), serversDown().reason(), true, Clock::now());
}

Status Driver::cancelToolContact()
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return tool_contact_->end(servers_.get(), serversDown().reason(), false, Clock::now());
}

ToolContactState Driver::toolContactState() const
{
  return tool_contact_->state();
}

void Driver::armCancelAnswers()
{
  if (timers_->closed)
  {
    return;
  }
  // The timer is left as it is when an answer comes: due early, it finds nothing overdue and is armed again for what
  // is still owed.
  std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
  armOrCancel(timers_->cancel_answers, servers_ ? servers_->loop().cancelAnswerDue() : std::nullopt);
}

void Driver::onCancelAnswersDue()
{
  if (timers_->closed)
  {
    return;
  }
  {
    std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
    if (servers_)
    {
      std::vector<uint64_t> abandoned;
      const std::optional<std::chrono::milliseconds> timeout =
          servers_->loop().abandonOverdueCancels(Clock::now(), abandoned);
      if (timeout && !abandoned.empty())
      {
        counters_.trajectories_cancel_unconfirmed += abandoned.size();
        failTrajectories(abandoned,
                         "the robot did not answer the trajectory CANCEL within " + std::to_string(timeout->count()) +
                             " ms (confirmation_timeout): the driver abandoned the trajectory (a CANCEL went to the "
                             "robot again; a result it still sends is ignored) and the arm may still be moving",
                         counters_.trajectories_lost);
      }
    }
  }
  armCancelAnswers();
}

void Driver::armToolContactAnswer()
{
  if (!timers_->closed)
  {
    armOrCancel(timers_->tool_contact_answer, tool_contact_->answerDue());
  }
}

void Driver::onToolContactAnswerDue()
{
  if (timers_->closed)
  {
    return;
  }
  {
    std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
    tool_contact_->checkAnswer(Clock::now(), servers_.get());
  }
  armToolContactAnswer();
}

void Driver::scheduleStartRetry(std::chrono::milliseconds after)
{
  io_thread_->post([this, after] {
    if (!timers_->closed)
    {
      timers_->start_retry.armAt(Clock::now() + after);
    }
  });
}

void Driver::retryStart()
{
  if (timers_->closed)
  {
    return;
  }
  RetiredServers failed_start;
  {
    std::unique_lock<std::shared_mutex> servers_lock(servers_mutex_);
    if (wanted_ && !servers_)
    {
      static_cast<void>(startServersLocked(settings_, failed_start));  // a failure schedules the next attempt
    }
  }
  closeFailedStart(std::move(failed_start));
}

void Driver::requestProgramSend(uint64_t generation, const RobotProgramSettings& program, const std::string& robot_ip)
{
  io_thread_->post([this, generation, program, robot_ip] {
    timers_->program_generation = generation;
    timers_->program = program;
    timers_->program_robot_ip = robot_ip;
    sendProgram();
  });
}

void Driver::sendProgram()
{
  const uint64_t generation = timers_->program_generation;
  if (timers_->closed || generation != servers_generation_.load())
  {
    return;
  }
  // One send at a time: one for servers that are gone must not reach the robot after this one.
  timers_->program_send.cancel("superseded by a send for newer servers");
  const std::string robot_ip = timers_->program_robot_ip;
  timers_->program_send = startProgramSendToSecondaryInterface(
      *io_thread_, robot_ip, config_.program_template, timers_->program, config_.secondary_interface_port,
      config_.secondary_interface_timeout, [this, generation, robot_ip](const Status& sent) {
        // The servers it was for are gone (or the driver is): nothing waits for its outcome.
        if (timers_->closed || generation != servers_generation_.load())
        {
          return;
        }
        countProgramSend(sent, robot_ip);
        if (sent.ok())
        {
          return;
        }
        program_send_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
          return "headless mode: cannot send the robot program: " + sent.reason() + "; retrying every " +
                 std::to_string(config_.retry_interval.count()) + " ms";
        });
        timers_->program_send_retry.armAt(Clock::now() + config_.retry_interval);
      });
}

void Driver::countProgramSend(const Status& sent, const std::string& robot_ip)
{
  if (sent.ok())
  {
    ++counters_.programs_sent_to_robot;
    log(LogLevel::INFO, "sent the robot program to the secondary interface at " + robot_ip + ":" +
                            std::to_string(config_.secondary_interface_port));
  }
  else
  {
    ++counters_.failed_program_sends;
  }
}

bool Driver::robotConnected() const
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && servers_->loop().robotConnected();
}

bool Driver::trajectoryConnected() const
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && servers_->reverseInterface().isRobotConnected() &&
         servers_->trajectoryInterface().isRobotConnected();
}

bool Driver::scriptCommandConnected() const
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && servers_->scriptCommands().isRobotConnected();
}

ControlMode Driver::activeMode() const
{
  if (toolContactState() == ToolContactState::IN_CONTACT)
  {
    return ControlMode::TOOL_IN_CONTACT;
  }
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ ? servers_->loop().activeMode() : ControlMode::UNINITIALIZED;
}

DriverStatistics Driver::statistics() const
{
  DriverStatistics statistics = counters_;
  statistics.tool_contact = toolContactState();
  const ToolContactCounters contact = tool_contact_->counters();
  statistics.refused_tool_contact_requests = contact.refused_requests;
  statistics.tool_contacts = contact.contacts;
  statistics.tool_contacts_lost = contact.lost;
  statistics.unexpected_tool_contact_results = contact.unexpected_results;
  statistics.tool_contact_ends_unconfirmed = contact.ends_unconfirmed;
  {
    std::shared_lock<std::shared_mutex> lock(servers_mutex_);
    statistics.servers_running = servers_ != nullptr;
    statistics.start_error = start_error_;
    statistics.robot_ip = settings_.robot_ip;
    if (servers_)
    {
      statistics.reverse_port = servers_->reverseInterface().port();
      statistics.trajectory_port = servers_->trajectoryInterface().port();
      statistics.script_sender_port = servers_->scriptSender().port();
      statistics.script_command_port = servers_->scriptCommands().port();
      statistics.script_command_connected = servers_->scriptCommands().isRobotConnected();
      statistics.robot_connected = servers_->reverseInterface().isRobotConnected();
      statistics.trajectory_connected =
          statistics.robot_connected && servers_->trajectoryInterface().isRobotConnected();
      statistics.robot_address = servers_->reverseInterface().robotConnection().address;
      statistics.active_mode = statistics.tool_contact == ToolContactState::IN_CONTACT ? ControlMode::TOOL_IN_CONTACT
                                                                                       : servers_->loop().activeMode();
      statistics.streaming_thread = servers_->loop().realtimeStatus();
      statistics.reverse = servers_->reverseInterface().statistics();
      statistics.trajectory = servers_->trajectoryInterface().statistics();
      statistics.script_sender = servers_->scriptSender().statistics();
      statistics.script_commands = servers_->scriptCommands().statistics();
      statistics.streaming = servers_->loop().statistics();
    }
  }
  const RobotStateLinkStatistics robot_state = robot_state_->statistics();
  statistics.safety_stopped = robot_state.safety_stopped;
  statistics.robot_paced = robot_state.paced;
  statistics.robot_state_enabled = robot_state.enabled;
  statistics.robot_state = robot_state.client;
  statistics.latest_robot_state = robot_state.latest;
  statistics.robot_states_non_finite = robot_state.non_finite;
  statistics.robot_states_out_of_order = robot_state.out_of_order;
  return statistics;
}

}  // namespace core
}  // namespace ur_reverse_interface
