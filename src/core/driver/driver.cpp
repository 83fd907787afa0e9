#include "ur_reverse_interface/core/driver/driver.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr const char* LOST_ON_DISCONNECT =
    "the robot program disconnected while the trajectory ran (protective stop, stop on the pendant, program halt, or "
    "the network); the robot did not report a result";
constexpr const char* SAFETY_STOP_REASON =
    "the robot's safety system stopped it (see its safety mode); motion waits until it is NORMAL or REDUCED again";
}  // namespace

Driver::Driver(DriverConfig config, DriverCallbacks callbacks)
  : config_(std::move(config)), callbacks_(std::move(callbacks))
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
  ServerGenerationEvents& server_events = *this;
  ServerSupervisorEvents& supervisor_events = *this;
  servers_ = std::make_unique<ServerSupervisor>(
      ServerSupervisorConfig{ config_.step_time, config_.bind_address, config_.program_template, config_.retry_interval,
                              io_thread_, config_.log_handler },
      server_events, supervisor_events);
  RobotStateLink::Callbacks link;
  link.on_safety_change = [this](bool stopped, int32_t mode) { onSafetyChange(stopped, mode); };
  link.on_safety_stop_forgotten = [this] { onSafetyStopForgotten(); };
  link.on_robot_step = [this](Clock::time_point now) { return onRobotStep(now); };
  link.on_state = callbacks_.on_robot_state;
  link.on_stream = callbacks_.on_robot_state_stream;
  robot_state_ = std::make_unique<RobotStateLink>(io_thread_, config_.step_time, config_.log_handler, link);
  trajectories_ = std::make_unique<TrajectoryLink>(
      io_thread_, *servers_, *robot_state_, config_.log_handler,
      TrajectoryRunner::Callbacks{ callbacks_.on_trajectory_result, callbacks_.on_trajectory_started });
  tool_contact_ = std::make_unique<ToolContactLink>(io_thread_, *servers_, config_.step_time, config_.log_handler,
                                                    callbacks_.on_tool_contact_result);
  headless_program_ = std::make_unique<HeadlessProgramSender>(
      *io_thread_,
      HeadlessProgramSenderConfig{ config_.program_template, config_.secondary_interface_port,
                                   config_.secondary_interface_timeout, config_.retry_interval, config_.log_handler });
}

Driver::~Driver()
{
  trajectories_->close();
  tool_contact_->close();
  servers_->close();
  headless_program_->close();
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
  if (const std::optional<SettingsRefusal> refusal = checkDriverSettings(settings, config_.step_time))
  {
    ++counters_.refused_settings;
    const bool running = servers_->refused(refusal->stopped_because);
    log(LogLevel::ERROR, std::string("refused ") + refusal->what + ": " + refusal->status.reason() +
                             (running ? "; the previous settings stay in effect" : "; the servers stay stopped"));
    return refusal->status;
  }
  const SupervisedSettings supervised = servers_->configure(settings);
  if (!supervised.accepted)
  {
    return supervised.status;
  }
  const Status client = applyRobotStateSettings();
  return supervised.status.ok() ? client : supervised.status;
}

void Driver::stopServers()
{
  servers_->stop();
  (void)applyRobotStateSettings();
}

Status Driver::applyRobotStateSettings()
{
  // On the I/O thread, one after another: the last one applies the newest settings, whichever caller made them.
  Status applied = Status::success();
  io_thread_->runAndWait([&] {
    RobotStateSettings robot_state;
    std::string robot_ip;
    bool wanted = false;
    servers_->withServers([&](const RunningServers& running) {
      robot_state = running.settings.robot_state;
      robot_state.enabled = robot_state.enabled && running.wanted;
      robot_ip = running.settings.robot_ip;
      wanted = running.wanted;
    });
    // Settings that turn the robot state off forget a safety stop seen last; stopped servers keep it for the next ones
    // until a fresh state says otherwise.
    applied = robot_state_->apply(robot_state, robot_ip, wanted);
  });
  return applied;
}

const char* Driver::safetyStopReason() const
{
  return robot_state_->safetyStopped() ? SAFETY_STOP_REASON : nullptr;
}

void Driver::onServersStarted(ServerGeneration& servers, const DriverSettings& settings)
{
  if (callbacks_.on_servers_changed)
  {
    callbacks_.on_servers_changed(servers.ports());
  }
  if (!config_.headless_mode)
  {
    return;
  }
  if (settings.robot_ip.empty())
  {
    log(LogLevel::ERROR, "headless_mode needs robot_ip, the address to send the robot program to; not sending it");
    return;
  }
  headless_program_->send(servers.program(), settings.robot_ip);
}

void Driver::onServersRetired()
{
  headless_program_->forget();  // a send for them stops, and is not retried
}

void Driver::onServersClosed(const std::vector<uint64_t>& lost, bool stopped)
{
  tool_contact_->onServersClosed(stopped);
  if (callbacks_.on_servers_changed)
  {
    callbacks_.on_servers_changed(ServerPorts{});
  }
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(false);
  }
  trajectories_->onServersClosed(lost, stopped);
}

void Driver::onFailedStartClosed()
{
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(false);
  }
}

bool Driver::onRobotStep(Clock::time_point now)
{
  const double step = std::chrono::duration<double>(config_.step_time).count();
  return servers_->withServers([&](const RunningServers& running) {
    return running.servers && std::fabs(running.settings.streaming.control_rate * step - 1.0) < 1e-6 &&
           running.servers->loop().onRobotStep(now);
  });
}

void Driver::onSafetyStopForgotten()
{
  servers_->withServers([](const RunningServers& running) {
    if (running.servers)
    {
      running.servers->loop().releaseMotion(MotionHold::SAFETY_STOP);
    }
  });
  log(LogLevel::WARN, "the robot state is no longer read: motion is no longer held for the safety stop last seen");
}

void Driver::onSafetyChange(bool stopped, int32_t mode)
{
  servers_->withServers([&](const RunningServers& running) {
    std::vector<uint64_t> abandoned;
    if (running.servers && !stopped)
    {
      running.servers->loop().releaseMotion(MotionHold::SAFETY_STOP);
    }
    else if (running.servers)
    {
      running.servers->loop().holdMotion(SAFETY_STOP_REASON, MotionHold::SAFETY_STOP);
      abandoned = running.servers->loop().abandonTrajectories();
    }
    if (stopped)
    {
      trajectories_->endedBySafetyStop(abandoned, mode);
    }
  });
}

std::optional<rtde::RobotState> Driver::robotState() const
{
  return robot_state_->state();
}

bool Driver::safetyStopped() const
{
  return robot_state_->safetyStopped();
}

void Driver::onRobotProgramConnection(ServerGeneration& generation, bool connected, uint64_t connection_id)
{
  const std::vector<uint64_t> lost = generation.loop().setRobotConnected(connected, connection_id);
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(connected);
  }
  trajectories_->lost(lost, LOST_ON_DISCONNECT);
}

void Driver::onTrajectoryResult(ServerGeneration& generation, TrajectoryResult result)
{
  trajectories_->onResult(generation, result);
}

void Driver::onTrajectorySocketClosed(ServerGeneration& generation)
{
  // No result can come on a closed trajectory socket: what runs is ended here, and a CANCEL goes to the robot program
  // in case its reverse socket is still open. Usually the whole program goes (this socket first or the reverse one):
  // one reason for both.
  trajectories_->lost(generation.loop().abandonTrajectories(false), LOST_ON_DISCONNECT);
}

void Driver::onToolContactResult(ServerGeneration& generation, ToolContactResult result)
{
  tool_contact_->onResult(result, generation);
}

void Driver::onScriptCommandSocketClosed(ServerGeneration& generation)
{
  tool_contact_->onSocketClosed(generation);
}

void Driver::onFrameSent(const ReverseFrame& frame)
{
  if (callbacks_.on_frame_sent)
  {
    callbacks_.on_frame_sent(frame);
  }
}

template <typename Action>
Status Driver::withLoop(Action&& action)
{
  return servers_->withServers([&](const RunningServers& running) {
    return running.servers ? action(running.servers->loop()) : running.down();
  });
}

template <typename Action>
Status Driver::withScriptCommands(Action&& action)
{
  return servers_->withServers([&](const RunningServers& running) {
    return running.servers ? action(running.servers->scriptCommands()) : running.down();
  });
}

Status Driver::setRealtimeCommand(ControlMode mode, const Vector6d& values, Clock::time_point received)
{
  return withLoop([&](StreamingLoop& loop) { return loop.setRealtimeCommand(mode, values, received); });
}

Status Driver::executeTrajectory(const std::vector<TrajectoryPoint>& points, uint64_t owner)
{
  return trajectories_->execute(points, owner);
}

Status Driver::cancelTrajectory()
{
  return trajectories_->cancel();
}

Status Driver::cancelTrajectoryOf(uint64_t owner)
{
  return trajectories_->cancelOf(owner);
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
  const Status running = servers_->withServers([&](const RunningServers& servers) {
    if (!servers.servers)
    {
      return servers.down();
    }
    program = servers.servers->program();
    robot_ip = servers.servers->robotIp();
    return Status::success();
  });
  if (!running.ok())
  {
    return running;
  }
  if (robot_ip.empty())
  {
    return Status::failure("sending the program to the robot needs robot_ip");
  }
  return headless_program_->sendNow(program, robot_ip);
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
  return tool_contact_->start();
}

Status Driver::endToolContact()
{
  return tool_contact_->end(true);
}

Status Driver::cancelToolContact()
{
  return tool_contact_->end(false);
}

ToolContactState Driver::toolContactState() const
{
  return tool_contact_->state();
}

bool Driver::robotConnected() const
{
  return servers_->withServers(
      [](const RunningServers& running) { return running.servers && running.servers->loop().robotConnected(); });
}

bool Driver::trajectoryConnected() const
{
  return servers_->withServers([](const RunningServers& running) {
    return running.servers && running.servers->reverseInterface().isRobotConnected() &&
           running.servers->trajectoryInterface().isRobotConnected();
  });
}

bool Driver::scriptCommandConnected() const
{
  return servers_->withServers([](const RunningServers& running) {
    return running.servers && running.servers->scriptCommands().isRobotConnected();
  });
}

ControlMode Driver::activeMode() const
{
  if (toolContactState() == ToolContactState::IN_CONTACT)
  {
    return ControlMode::TOOL_IN_CONTACT;
  }
  return servers_->withServers([](const RunningServers& running) {
    return running.servers ? running.servers->loop().activeMode() : ControlMode::UNINITIALIZED;
  });
}

DriverStatistics Driver::statistics() const
{
  DriverStatistics statistics = counters_;
  addTo(statistics, servers_->counters());
  addTo(statistics, trajectories_->counters());
  addTo(statistics, headless_program_->counters());
  addTo(statistics, toolContactState(), tool_contact_->counters());
  servers_->withServers([&](const RunningServers& running) {
    statistics.servers_running = running.servers != nullptr;
    statistics.start_error = running.start_error;
    statistics.robot_ip = running.settings.robot_ip;
    if (running.servers)
    {
      running.servers->reportTo(statistics);
    }
  });
  addTo(statistics, robot_state_->statistics());
  return statistics;
}

}  // namespace core
}  // namespace ur_reverse_interface
