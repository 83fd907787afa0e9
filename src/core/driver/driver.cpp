#include "ur_reverse_interface/core/driver/driver.h"

#include <cmath>
#include <limits>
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
constexpr const char* LOST_ON_RESTART =
    "the driver restarted its servers for new settings while the trajectory ran; the robot program must reconnect";
constexpr const char* LOST_ON_STOP = "the driver stopped its servers while the trajectory ran";
constexpr const char* CONTACT_LOST_ON_DISCONNECT =
    "the robot program left the script command socket while tool contact detection was on; the robot did not report";
constexpr const char* CONTACT_LOST_ON_STOP = "the driver stopped its servers while tool contact detection was on";
constexpr const char* SAFETY_STOP_REASON =
    "the robot's safety system stopped it (see its safety mode); motion waits until it is NORMAL or REDUCED again";
}  // namespace

/// The driver's timers, on the I/O thread and touched there only.
struct Driver::Timers
{
  Timers(IoThread& io_thread, Driver& driver)
    : cancel_answers(io_thread, [&driver] { driver.onCancelAnswersDue(); }),
      tool_contact_answer(io_thread, [&driver] { driver.onToolContactAnswerDue(); })
  {
  }

  /// Due when the robot's answers to a CANCEL are, and its answer to the END of tool contact (ConfirmationWatch).
  IoTimer cancel_answers;
  IoTimer tool_contact_answer;
  /// Set by the destructor: nothing is armed any more.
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
  trajectories_ = std::make_unique<TrajectoryRunner>(
      config_.log_handler,
      TrajectoryRunner::Callbacks{ callbacks_.on_trajectory_result, callbacks_.on_trajectory_started });
  timers_ = std::make_unique<Timers>(*io_thread_, *this);
  headless_program_ = std::make_unique<HeadlessProgramSender>(
      *io_thread_,
      HeadlessProgramSenderConfig{ config_.program_template, config_.secondary_interface_port,
                                   config_.secondary_interface_timeout, config_.retry_interval, config_.log_handler });
  RobotStateLink::Callbacks link;
  link.on_safety_change = [this](bool stopped, int32_t mode) { onSafetyChange(stopped, mode); };
  link.on_safety_stop_forgotten = [this] { onSafetyStopForgotten(); };
  link.on_robot_step = [this](Clock::time_point now) { return onRobotStep(now); };
  link.on_state = callbacks_.on_robot_state;
  link.on_stream = callbacks_.on_robot_state_stream;
  robot_state_ = std::make_unique<RobotStateLink>(io_thread_, config_.step_time, config_.log_handler, link);
  ToolContact::Callbacks contact;
  contact.on_result = callbacks_.on_tool_contact_result;
  contact.on_answer_due = [this](ToolContact::Clock::time_point due) {
    if (!timers_->closed)
    {
      timers_->tool_contact_answer.armAt(due);
    }
  };
  tool_contact_ =
      std::make_unique<ToolContact>(config_.step_time, DEFAULT_CONFIRMATION_TIMEOUT, config_.log_handler, contact);
  ServerGenerationEvents& server_events = *this;
  ServerSupervisorEvents& supervisor_events = *this;
  servers_ = std::make_unique<ServerSupervisor>(
      ServerSupervisorConfig{ config_.step_time, config_.bind_address, config_.program_template, config_.retry_interval,
                              io_thread_, config_.log_handler },
      server_events, supervisor_events);
}

Driver::~Driver()
{
  io_thread_->runAndWait([this] {
    timers_->closed = true;
    timers_->cancel_answers.cancel();
    timers_->tool_contact_answer.cancel();
  });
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
  io_thread_->post([this, timeout = settings.confirmation_timeout] { tool_contact_->setConfirmationTimeout(timeout); });
  const Status client = applyRobotStateSettings(true);
  return supervised.status.ok() ? client : supervised.status;
}

void Driver::stopServers()
{
  servers_->stop();
  // A safety stop seen last still holds the next servers until a fresh state says otherwise.
  (void)applyRobotStateSettings(false);
}

Status Driver::applyRobotStateSettings(bool forget_safety_stop)
{
  // On the I/O thread, one after another: the last one applies the newest settings, whichever caller made them.
  Status applied = Status::success();
  io_thread_->runAndWait([&] {
    RobotStateSettings robot_state;
    std::string robot_ip;
    servers_->withServers([&](const RunningServers& running) {
      robot_state = running.settings.robot_state;
      robot_state.enabled = robot_state.enabled && running.wanted;
      robot_ip = running.settings.robot_ip;
    });
    applied = robot_state_->apply(robot_state, robot_ip, forget_safety_stop);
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
  // On the I/O thread, where every other result is delivered: the owner gets them one at a time, in order.
  io_thread_->runAndWait([&] {
    tool_contact_->lost(
        stopped ? CONTACT_LOST_ON_STOP : "the driver restarted its servers while tool contact detection was on",
        nullptr);
  });
  if (callbacks_.on_servers_changed)
  {
    callbacks_.on_servers_changed(ServerPorts{});
  }
  if (callbacks_.on_robot_program_state)
  {
    callbacks_.on_robot_program_state(false);
  }
  if (!lost.empty())
  {
    io_thread_->runAndWait([&] { trajectories_->lost(lost, stopped ? LOST_ON_STOP : LOST_ON_RESTART); });
  }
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
      trajectories_->endedBySafetyStop(abandoned, rtde::safetyModeName(mode));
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
  tool_contact_->lost(CONTACT_LOST_ON_DISCONNECT, &generation);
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
  if (points.empty() || points.size() > static_cast<std::size_t>(std::numeric_limits<int32_t>::max()))
  {
    trajectories_->refused();
    return Status::failure("a trajectory needs between 1 and 2^31-1 points, not " + std::to_string(points.size()));
  }
  std::lock_guard<std::mutex> one_trajectory_at_a_time(trajectory_mutex_);
  const std::optional<rtde::RobotState> state = robotState();
  std::optional<Vector6d> arm_target;
  if (state && state->has(rtde::OutputVariable::TARGET_Q) && rtde::jointTargetsAtRest(*state).value_or(false))
  {
    arm_target = state->target_q;
  }
  return servers_->withServers([&](const RunningServers& running) {
    if (!running.servers)
    {
      trajectories_->refused();
      return running.down();
    }
    return trajectories_->start(*running.servers, points, owner, arm_target, running.settings.program.max_joint_speed);
  });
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
  return servers_->withServers([&](const RunningServers& running) {
    if (!running.servers || running.servers->loop().newestOutstandingTrajectory() != owner)
    {
      return Status::success();  // nothing of the owner's is left to cancel
    }
    return cancelOn(running.servers->loop());
  });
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
  return requestToolContact(ToolContactRequest::START);
}

Status Driver::endToolContact()
{
  return requestToolContact(ToolContactRequest::END);
}

Status Driver::cancelToolContact()
{
  return requestToolContact(ToolContactRequest::END_WATCH_ONLY);
}

Status Driver::requestToolContact(ToolContactRequest request)
{
  const bool start = request == ToolContactRequest::START;
  // Decided on the I/O thread for the script command connection there is then: sent only to it, so that a START
  // decided for a connection that went meanwhile (its loss already told) does not reach the next one.
  Status result = Status::success();
  uint64_t generation = 0;
  uint64_t connection = 0;
  io_thread_->runAndWait([&] {
    result = start ? tool_contact_->beginStart() : tool_contact_->beginEnd(request == ToolContactRequest::END);
    servers_->withServers([&](const RunningServers& running) {
      generation = running.servers ? running.servers->serial() : 0;
      connection = running.servers ? running.servers->scriptCommands().robotConnection().id : 0;
    });
  });
  if (!result.ok())
  {
    return result;
  }
  try
  {
    result = servers_->withServers([&](const RunningServers& running) {
      if (!running.servers)
      {
        return running.down();
      }
      if (running.servers->serial() != generation || connection == 0)
      {
        return Status::failure(std::string("cannot send ") + (start ? "START_TOOL_CONTACT" : "END_TOOL_CONTACT") +
                               (connection == 0 ? ": no robot program is connected to the script command socket"
                                                : ": the servers restarted meanwhile"));
      }
      return start ? running.servers->sendToolContactStart(connection)
                   : running.servers->sendToolContactEnd(connection);
    });
  }
  catch (const std::exception& error)
  {
    result = Status::failure(std::string("tool contact: ") + error.what());  // the request must still be finished
  }
  io_thread_->runAndWait([&] {
    if (start)
    {
      tool_contact_->finishStart(result);
      return;
    }
    servers_->withServers([&](const RunningServers& running) {
      tool_contact_->finishEnd(
          result, running.servers && running.servers->serial() == generation ? running.servers : nullptr, Clock::now());
    });
  });
  return result;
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
  const std::optional<IoTimer::Clock::time_point> due = servers_->withServers([](const RunningServers& running) {
    return running.servers ? running.servers->loop().cancelAnswerDue() : std::nullopt;
  });
  armOrCancel(timers_->cancel_answers, due);
}

void Driver::onCancelAnswersDue()
{
  if (timers_->closed)
  {
    return;
  }
  servers_->withServers([&](const RunningServers& running) {
    if (running.servers)
    {
      trajectories_->endUnansweredCancels(*running.servers, Clock::now());
    }
  });
  armCancelAnswers();
}

void Driver::onToolContactAnswerDue()
{
  if (timers_->closed)
  {
    return;
  }
  servers_->withServers(
      [&](const RunningServers& running) { tool_contact_->checkAnswer(Clock::now(), running.servers); });
  armOrCancel(timers_->tool_contact_answer, tool_contact_->answerDue());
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
