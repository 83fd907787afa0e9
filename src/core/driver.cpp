#include "ur_reverse_interface/core/driver.h"

#include <algorithm>
#include <boost/asio.hpp>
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
constexpr const char* IN_CONTACT_REASON =
    "the tool is in contact: the robot holds and ignores motion until tool contact is ended (end_tool_contact)";

constexpr const char* SAFETY_STOP_REASON =
    "the robot's safety system stopped it (see its safety mode); motion waits until it is NORMAL or REDUCED again";

std::string yesNo(bool value)
{
  return value ? "yes" : "no";
}
}  // namespace

Status validateRobotStateSettings(const DriverSettings& settings)
{
  const RobotStateSettings& robot_state = settings.robot_state;
  if (!robot_state.enabled)
  {
    return Status::success();
  }
  if (settings.robot_ip.empty())
  {
    return Status::failure("reading the robot state needs robot_ip, the robot's address");
  }
  if (!std::isfinite(robot_state.frequency) || robot_state.frequency < 0.0)
  {
    return Status::failure("the robot state frequency must be 0 (the robot's rate) or positive, not " +
                           std::to_string(robot_state.frequency));
  }
  if (robot_state.data_timeout.count() <= 0 || robot_state.reconnect_interval.count() <= 0)
  {
    return Status::failure("the robot state data timeout and reconnect interval must be positive");
  }
  // Two states within the data timeout at least: slower, the stream would time out between two of them, end and
  // start again for ever.
  const double data_timeout_s = std::chrono::duration<double>(robot_state.data_timeout).count();
  const double slowest = 2.0 / data_timeout_s;
  if (robot_state.frequency > 0.0 && robot_state.frequency < slowest)
  {
    return Status::failure("the robot state frequency " + formatNumber(robot_state.frequency, 6) + " Hz is below " +
                           formatNumber(slowest, 6) + " Hz, two states within the data timeout (" +
                           std::to_string(robot_state.data_timeout.count()) +
                           " ms): the stream would time out between them; use 0 (the robot's rate) or at least " +
                           formatNumber(slowest, 6) + " Hz");
  }
  return Status::success();
}

Status validateConfirmationTimeout(const DriverSettings& settings)
{
  if (settings.confirmation_timeout < MIN_CONFIRMATION_TIMEOUT ||
      settings.confirmation_timeout > MAX_CONFIRMATION_TIMEOUT)
  {
    return Status::failure("the confirmation timeout must be within [" +
                           std::to_string(MIN_CONFIRMATION_TIMEOUT.count()) + ", " +
                           std::to_string(MAX_CONFIRMATION_TIMEOUT.count()) +
                           "] ms (the robot stops the arm before it answers a CANCEL), not " +
                           std::to_string(settings.confirmation_timeout.count()) + " ms");
  }
  return Status::success();
}

/// The driver's timers and its headless program send, on the I/O thread and touched there only.
struct Driver::Timers
{
  explicit Timers(boost::asio::io_context& io)
    : start_retry(io), cancel_answers(io), end_answers(io), program_send_retry(io)
  {
  }

  boost::asio::steady_timer start_retry;
  /// Due when the robot's answers to a CANCEL are, and its answer to the END of tool contact (ConfirmationWatch).
  boost::asio::steady_timer cancel_answers;
  boost::asio::steady_timer end_answers;
  boost::asio::steady_timer program_send_retry;
  ProgramSend program_send;
  /// Set by the destructor: nothing is armed or started any more.
  bool closed = false;
};

struct Driver::Servers
{
  // Declared first, destroyed last: the servers' callbacks use it.
  std::unique_ptr<StreamingLoop> loop;
  std::unique_ptr<ReverseInterface> reverse_interface;
  std::unique_ptr<TrajectoryPointInterface> trajectory_interface;
  std::unique_ptr<ScriptCommandInterface> script_commands;
  std::unique_ptr<ScriptSender> script_sender;
  /// What the script sender fills in, for sending the same program to the secondary interface.
  RobotProgramSettings program;
  std::string robot_ip;

  ~Servers()
  {
    // The loop writes to the reverse interface, so it stops before anything is torn down.
    if (loop)
    {
      loop->stop();
    }
    script_sender.reset();
    script_commands.reset();
    trajectory_interface.reset();
    reverse_interface.reset();
  }
};

DriverSettings DriverSettings::onLoopback(std::chrono::milliseconds step_time)
{
  DriverSettings settings;
  settings.reverse_port = 0;
  settings.trajectory_port = 0;
  settings.script_sender_port = 0;
  settings.script_command_port = 0;
  settings.program.pc_address = "127.0.0.1";
  settings.streaming.control_rate = 1000.0 / static_cast<double>(step_time.count());
  settings.streaming.robot_receive_timeout = shippedRobotReceiveTimeout(step_time);
  return settings;
}

bool DriverSettings::needsNewServers(const DriverSettings& other) const
{
  const RobotProgramSettings& a = program;
  const RobotProgramSettings& b = other.program;
  return reverse_port != other.reverse_port || trajectory_port != other.trajectory_port ||
         script_sender_port != other.script_sender_port || script_command_port != other.script_command_port ||
         robot_ip != other.robot_ip || a.pc_address != b.pc_address || a.servoj_gain != b.servoj_gain ||
         a.servoj_lookahead_time != b.servoj_lookahead_time || a.speedj_acceleration != b.speedj_acceleration ||
         a.speedl_acceleration != b.speedl_acceleration || a.max_joint_speed != b.max_joint_speed ||
         a.robot_software_version != b.robot_software_version;
}

const char* toString(ToolContactState state)
{
  switch (state)
  {
    case ToolContactState::OFF:
      return "OFF";
    case ToolContactState::WATCHING:
      return "WATCHING";
    case ToolContactState::ENDING:
      return "ENDING";
    case ToolContactState::IN_CONTACT:
      return "IN_CONTACT";
  }
  return "unknown";
}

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
  timers_ = std::make_unique<Timers>(io_thread_->context());
}

Driver::~Driver()
{
  io_thread_->runAndWait([this] {
    timers_->closed = true;
    timers_->start_retry.cancel();
    timers_->cancel_answers.cancel();
    timers_->end_answers.cancel();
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
      result = servers_->loop->setConfig(settings.streaming);
      if (!result.ok())
      {
        return result;
      }
      settings_ = settings;
      applyConfirmationTimeout(settings.confirmation_timeout);
    }
    else
    {
      if (servers_)
      {
        log(LogLevel::INFO, "restarting the servers for the new settings; the robot program must reconnect");
        retired = retireServersLocked();
      }
      settings_ = settings;
      applyConfirmationTimeout(settings.confirmation_timeout);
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
  const Status client = applyRobotStateSettingsLocked(settings, true);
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
  (void)applyRobotStateSettingsLocked(without_robot_state, false);
}

Status Driver::applyRobotStateSettingsLocked(const DriverSettings& settings, bool forget_safety_stop)
{
  pace_streaming_ = settings.robot_state.pace_streaming;  // takes effect without a new client
  RobotStateSettings wanted = settings.robot_state;
  wanted.pace_streaming = true;
  std::unique_ptr<RtdeClient> previous;
  {
    std::lock_guard<std::mutex> lock(robot_state_mutex_);
    RobotStateSettings running = robot_state_settings_;
    running.pace_streaming = true;
    if (wanted == running && settings.robot_ip == robot_state_ip_ &&
        (rtde_client_ != nullptr) == settings.robot_state.enabled)
    {
      return Status::success();
    }
    previous = std::move(rtde_client_);
    robot_state_settings_ = settings.robot_state;
    robot_state_ip_ = settings.robot_ip;
  }
  // Closed with no lock held but robot_state_config_mutex_ (closing waits for the I/O thread).
  previous.reset();
  {
    std::lock_guard<std::mutex> lock(robot_state_mutex_);
    latest_usable_state_.reset();  // the previous client's (maybe another robot's)
  }
  // A safety stop's end waits for 20 ms of states that allow motion (RobotStateScreen says why): 10 at 500 Hz.
  const double state_rate = settings.robot_state.frequency > 0.0
                                ? settings.robot_state.frequency
                                : 1.0 / std::chrono::duration<double>(config_.step_time).count();
  state_screen_ =
      RobotStateScreen(static_cast<uint32_t>(std::max(1.0, std::round(0.02 * state_rate))), safety_stopped_.load());
  if (!settings.robot_state.enabled)
  {
    if (forget_safety_stop)
    {
      // On the I/O thread, where every safety change is made: one after another, in order.
      io_thread_->runAndWait([this] {
        if (!safety_stopped_.exchange(false))
        {
          return;
        }
        std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
        if (servers_)
        {
          servers_->loop->releaseMotion(MotionHold::SAFETY_STOP);
        }
        log(LogLevel::WARN,
            "the robot state is no longer read: motion is no longer held for the safety stop last seen");
      });
    }
    return Status::success();
  }
  RtdeClientConfig config;
  config.robot_ip = settings.robot_ip;
  config.port = settings.robot_state.port;
  config.frequency = settings.robot_state.frequency;
  config.data_timeout = settings.robot_state.data_timeout;
  config.reconnect_interval = settings.robot_state.reconnect_interval;
  config.log_handler = config_.log_handler;
  config.io_thread = io_thread_;
  RtdeClient::Callbacks callbacks;
  callbacks.on_state = [this](const rtde::RobotState& state) { onRobotState(state); };
  callbacks.on_streaming = [this](bool streaming, const std::string& reason) {
    if (streaming)
    {
      state_screen_.onNewStream();
    }
    {
      // Neither an ended stream's last state nor, in the moment before this call, the next stream's view of it.
      std::lock_guard<std::mutex> lock(robot_state_mutex_);
      latest_usable_state_.reset();
    }
    if (callbacks_.on_robot_state_stream)
    {
      callbacks_.on_robot_state_stream(streaming, reason);
    }
  };
  std::unique_ptr<RtdeClient> client;
  try
  {
    client = std::make_unique<RtdeClient>(config, callbacks);
  }
  catch (const std::exception& error)
  {
    // The settings were validated: what is left is the system.
    log(LogLevel::ERROR, std::string("cannot start reading the robot state: ") + error.what());
    return Status::failure(std::string("cannot start reading the robot state: ") + error.what());
  }
  std::lock_guard<std::mutex> lock(robot_state_mutex_);
  rtde_client_ = std::move(client);
  return Status::success();
}

void Driver::onRobotState(const rtde::RobotState& state)
{
  const ScreenedState screened = state_screen_.onState(state);
  if (screened.safety != SafetyChange::NONE)
  {
    onSafetyChange(screened.safety == SafetyChange::STOPPED, state.safety_mode);
  }
  if (!screened.usable())
  {
    Counter& refused = screened.refusal == StateRefusal::NON_FINITE ? counters_.robot_states_non_finite
                                                                    : counters_.robot_states_out_of_order;
    ++refused;
    refused_state_throttle_.log(config_.log_handler, LogLevel::ERROR, [&] {
      return std::string("ignoring a robot state from RTDE: ") +
             (screened.refusal == StateRefusal::NON_FINITE
                  ? "it holds a NaN or infinite value"
                  : "its timestamp " + formatNumber(state.timestamp) + " s is not after the last one's") +
             " (not published, followed or paced by)";
    });
    return;
  }
  {
    std::lock_guard<std::mutex> lock(robot_state_mutex_);
    latest_usable_state_ = state;
  }
  paceLoop(screened.since_last);
  if (callbacks_.on_robot_state)
  {
    callbacks_.on_robot_state(state, safety_stopped_.load());
  }
}

void Driver::paceLoop(std::optional<double> since_last)
{
  const auto now = StreamingLoop::Clock::now();
  if (!pace_streaming_ || !robot_step_pacing_.tellsThePhase(since_last, now))
  {
    return;
  }
  const double step = std::chrono::duration<double>(config_.step_time).count();
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  if (servers_ && std::fabs(settings_.streaming.control_rate * step - 1.0) < 1e-6 && servers_->loop->onRobotStep(now))
  {
    robot_step_pacing_.paced(now);
  }
}

void Driver::onSafetyChange(bool stopped, int32_t mode)
{
  if (stopped == safety_stopped_.load())
  {
    return;
  }
  std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
  safety_stopped_ = stopped;
  const std::string mode_name = rtde::safetyModeName(mode);
  if (!stopped)
  {
    if (servers_)
    {
      servers_->loop->releaseMotion(MotionHold::SAFETY_STOP);
    }
    safety_release_log_throttle_.log(config_.log_handler, LogLevel::INFO, [&] {
      return "the robot's safety mode is " + mode_name + " again: motion commands are accepted";
    });
    return;
  }
  ++counters_.safety_stops;
  int abandoned = 0;
  // Decided and delivered in one go: results reach the owner in the order the loop assigned them.
  std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
  if (servers_)
  {
    servers_->loop->holdMotion(SAFETY_STOP_REASON, MotionHold::SAFETY_STOP);
    abandoned = servers_->loop->abandonTrajectories();
  }
  safety_stop_log_throttle_.log(config_.log_handler, LogLevel::ERROR, [&] {
    return "the robot's safety system stopped it (safety mode " + mode_name +
           "): the running command is dropped and motion commands are refused until it is NORMAL or REDUCED again";
  });
  if (abandoned > 0)
  {
    failTrajectories(abandoned, "the robot stopped in safety mode " + mode_name + " while the trajectory ran",
                     counters_.trajectories_ended_by_safety_stop);
  }
}

std::optional<rtde::RobotState> Driver::robotState() const
{
  std::lock_guard<std::mutex> lock(robot_state_mutex_);
  if (!rtde_client_ || !rtde_client_->isStreaming())
  {
    return std::nullopt;
  }
  return latest_usable_state_;
}

bool Driver::safetyStopped() const
{
  return safety_stopped_.load();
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
  auto servers = std::make_unique<Servers>();
  Servers* const raw = servers.get();
  try
  {
    servers->loop = std::make_unique<StreamingLoop>(
        settings.streaming, config_.step_time,
        [this, raw](const CheckedFrame& frame, uint64_t connection_id) {
          const bool sent = raw->reverse_interface->writeFrame(frame, connection_id);
          if (sent && callbacks_.on_frame_sent)
          {
            callbacks_.on_frame_sent(frame);
          }
          return sent;
        },
        config_.log_handler);
    servers->loop->setRobotReadiness([raw] { return raw->reverse_interface->robotCanTakeFrame(); });
    if (safety_stopped_)
    {
      servers->loop->holdMotion(SAFETY_STOP_REASON, MotionHold::SAFETY_STOP);
    }

    ReverseInterfaceConfig reverse_config;
    reverse_config.port = settings.reverse_port;
    reverse_config.bind_address = config_.bind_address;
    reverse_config.robot_ip = settings.robot_ip;
    reverse_config.step_time = config_.step_time;
    reverse_config.log_handler = config_.log_handler;
    reverse_config.io_thread = io_thread_;
    servers->reverse_interface =
        std::make_unique<ReverseInterface>(reverse_config, [this, raw](bool running, const ConnectionInfo& connection) {
          std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
          const int lost = raw->loop->setRobotConnected(running, connection.id);
          if (callbacks_.on_robot_program_state)
          {
            callbacks_.on_robot_program_state(running);
          }
          if (lost > 0)
          {
            failTrajectories(lost, LOST_ON_DISCONNECT, counters_.trajectories_lost);
          }
        });

    TrajectoryPointInterfaceConfig trajectory_config;
    trajectory_config.port = settings.trajectory_port;
    trajectory_config.bind_address = config_.bind_address;
    trajectory_config.robot_ip = settings.robot_ip;
    trajectory_config.log_handler = config_.log_handler;
    trajectory_config.io_thread = io_thread_;
    servers->trajectory_interface = std::make_unique<TrajectoryPointInterface>(
        trajectory_config,
        [this, raw](TrajectoryResult result) {
          std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
          const StreamingLoop::ResultOwner owner = raw->loop->onTrajectoryResult(result);
          if (owner == StreamingLoop::ResultOwner::RUNNING)
          {
            // Only a running trajectory's result answers a CANCEL (an abandoned one's answers nothing still owed).
            answerCame(cancel_watch_, raw->loop->outstandingTrajectories() == 0);
            deliverTrajectoryResult(result, "");
            return;
          }
          if (owner == StreamingLoop::ResultOwner::ABANDONED)
          {
            log(LogLevel::INFO, std::string("the robot reported ") + toString(result) +
                                    " for a trajectory the driver had already ended (a safety stop, or a CANCEL it "
                                    "had not answered in time)");
            return;
          }
          // Counted, not passed on: nothing the PC started is waiting for it.
          ++counters_.unexpected_trajectory_results;
          unexpected_result_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
            return std::string("the robot reported a trajectory result (") + toString(result) +
                   ") while none was running; ignored";
          });
        },
        [this, raw](bool connected) {
          if (connected)
          {
            return;
          }
          // No result can come on a closed trajectory socket: what runs is ended here, and a CANCEL goes to the
          // robot program in case its reverse socket is still open.
          std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
          // Usually the whole program goes (this socket first or the reverse one): one reason for both.
          const int lost = raw->loop->abandonTrajectories(false);
          if (lost > 0)
          {
            failTrajectories(lost, LOST_ON_DISCONNECT, counters_.trajectories_lost);
          }
        });

    ScriptCommandInterfaceConfig command_config;
    command_config.port = settings.script_command_port;
    command_config.bind_address = config_.bind_address;
    command_config.robot_ip = settings.robot_ip;
    command_config.robot_software_version = settings.program.robot_software_version;
    command_config.log_handler = config_.log_handler;
    command_config.io_thread = io_thread_;
    servers->script_commands = std::make_unique<ScriptCommandInterface>(
        command_config, [this, raw](ToolContactResult result) { onToolContactResult(result, *raw->loop); },
        [this, raw](bool connected) {
          if (!connected)
          {
            toolContactLost(CONTACT_LOST_ON_DISCONNECT, raw->loop.get());
          }
        });

    ScriptSenderConfig sender_config;
    sender_config.port = settings.script_sender_port;
    sender_config.bind_address = config_.bind_address;
    sender_config.robot_ip = settings.robot_ip;
    sender_config.log_handler = config_.log_handler;
    sender_config.io_thread = io_thread_;
    servers->program = settings.program;
    servers->program.reverse_port = servers->reverse_interface->port();
    servers->program.trajectory_port = servers->trajectory_interface->port();
    servers->program.script_command_port = servers->script_commands->port();
    servers->program.step_time = config_.step_time;
    servers->robot_ip = settings.robot_ip;
    servers->script_sender = std::make_unique<ScriptSender>(sender_config, config_.program_template, servers->program);
  }
  catch (const std::exception& error)
  {
    // A robot may have connected to a server that had started: it is gone with the servers (closed by the caller,
    // with no lock held).
    failed_start.robot_was_connected = servers->loop && servers->loop->robotConnected();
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

  servers->loop->start();
  servers_ = std::move(servers);
  const uint64_t generation = ++servers_generation_;
  start_error_.clear();
  ++counters_.server_starts;
  log(LogLevel::INFO, "ready: reverse port " + std::to_string(servers_->reverse_interface->port()) +
                          ", trajectory port " + std::to_string(servers_->trajectory_interface->port()) +
                          ", script command port " + std::to_string(servers_->script_commands->port()) +
                          ", script sender port " + std::to_string(servers_->script_sender->port()) +
                          ", streaming at " + std::to_string(settings.streaming.control_rate) + " Hz");
  if (callbacks_.on_servers_changed)
  {
    ServerPorts ports;
    ports.reverse = servers_->reverse_interface->port();
    ports.trajectory = servers_->trajectory_interface->port();
    ports.script_sender = servers_->script_sender->port();
    ports.script_command = servers_->script_commands->port();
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
      requestProgramSend(generation, servers_->program, settings.robot_ip);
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
  retired.lost = servers_->loop->setRobotConnected(false);
  retired.servers = std::move(servers_);
  ++servers_generation_;  // a headless program send for them is not retried
  return retired;
}

void Driver::closeRetiredServers(RetiredServers retired, const std::string& why)
{
  if (!retired.servers)
  {
    return;
  }
  retired.servers.reset();
  toolContactLost(why == LOST_ON_STOP ? CONTACT_LOST_ON_STOP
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
  if (retired.lost > 0)
  {
    std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
    failTrajectories(retired.lost, why, counters_.trajectories_lost);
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

void Driver::failTrajectories(int count, const std::string& reason, Counter& counted_in)
{
  // The robot owes nothing more for these (a late result is taken as abandoned, or cannot come).
  cancel_watch_.clear();
  counted_in += static_cast<uint64_t>(count);
  log(LogLevel::WARN, std::to_string(count) + " trajectory(ies) in progress: FAILURE, " + reason);
  for (int i = 0; i < count; ++i)
  {
    deliverTrajectoryResult(TrajectoryResult::FAILURE, reason);
  }
}

void Driver::deliverTrajectoryResult(TrajectoryResult result, const std::string& reason)
{
  uint64_t owner = 0;
  if (trajectory_owners_.empty())
  {
    log(LogLevel::ERROR, std::string("internal error: a trajectory result (") + toString(result) +
                             ") for which no start was recorded; passed on without an owner");
  }
  else
  {
    owner = trajectory_owners_.front();
    trajectory_owners_.pop_front();
  }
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
  return servers_ ? action(*servers_->loop) : serversDown();
}

template <typename Action>
Status Driver::withScriptCommands(Action&& action)
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ ? action(*servers_->script_commands) : serversDown();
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
    const bool reverse = servers_->reverse_interface->isRobotConnected();
    const bool trajectory = servers_->trajectory_interface->isRobotConnected();
    if (!reverse || !trajectory)
    {
      return Status::failure("the robot program is not connected to both sockets (reverse: " + yesNo(reverse) +
                             ", trajectory: " + yesNo(trajectory) + ")");
    }
    std::list<uint64_t> owner_record{ owner };
    // Its place first: points whose START never follows would wait in the robot's socket for the next trajectory.
    uint64_t reverse_connection = 0;
    const Status reserved = loop.reserveTrajectoryStart(reverse_connection);
    if (!reserved.ok())
    {
      return reserved;
    }
    // The points go to the trajectory connection of the program that holds the reservation, and only there.
    const uint64_t trajectory_connection = servers_->trajectory_interface->robotConnection().id;
    if (trajectory_connection == 0 || !loop.trajectoryStartReserved(reverse_connection))
    {
      loop.releaseTrajectoryStart(reverse_connection);
      return Status::failure("the robot program reconnected while the trajectory was being sent; nothing was sent");
    }
    // The points go before START: the robot reads them only after the START frame, which announces their number.
    const Status written = servers_->trajectory_interface->sendTrajectoryPoints(points, trajectory_connection);
    if (!written.ok())
    {
      loop.releaseTrajectoryStart(reverse_connection);
      return written;
    }
    Status started = Status::success();
    {
      // Its result can come as soon as START is sent; the lock keeps it waiting until the owner is recorded, which
      // cannot fail: its record was allocated before anything was reserved or sent.
      std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
      started = loop.startReservedTrajectory(static_cast<int32_t>(points.size()), reverse_connection);
      if (started.ok())
      {
        trajectory_owners_.splice(trajectory_owners_.end(), owner_record);
      }
    }
    if (!started.ok())
    {
      // The robot program reconnected or motion was held during the write, or START could not be queued: its points
      // must not wait for the next trajectory's START.
      servers_->trajectory_interface->dropConnection(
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
  return withLoop([this](StreamingLoop& loop) {
    // No result between the count and the CANCEL: the answers owed are those of the trajectories it cancels.
    std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
    const int outstanding = loop.outstandingTrajectories();
    const Status sent = loop.cancelTrajectory();
    if (sent.ok())
    {
      awaitAnswers(cancel_watch_, outstanding);
    }
    return sent;
  });
}

Status Driver::cancelTrajectoryOf(uint64_t owner)
{
  std::lock_guard<std::mutex> no_start_meanwhile(trajectory_mutex_);
  {
    std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
    if (trajectory_owners_.empty() || trajectory_owners_.back() != owner)
    {
      return Status::success();
    }
  }
  return cancelTrajectory();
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
    program = servers_->program;
    robot_ip = servers_->robot_ip;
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

void Driver::setToolContactState(ToolContactState state)
{
  tool_contact_state_ = state;
  tool_contact_state_view_ = state;
}

Status Driver::startToolContact()
{
  const Status status = withScriptCommands([&](ScriptCommandInterface& commands) {
    std::lock_guard<std::mutex> lock(tool_contact_mutex_);
    if (tool_contact_state_ == ToolContactState::IN_CONTACT)
    {
      return Status::failure(
          "tool contact detection not started: the tool is still in contact from the last one; end it first");
    }
    if (tool_contact_state_ != ToolContactState::OFF)
    {
      return Status::failure(std::string("tool contact detection not started: it is already on (") +
                             toString(tool_contact_state_) + ")");
    }
    if (config_.step_time >= CB3_STEP_TIME)
    {
      return Status::failure("tool contact detection needs an e-Series robot (tool_contact); this driver runs a CB3 "
                             "(step time " +
                             std::to_string(config_.step_time.count()) + " ms)");
    }
    const Status sent = commands.startToolContact();
    if (sent.ok())
    {
      setToolContactState(ToolContactState::WATCHING);
    }
    return sent;
  });
  if (!status.ok())
  {
    ++counters_.refused_tool_contact_requests;
  }
  return status;
}

Status Driver::endToolContactIf(bool also_in_contact)
{
  const Status status = withScriptCommands([&](ScriptCommandInterface& commands) {
    std::lock_guard<std::mutex> lock(tool_contact_mutex_);
    switch (tool_contact_state_)
    {
      case ToolContactState::OFF:
        return Status::failure("no tool contact detection to end: it is off");
      case ToolContactState::ENDING:
        return Status::failure("tool contact detection is already ending; the robot's answer is due");
      case ToolContactState::IN_CONTACT:
        if (!also_in_contact)
        {
          return Status::failure("the robot reported a contact: the tool is in contact until end_tool_contact");
        }
        break;
      case ToolContactState::WATCHING:
        break;
    }
    const Status sent = commands.endToolContact();
    if (sent.ok() && tool_contact_state_ == ToolContactState::WATCHING)
    {
      setToolContactState(ToolContactState::ENDING);
      awaitAnswers(tool_contact_end_watch_, 1);
    }
    else if (sent.ok())
    {
      setToolContactState(ToolContactState::OFF);
      servers_->loop->releaseMotion();
      log(LogLevel::INFO, "tool contact ended: motion commands are taken again");
    }
    return sent;
  });
  if (!status.ok())
  {
    ++counters_.refused_tool_contact_requests;
  }
  return status;
}

Status Driver::endToolContact()
{
  return endToolContactIf(true);
}

Status Driver::cancelToolContact()
{
  return endToolContactIf(false);
}

ToolContactState Driver::toolContactState() const
{
  return tool_contact_state_view_;
}

void Driver::onToolContactResult(ToolContactResult result, StreamingLoop& loop)
{
  // The callback runs under the lock: a result reaches the owner before the next detection can start.
  std::lock_guard<std::mutex> lock(tool_contact_mutex_);
  if (tool_contact_answers_abandoned_ > 0)
  {
    // Answers come in order: this is the one to an END the driver stopped waiting for, not the current detection's.
    --tool_contact_answers_abandoned_;
    log(LogLevel::INFO, std::string("the robot reported ") + toString(result) +
                            " for a tool contact detection the driver had already ended (its end was not answered "
                            "in time); ignored");
    return;
  }
  const ToolContactState before = tool_contact_state_;
  if (before != ToolContactState::WATCHING && before != ToolContactState::ENDING)
  {
    ++counters_.unexpected_tool_contact_results;
    unexpected_result_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
      return std::string("the robot reported a tool contact result (") + toString(result) +
             ") while no detection was on; ignored";
    });
    return;
  }
  answerCame(tool_contact_end_watch_, true);
  if (result == ToolContactResult::SUCCESS)
  {
    // The robot stopped and ignores motion frames; the command that ran must not resume, and no new one is taken until
    // the contact is ended. Also when the contact came just before an end (ENDING): the robot then left the contact
    // itself, but the command that pressed the tool on must still not go on.
    ++counters_.tool_contacts;
    loop.holdMotion(IN_CONTACT_REASON);
    setToolContactState(ToolContactState::IN_CONTACT);
    log(LogLevel::INFO, "tool contact: the robot stopped and went back to where the contact began; motion is held "
                        "until tool contact is ended");
  }
  else
  {
    setToolContactState(ToolContactState::OFF);
    log(LogLevel::INFO, "tool contact detection ended without a contact");
  }
  if (callbacks_.on_tool_contact_result)
  {
    callbacks_.on_tool_contact_result(result, "");
  }
}

void Driver::toolContactLost(const std::string& reason, StreamingLoop* loop)
{
  std::lock_guard<std::mutex> lock(tool_contact_mutex_);
  tool_contact_answers_abandoned_ = 0;  // the connection went: no late answer can come
  toolContactLostLocked(reason, loop);
}

void Driver::toolContactLostLocked(const std::string& reason, StreamingLoop* loop)
{
  const ToolContactState before = tool_contact_state_;
  if (before == ToolContactState::OFF)
  {
    return;
  }
  tool_contact_end_watch_.clear();
  log(LogLevel::WARN, std::string("tool contact detection (") + toString(before) + ") ends: " + reason);
  setToolContactState(ToolContactState::OFF);
  if (loop)
  {
    loop->releaseMotion();
  }
  if (before == ToolContactState::IN_CONTACT)
  {
    return;  // its result was delivered
  }
  ++counters_.tool_contacts_lost;
  if (callbacks_.on_tool_contact_result)
  {
    callbacks_.on_tool_contact_result(ToolContactResult::CANCELED, reason);
  }
}

void Driver::awaitAnswers(ConfirmationWatch& watch, int answers_owed)
{
  watch.requested(Clock::now(), answers_owed);
  const bool cancel = &watch == &cancel_watch_;
  boost::asio::post(io_thread_->context(), [this, cancel] { armAnswerTimer(cancel); });
}

void Driver::answerCame(ConfirmationWatch& watch, bool nothing_more_owed)
{
  // The timer is left as it is: due early, it finds nothing overdue and is armed for what is still owed.
  if (nothing_more_owed)
  {
    watch.clear();
  }
  else
  {
    watch.answered(Clock::now());
  }
}

void Driver::applyConfirmationTimeout(std::chrono::milliseconds timeout)
{
  {
    std::lock_guard<std::mutex> lock(trajectory_results_mutex_);
    cancel_watch_.setTimeout(timeout);
  }
  std::lock_guard<std::mutex> lock(tool_contact_mutex_);
  tool_contact_end_watch_.setTimeout(timeout);
}

void Driver::armAnswerTimer(bool cancel)
{
  if (timers_->closed)
  {
    return;
  }
  std::optional<Clock::time_point> due;
  {
    std::lock_guard<std::mutex> lock(cancel ? trajectory_results_mutex_ : tool_contact_mutex_);
    due = (cancel ? cancel_watch_ : tool_contact_end_watch_).due();
  }
  boost::asio::steady_timer& timer = cancel ? timers_->cancel_answers : timers_->end_answers;
  if (!due)
  {
    timer.cancel();
    return;
  }
  timer.expires_at(*due);
  timer.async_wait([this, cancel](const boost::system::error_code& ec) {
    if (!ec)
    {
      onAnswersDue(cancel);
    }
  });
}

void Driver::onAnswersDue(bool cancel)
{
  if (timers_->closed)
  {
    return;
  }
  {
    std::shared_lock<std::shared_mutex> servers_lock(servers_mutex_);
    const Clock::time_point now = Clock::now();
    if (cancel)
    {
      std::lock_guard<std::mutex> results_lock(trajectory_results_mutex_);
      const std::optional<ConfirmationWatch::Overdue> overdue = cancel_watch_.takeOverdue(now);
      if (overdue && servers_)
      {
        cancelUnconfirmedLocked(*overdue);
      }
    }
    else
    {
      std::lock_guard<std::mutex> contact_lock(tool_contact_mutex_);
      if (const std::optional<ConfirmationWatch::Overdue> overdue = tool_contact_end_watch_.takeOverdue(now))
      {
        toolContactEndUnconfirmedLocked(*overdue);
      }
    }
  }
  armAnswerTimer(cancel);
}

void Driver::cancelUnconfirmedLocked(const ConfirmationWatch::Overdue& overdue)
{
  // The oldest ones, as many as still owe their answer (one answered meanwhile is no longer outstanding); a
  // trajectory started after the CANCEL owes nothing and runs on.
  const int abandoned = servers_->loop->abandonTrajectories(true, overdue.owed);
  if (abandoned > 0)
  {
    counters_.trajectories_cancel_unconfirmed += static_cast<uint64_t>(abandoned);
    failTrajectories(
        abandoned,
        "the robot did not answer the trajectory CANCEL within " +
            std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(overdue.timeout).count()) +
            " ms (confirmation_timeout): the driver abandoned the trajectory (a CANCEL went to the "
            "robot again; a result it still sends is ignored) and the arm may still be moving",
        counters_.trajectories_lost);
  }
}

void Driver::toolContactEndUnconfirmedLocked(const ConfirmationWatch::Overdue& overdue)
{
  if (tool_contact_state_ != ToolContactState::ENDING)
  {
    return;  // answered meanwhile
  }
  ++counters_.tool_contact_ends_unconfirmed;
  // Its answer, should it still come, is taken for this detection, not for the next one.
  ++tool_contact_answers_abandoned_;
  toolContactLostLocked(
      "the robot did not answer the end of tool contact detection within " +
          std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(overdue.timeout).count()) +
          " ms (confirmation_timeout): the driver ended it; a result the robot still sends for it is "
          "ignored",
      servers_ ? servers_->loop.get() : nullptr);
}

void Driver::scheduleStartRetry(std::chrono::milliseconds after)
{
  boost::asio::post(io_thread_->context(), [this, after] {
    if (timers_->closed)
    {
      return;
    }
    timers_->start_retry.expires_after(after);
    timers_->start_retry.async_wait([this](const boost::system::error_code& ec) {
      if (!ec)
      {
        retryStart();
      }
    });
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
  boost::asio::post(io_thread_->context(),
                    [this, generation, program, robot_ip] { sendProgramFor(generation, program, robot_ip); });
}

void Driver::sendProgramFor(uint64_t generation, const RobotProgramSettings& program, const std::string& robot_ip)
{
  if (timers_->closed || generation != servers_generation_.load())
  {
    return;
  }
  timers_->program_send = startProgramSendToSecondaryInterface(
      *io_thread_, robot_ip, config_.program_template, program, config_.secondary_interface_port,
      config_.secondary_interface_timeout, [this, generation, program, robot_ip](const Status& sent) {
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
        timers_->program_send_retry.expires_after(config_.retry_interval);
        timers_->program_send_retry.async_wait(
            [this, generation, program, robot_ip](const boost::system::error_code& ec) {
              if (!ec)
              {
                sendProgramFor(generation, program, robot_ip);
              }
            });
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
  return servers_ && servers_->loop->robotConnected();
}

bool Driver::trajectoryConnected() const
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && servers_->reverse_interface->isRobotConnected() &&
         servers_->trajectory_interface->isRobotConnected();
}

bool Driver::scriptCommandConnected() const
{
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ && servers_->script_commands->isRobotConnected();
}

ControlMode Driver::activeMode() const
{
  if (toolContactState() == ToolContactState::IN_CONTACT)
  {
    return ControlMode::TOOL_IN_CONTACT;
  }
  std::shared_lock<std::shared_mutex> lock(servers_mutex_);
  return servers_ ? servers_->loop->activeMode() : ControlMode::UNINITIALIZED;
}

DriverStatistics Driver::statistics() const
{
  DriverStatistics statistics = counters_;
  statistics.tool_contact = toolContactState();
  {
    std::shared_lock<std::shared_mutex> lock(servers_mutex_);
    statistics.servers_running = servers_ != nullptr;
    statistics.start_error = start_error_;
    statistics.robot_ip = settings_.robot_ip;
    if (servers_)
    {
      statistics.reverse_port = servers_->reverse_interface->port();
      statistics.trajectory_port = servers_->trajectory_interface->port();
      statistics.script_sender_port = servers_->script_sender->port();
      statistics.script_command_port = servers_->script_commands->port();
      statistics.script_command_connected = servers_->script_commands->isRobotConnected();
      statistics.robot_connected = servers_->reverse_interface->isRobotConnected();
      statistics.trajectory_connected =
          statistics.robot_connected && servers_->trajectory_interface->isRobotConnected();
      statistics.robot_address = servers_->reverse_interface->robotConnection().address;
      statistics.active_mode = statistics.tool_contact == ToolContactState::IN_CONTACT ? ControlMode::TOOL_IN_CONTACT
                                                                                       : servers_->loop->activeMode();
      statistics.streaming_thread = servers_->loop->realtimeStatus();
      statistics.reverse = servers_->reverse_interface->statistics();
      statistics.trajectory = servers_->trajectory_interface->statistics();
      statistics.script_sender = servers_->script_sender->statistics();
      statistics.script_commands = servers_->script_commands->statistics();
      statistics.streaming = servers_->loop->statistics();
    }
  }
  statistics.safety_stopped = safety_stopped_.load();
  statistics.robot_paced = robot_step_pacing_.recentlyPaced(StreamingLoop::Clock::now());
  {
    std::lock_guard<std::mutex> lock(robot_state_mutex_);
    statistics.robot_state_enabled = rtde_client_ != nullptr;
    if (rtde_client_)
    {
      statistics.robot_state = rtde_client_->statistics();
      if (rtde_client_->isStreaming())
      {
        statistics.latest_robot_state = latest_usable_state_;
      }
    }
  }
  return statistics;
}

}  // namespace core
}  // namespace ur_reverse_interface
