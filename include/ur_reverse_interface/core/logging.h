/**
 * @file logging.h
 * @brief Pluggable logging for the ROS-free core, and a throttle that keeps repeated errors from flooding it.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

namespace ur_reverse_interface
{
namespace core
{
/// Severity of a log message.
enum class LogLevel
{
  DEBUG,
  INFO,
  WARN,
  ERROR,
};

/// Name of a log level ("DEBUG", "INFO", "WARN", "ERROR").
const char* toString(LogLevel level);

/**
 * @brief Receives every log message of the core.
 *
 * It is called from the core's internal threads as well as from the caller's thread, so it must be thread-safe.
 * What it throws does not reach the core: logTo() catches it and writes the message to stderr instead, so a failing
 * handler cannot end a core thread or unwind a half-done step. The nodelet forwards it to rosconsole.
 */
using LogHandler = std::function<void(LogLevel level, const std::string& message)>;

/// A handler that writes "[LEVEL] message" lines to stderr. Thread-safe.
LogHandler stderrLogHandler();

/// Calls @p handler, or writes to stderr as stderrLogHandler() does when @p handler is empty. Never throws: a message
/// whose handler throws goes to stderr with what the handler threw.
void logTo(const LogHandler& handler, LogLevel level, const std::string& message) noexcept;

/**
 * @brief How many of a series of repeated messages get through: the first @p burst of each period, counted from the
 *        first of them. No clock inside: the caller passes the times (LogThrottle passes the steady clock's).
 */
class LogBudget
{
public:
  explicit LogBudget(std::chrono::steady_clock::duration period, uint32_t burst = 1)
    : period_(period), burst_(burst == 0 ? 1 : burst)
  {
  }
  /// Whether a message at @p now gets through; if so, @p suppressed is how many were held back since the last one.
  bool admit(std::chrono::steady_clock::time_point now, uint64_t& suppressed);

private:
  std::chrono::steady_clock::duration period_;
  uint32_t burst_;
  bool started_ = false;
  std::chrono::steady_clock::time_point period_start_;
  uint32_t emitted_in_period_ = 0;
  uint64_t suppressed_ = 0;
};

/**
 * @brief Lets the first of a series of repeated messages through and at most one (or @p burst) per period after that.
 *
 * A message that gets through after others were held back carries "(N similar messages suppressed)". The message
 * text is built only when it is emitted, so a suppressed message costs no allocation. Thread-safe.
 */
class LogThrottle
{
public:
  /// @param period the length of a period, counted from its first message; @param burst how many get through in one
  /// period (1: at least @p period between two).
  explicit LogThrottle(std::chrono::steady_clock::duration period = std::chrono::seconds(1), uint32_t burst = 1);

  /**
   * @brief Emits the message built by @p make_message through @p handler unless one was emitted within the period.
   * @return true when the message was emitted.
   */
  template <typename MakeMessage>
  bool log(const LogHandler& handler, LogLevel level, MakeMessage&& make_message)
  {
    uint64_t suppressed = 0;
    if (!admit(suppressed))
    {
      return false;
    }
    std::string message = make_message();
    if (suppressed > 0)
    {
      message += " (" + std::to_string(suppressed) + " similar messages suppressed)";
    }
    logTo(handler, level, message);
    return true;
  }

private:
  bool admit(uint64_t& suppressed);

  std::mutex mutex_;
  LogBudget budget_;
};

}  // namespace core
}  // namespace ur_reverse_interface
