/**
 * @file io_thread.h
 * @brief One Boost.Asio io_context and the one named thread that runs it: the I/O thread of one robot, shared by the
 *        servers its program connects to and by the driver's timers.
 */
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "ur_reverse_interface/core/logging.h"

namespace boost
{
namespace asio
{
class io_context;
}  // namespace asio
}  // namespace boost

namespace ur_reverse_interface
{
namespace core
{
/// Names the calling thread @p name (the first 15 characters: what `top -H` and /proc/<pid>/task/<tid>/comm show).
void nameThisThread(const std::string& name);

/**
 * @brief An io_context and the thread that runs it, from construction to stop().
 *
 * Everything that uses the context must be gone (its sockets closed, its timers cancelled) before stop(): handlers
 * still pending then are destroyed without running. A handler that throws is logged and the thread goes on.
 */
class IoThread
{
public:
  /// Starts the thread, named @p name. @p log_handler receives what a throwing handler threw (empty: stderr).
  explicit IoThread(const std::string& name, LogHandler log_handler = {});
  /// stop().
  ~IoThread();

  IoThread(const IoThread&) = delete;
  IoThread& operator=(const IoThread&) = delete;

  boost::asio::io_context& context();

  /// True on the thread itself.
  bool inThisThread() const;

  /**
   * @brief Runs @p work on the thread and returns once it ran (what it throws is thrown here). On the thread itself,
   *        or once it stopped, @p work runs at once on the caller's thread. Never call it while holding a lock a
   *        handler of this thread may wait for, nor concurrently with stop() (the owner stops the thread last).
   */
  void runAndWait(const std::function<void()>& work);

  /// Runs @p work on the thread later, in the order posted; never at once, not even on the thread itself.
  void post(std::function<void()> work);

  /// Stops the thread and joins it; idempotent. Not on the thread itself.
  void stop();

private:
  struct State;
  std::unique_ptr<State> state_;
};

/**
 * @brief The I/O thread a component runs on: the one its config gives, taken out of @p configured (so that nothing the
 *        component's handlers keep alive holds the thread: its last reference must never go on that thread, which
 *        would stop it on itself), or a new one named @p name.
 */
std::shared_ptr<IoThread> takeOrStartIoThread(std::shared_ptr<IoThread>& configured, const std::string& name,
                                              const LogHandler& log_handler);

/**
 * @brief A timer on an IoThread that calls @p on_due there when it is due.
 *
 * Arming it again replaces the time, and a wait whose completion was already queued then calls nothing. Arm, cancel
 * and destroy it on the I/O thread, or destroy it once the thread stopped; its handlers keep what they use alive.
 */
class IoTimer
{
public:
  using Clock = std::chrono::steady_clock;

  IoTimer(IoThread& io_thread, std::function<void()> on_due);
  ~IoTimer();

  IoTimer(const IoTimer&) = delete;
  IoTimer& operator=(const IoTimer&) = delete;

  void armAt(Clock::time_point due);
  void cancel();
  /// armAt(@p due) when there is one, else cancel().
  void armAtOrCancel(const std::optional<Clock::time_point>& due);
  /// The time it was last armed for.
  Clock::time_point expiry() const;

private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace core
}  // namespace ur_reverse_interface
