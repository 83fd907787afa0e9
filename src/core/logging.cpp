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

void logTo(const LogHandler& handler, LogLevel level, const std::string& message)
{
  if (handler)
  {
    handler(level, message);
  }
  else
  {
    stderrLogHandler()(level, message);
  }
}

LogThrottle::LogThrottle(std::chrono::steady_clock::duration period) : period_(period)
{
}

bool LogThrottle::admit(uint64_t& suppressed)
{
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (emitted_once_ && now - last_emitted_ < period_)
  {
    ++suppressed_;
    return false;
  }
  emitted_once_ = true;
  last_emitted_ = now;
  suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

}  // namespace core
}  // namespace ur_reverse_interface
