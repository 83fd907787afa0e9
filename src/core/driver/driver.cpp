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
    : start_retry(io_thread, [&driver] { driver.retryStart(); }),
      cancel_answers(io_thread, [&driver] { driver.onCancelAnswersDue(); }),
      tool_contact_answer(io_thread, [&driver] { driver.onToolContactAnswerDue(); })
  {
  }

  IoTimer start_retry;
  /// Due when the robot's answers to a CANCEL are, and its answer to the END of tool contact (ConfirmationWatch).
  IoTimer cancel_answers;
  IoTimer tool_contact_answer;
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
  });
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
    bool running = false;
    {
      std::unique_lock<std::shared_mutex> lock(servers_mutex_);
      running = servers_ != nullptr;
      if (!running)
      {
        start_error_ = refusal->stopped_because;
      }
    }
    log(LogLevel::ERROR, std::string("refused ") + refusal->what + ": " + refusal->status.reason() +
                             (running ? "; the previous settings stay in effect" : "; the servers stay stopped"));
    return refusal->status;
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
  trajectories_->endedBySafetyStop(abandoned, mode_name);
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
      headless_program_->send(servers_->program(), settings.robot_ip);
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
  headless_program_->forget();  // a send for them stops, and is not retried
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
    io_thread_->runAndWait([&] { trajectories_->lost(retired.lost, why); });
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
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  if (!servers_)
  {
    trajectories_->refused();
    return serversDown();
  }
  return trajectories_->start(*servers_, points, owner, arm_target, settings_.program.max_joint_speed);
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
      trajectories_->endUnansweredCancels(*servers_, Clock::now());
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
  const TrajectoryCounters trajectories = trajectories_->counters();
  statistics.trajectories_started = trajectories.started;
  statistics.refused_trajectories = trajectories.refused;
  statistics.trajectories_lost = trajectories.lost;
  statistics.unexpected_trajectory_results = trajectories.unexpected_results;
  statistics.trajectories_cancel_unconfirmed = trajectories.cancel_unconfirmed;
  statistics.trajectories_ended_by_safety_stop = trajectories.ended_by_safety_stop;
  const ProgramSendCounters program_sends = headless_program_->counters();
  statistics.programs_sent_to_robot = program_sends.sent;
  statistics.failed_program_sends = program_sends.failed;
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
      servers_->reportTo(statistics);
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
