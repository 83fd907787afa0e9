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

LogHandler stderrLogHandler()
{
  return [](LogLevel level, const std::string& message) {
    // One fprintf call per line keeps lines from different threads whole.
    std::fprintf(stderr, "[%s] %s\n", toString(level), message.c_str());
  };
}

void logTo(const LogHandler& handler, LogLevel level, const std::string& message) noexcept
{
  if (!handler)
  {
    std::fprintf(stderr, "[%s] %s\n", toString(level), message.c_str());
    return;
  }
  try
  {
    handler(level, message);
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "[%s] %s (the log handler threw: %s)\n", toString(level), message.c_str(), error.what());
  }
  catch (...)
  {
    std::fprintf(stderr, "[%s] %s (the log handler threw)\n", toString(level), message.c_str());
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
