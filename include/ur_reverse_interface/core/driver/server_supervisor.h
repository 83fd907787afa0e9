/**
 * @file server_supervisor.h
 * @brief One driver's servers over its life: started for the accepted settings, retried while they cannot bind,
 *        replaced when settings change, stopped. ROS-free.
 */
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <shared_mutex>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/driver_settings.h"
#include "ur_reverse_interface/core/driver/server_generation.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/// What a ServerSupervisor is made with: what every generation of servers shares.
struct ServerSupervisorConfig
{
  std::chrono::milliseconds step_time = E_SERIES_STEP_TIME;
  std::string bind_address;
  /// The robot program with its placeholders.
  std::string program_template;
  /// A start that failed (a port in use) is tried again this often.
  std::chrono::milliseconds retry_interval{ 1000 };
  /// The robot's I/O thread: the servers run on it, and the start retry.
  std::shared_ptr<IoThread> io_thread;
  LogHandler log_handler;
};

/// What a ServerSupervisor tells its owner (the Driver) of the servers' life.
class ServerSupervisorEvents
{
public:
  /// Not null: motion is held for a safety stop, so new servers start held, with this reason (a string that lives for
  /// ever).
  virtual const char* safetyStopReason() const = 0;
  /// New servers started for @p settings; the supervisor's lock is held exclusively: must not call the supervisor.
  virtual void onServersStarted(ServerGeneration& servers, const DriverSettings& settings) = 0;
  /// The running servers were taken out of service, to be closed next; the lock is held exclusively.
  virtual void onServersRetired() = 0;
  /// Servers that had run are closed, with no lock held. @p lost: the owners of the trajectories that ran on them;
  /// @p stopped: by stop() (else replaced for new settings).
  virtual void onServersClosed(const std::vector<uint64_t>& lost, bool stopped) = 0;
  /// A start failed after a robot had connected to one of its servers, which are closed now (no lock held).
  virtual void onFailedStartClosed() = 0;

protected:
  ~ServerSupervisorEvents() = default;
};

/// The running servers and the settings they follow, as ServerSupervisor::withServers() shows them.
struct RunningServers
{
  /// Null while none run.
  ServerGeneration* servers;
  /// The settings last accepted.
  const DriverSettings& settings;
  /// Servers should run for them (false after stop()).
  bool wanted;
  /// Why the servers do not run, when they do not and a start failed or settings were refused; empty otherwise.
  const std::string& start_error;
  /// Why commands fail while no servers run.
  Status down() const;
};

/// Counters of a ServerSupervisor; all monotonically increasing.
struct ServerSupervisorCounters
{
  Counter server_starts;
  /// Starts that failed: a port in use (retried), or program settings the robot program cannot run with.
  Counter failed_server_starts;
};

/// What ServerSupervisor::configure() did.
struct SupervisedSettings
{
  Status status;
  /// The settings are the ones in effect now (also when their servers could not start yet); false: refused, nothing
  /// changed.
  bool accepted = false;
};

/**
 * @brief Starts, retries, replaces and stops one driver's servers (ServerGeneration) for the settings it is given.
 *
 * configure(): when only the streaming settings changed, the running loop takes them; else the running servers are
 * taken out of service and closed (their trajectories are lost: ServerSupervisorEvents), and new ones start for the
 * settings. A start that fails because a server cannot bind is tried again every retry_interval, on the I/O thread,
 * until it works or other settings or stop() come; program settings the robot program cannot run with are not
 * retried. Servers are taken out of service under the lock and closed with no lock held, because closing waits for
 * the I/O thread, whose handlers take the lock (shared) through withServers().
 *
 * Threads: configure(), stop() and close() from any thread but the I/O thread, with no lock held that a handler there
 * takes; one configure() or stop() at a time (another waits for it, events included), so the last one's servers and
 * events are the ones that stay. withServers() from any thread, also the I/O thread.
 */
class ServerSupervisor
{
public:
  /// Starts nothing until configure(). @p server_events and @p events must outlive it.
  ServerSupervisor(ServerSupervisorConfig config, ServerGenerationEvents& server_events,
                   ServerSupervisorEvents& events);
  /// close(), then closes the servers that still run without telling anything (its owner, whose parts the events use,
  /// calls stop() first).
  ~ServerSupervisor();

  ServerSupervisor(const ServerSupervisor&) = delete;
  ServerSupervisor& operator=(const ServerSupervisor&) = delete;

  /// Settings refused before they reached configure() (checkDriverSettings()): while no servers run, @p
  /// stopped_because becomes their start error. @return whether servers run (the previous settings stay in effect).
  bool refused(const std::string& stopped_because);
  /**
   * @brief Applies settings checkDriverSettings() let through.
   * @return failure with the reason when the running loop refused the streaming settings (nothing changed), or when
   *         the servers could not start (the settings are accepted; a port in use is retried).
   */
  SupervisedSettings configure(const DriverSettings& settings);
  /// Closes the servers until the next configure(); a start retry that is due finds nothing to start.
  void stop();
  /// Nothing starts any more (the start retry is cancelled); waits for the I/O thread.
  void close();

  /// Runs @p action(const RunningServers&) with the servers and the settings, under the lock (shared), and returns
  /// what it returns. @p action must not call the supervisor.
  template <typename Action>
  auto withServers(Action&& action) const
  {
    std::shared_lock<std::shared_mutex> lock(servers_mutex_);
    return action(RunningServers{ servers_.get(), settings_, wanted_, start_error_ });
  }

  ServerSupervisorCounters counters() const;

private:
  class Change;
  /// Servers out of service, closed with no lock held.
  struct Retired
  {
    std::unique_ptr<ServerGeneration> servers;
    /// The owners of the trajectories that were running on them.
    std::vector<uint64_t> lost;
    /// A failed start: a robot had connected to one of them.
    bool robot_was_connected = false;
  };
  /// Starts servers for settings_; the lock held exclusively, none running. On failure, what had started is left in
  /// @p failed_start.
  Status startLocked(Retired& failed_start);
  /// Takes the running servers out of service; the lock held exclusively.
  Retired retireLocked();
  void closeRetired(Retired retired, bool stopped);
  void closeFailedStart(Retired failed_start);
  /// Any thread: a start is tried again @p after from now.
  void scheduleRetry(std::chrono::milliseconds after);
  /// On the I/O thread.
  void retryStart();
  void log(LogLevel level, const std::string& message) const;

  const ServerSupervisorConfig config_;
  ServerGenerationEvents& server_events_;
  ServerSupervisorEvents& events_;
  /// The I/O thread's.
  IoTimer retry_timer_;
  bool closed_ = false;

  /// withServers() holds it shared; configure(), stop() and a start retry exclusively, never while servers close.
  mutable std::shared_mutex servers_mutex_;
  std::unique_ptr<ServerGeneration> servers_;
  /// The settings last accepted, and whether servers should run for them (false after stop()).
  DriverSettings settings_;
  bool wanted_ = false;
  std::string start_error_;
  /// A configure() or stop() is under way (from its first look at the servers to its last event): another one waits
  /// on changed_ (with servers_mutex_), the start retry skips.
  bool changing_ = false;
  std::condition_variable_any changed_;
  ServerSupervisorCounters counters_;
};

}  // namespace core
}  // namespace ur_reverse_interface
