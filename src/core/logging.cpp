#include "ur_reverse_interface/core/logging.h"

#include <cstdio>

namespace ur_reverse_interface
{
namespace core
{
const char* toString(LogLevel level)
{
  switch (level)
  {
    case LogLevel::DEBUG:
      return "DEBUG";
    case LogLevel::INFO:
      return "INFO";
    case LogLevel::WARN:
      return "WARN";
    case LogLevel::ERROR:
      return "ERROR";
  }
  return "INVALID";
}

namespace
{
/// "[LEVEL] message", with @p note and @p detail in parentheses after it when a note is given (no allocation: it is
/// also written while an exception is handled). One fprintf call per line keeps lines from different threads whole.
void writeToStderr(LogLevel level, const std::string& message, const char* note = nullptr,
                   const char* detail = "") noexcept
{
  if (note)
  {
    std::fprintf(stderr, "[%s] %s (%s%s)\n", toString(level), message.c_str(), note, detail);
  }
  else
  {
    std::fprintf(stderr, "[%s] %s\n", toString(level), message.c_str());
  }
}
}  // namespace

LogHandler stderrLogHandler()
{
  return [](LogLevel level, const std::string& message) { writeToStderr(level, message); };
}

void logTo(const LogHandler& handler, LogLevel level, const std::string& message) noexcept
{
  if (!handler)
  {
    writeToStderr(level, message);
    return;
  }
  try
  {
    handler(level, message);
  }
  catch (const std::exception& error)
  {
    writeToStderr(level, message, "the log handler threw: ", error.what());
  }
  catch (...)
  {
    writeToStderr(level, message, "the log handler threw");
  }
}

bool LogBudget::admit(std::chrono::steady_clock::time_point now, uint64_t& suppressed)
{
  if (!started_ || now - period_start_ >= period_)
  {
    started_ = true;
    period_start_ = now;
    emitted_in_period_ = 0;
  }
  if (emitted_in_period_ >= burst_)
  {
    ++suppressed_;
    return false;
  }
  ++emitted_in_period_;
  suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

LogThrottle::LogThrottle(std::chrono::steady_clock::duration period, uint32_t burst) : budget_(period, burst)
{
}

bool LogThrottle::admit(uint64_t& suppressed)
{
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  return budget_.admit(now, suppressed);
}

}  // namespace core
}  // namespace ur_reverse_interface
