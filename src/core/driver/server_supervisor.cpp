#include "ur_reverse_interface/core/driver/server_supervisor.h"

#include <exception>
#include <mutex>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
Status RunningServers::down() const
{
  return Status::failure(start_error.empty() ? std::string("the servers are stopped")
                                             : "the servers are not running: " + start_error);
}

ServerSupervisor::ServerSupervisor(ServerSupervisorConfig config, ServerGenerationEvents& server_events,
                                   ServerSupervisorEvents& events)
  : config_(std::move(config)),
    server_events_(server_events),
    events_(events),
    retry_timer_(*config_.io_thread, [this] { retryStart(); })
{
}

ServerSupervisor::~ServerSupervisor()
{
  close();
  std::unique_ptr<ServerGeneration> servers;
  {
    std::unique_lock<std::shared_mutex> lock(servers_mutex_);
    servers = std::move(servers_);
  }
}

void ServerSupervisor::log(LogLevel level, const std::string& message) const
{
  logTo(config_.log_handler, level, message);
}

/// Marks a change of the servers (configure(), stop()) as under way from construction to destruction, with the lock
/// held exclusively at both ends; one at a time: another waits for it.
class ServerSupervisor::Change
{
public:
  Change(ServerSupervisor& supervisor, std::unique_lock<std::shared_mutex>& lock) : supervisor_(supervisor), lock_(lock)
  {
    supervisor_.changed_.wait(lock_, [this] { return !supervisor_.changing_; });
    supervisor_.changing_ = true;
  }
  ~Change()
  {
    if (!lock_.owns_lock())
    {
      lock_.lock();
    }
    supervisor_.changing_ = false;
    lock_.unlock();
    supervisor_.changed_.notify_all();
  }
  Change(const Change&) = delete;
  Change& operator=(const Change&) = delete;

private:
  ServerSupervisor& supervisor_;
  std::unique_lock<std::shared_mutex>& lock_;
};

bool ServerSupervisor::refused(const std::string& stopped_because)
{
  std::unique_lock<std::shared_mutex> lock(servers_mutex_);
  changed_.wait(lock, [this] { return !changing_; });
  if (!servers_)
  {
    start_error_ = stopped_because;
  }
  return servers_ != nullptr;
}

SupervisedSettings ServerSupervisor::configure(const DriverSettings& settings)
{
  std::unique_lock<std::shared_mutex> lock(servers_mutex_);
  const Change change(*this, lock);
  if (servers_ && !settings.needsNewServers(settings_))
  {
    const Status streaming = servers_->loop().setConfig(settings.streaming);
    if (!streaming.ok())
    {
      return SupervisedSettings{ streaming, false };
    }
    settings_ = settings;
    servers_->loop().setConfirmationTimeout(settings.confirmation_timeout);
    return SupervisedSettings{ Status::success(), true };
  }
  Retired retired;
  if (servers_)
  {
    log(LogLevel::INFO, "restarting the servers for the new settings; the robot program must reconnect");
    retired = retireLocked();
  }
  settings_ = settings;
  wanted_ = true;
  // Closed with the lock released (closing waits for the I/O thread, whose handlers take it); the change stays marked,
  // so another configure() or stop() waits and the start retry leaves it alone.
  lock.unlock();
  closeRetired(std::move(retired), false);
  lock.lock();
  Retired failed_start;
  const Status started = servers_ ? Status::success() : startLocked(failed_start);
  lock.unlock();
  closeFailedStart(std::move(failed_start));
  return SupervisedSettings{ started, true };
}

void ServerSupervisor::stop()
{
  std::unique_lock<std::shared_mutex> lock(servers_mutex_);
  const Change change(*this, lock);
  wanted_ = false;
  start_error_.clear();
  Retired retired = retireLocked();
  lock.unlock();
  closeRetired(std::move(retired), true);
}

void ServerSupervisor::close()
{
  config_.io_thread->runAndWait([this] {
    closed_ = true;
    retry_timer_.cancel();
  });
}

ServerSupervisorCounters ServerSupervisor::counters() const
{
  return counters_;
}

Status ServerSupervisor::startLocked(Retired& failed_start)
{
  RobotProgramSettings program = settings_.program;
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
  generation_settings.settings = settings_;
  generation_settings.step_time = config_.step_time;
  generation_settings.bind_address = config_.bind_address;
  generation_settings.program_template = config_.program_template;
  generation_settings.safety_stop_reason = events_.safetyStopReason();
  generation_settings.io_thread = config_.io_thread;
  generation_settings.log_handler = config_.log_handler;
  auto servers = std::make_unique<ServerGeneration>(std::move(generation_settings), server_events_);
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
    scheduleRetry(config_.retry_interval);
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
                          std::to_string(settings_.streaming.control_rate) + " Hz");
  events_.onServersStarted(*servers_, settings_);
  return Status::success();
}

ServerSupervisor::Retired ServerSupervisor::retireLocked()
{
  Retired retired;
  if (!servers_)
  {
    return retired;
  }
  // The servers go without their disconnect callbacks, so the loop is told here.
  retired.lost = servers_->loop().setRobotConnected(false);
  retired.servers = std::move(servers_);
  events_.onServersRetired();
  return retired;
}

void ServerSupervisor::closeRetired(Retired retired, bool stopped)
{
  if (!retired.servers)
  {
    return;
  }
  retired.servers.reset();
  events_.onServersClosed(retired.lost, stopped);
}

void ServerSupervisor::closeFailedStart(Retired failed_start)
{
  failed_start.servers.reset();
  if (failed_start.robot_was_connected)
  {
    events_.onFailedStartClosed();
  }
}

void ServerSupervisor::scheduleRetry(std::chrono::milliseconds after)
{
  config_.io_thread->post([this, after] {
    if (!closed_)
    {
      retry_timer_.armAt(IoTimer::Clock::now() + after);
    }
  });
}

void ServerSupervisor::retryStart()
{
  if (closed_)
  {
    return;
  }
  const auto due = [this] { return wanted_ && !servers_ && !changing_; };
  {
    // Asked shared first: a retry left over while servers run must not wait behind a command's send.
    std::shared_lock<std::shared_mutex> lock(servers_mutex_);
    if (!due())
    {
      return;
    }
  }
  Retired failed_start;
  {
    std::unique_lock<std::shared_mutex> lock(servers_mutex_);
    if (due())
    {
      static_cast<void>(startLocked(failed_start));  // a failure schedules the next attempt
    }
  }
  closeFailedStart(std::move(failed_start));
}

}  // namespace core
}  // namespace ur_reverse_interface
