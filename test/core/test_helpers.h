// Helpers shared by the core's socket tests: log capture, event recording and condition waits with timeouts.
#pragma once

#include <dirent.h>
#include <gtest/gtest.h>
#include <pthread.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <initializer_list>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../loopback_config.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/robot_client/robot_socket.h"

namespace ur_reverse_interface
{
namespace core
{
namespace testing_helpers
{

using namespace std::chrono_literals;
// The loopback robot of the server tests; `using namespace testing_helpers` brings these along.
using robot_client::ReadResult;
using robot_client::RobotSocket;

/// Generous bound for anything that happens on loopback; only reached when the code under test is broken.
constexpr std::chrono::milliseconds EVENT_TIMEOUT{ 5000 };

/// Collects log messages; lets tests wait for one containing a given text.
class LogCapture
{
public:
  LogHandler handler()
  {
    return [this](LogLevel level, const std::string& message) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        messages_.push_back(std::string(toString(level)) + " " + message);
      }
      changed_.notify_all();
    };
  }

  bool waitFor(const std::string& text, std::chrono::milliseconds timeout = EVENT_TIMEOUT)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return containsLocked(text); });
  }

  bool contains(const std::string& text)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return containsLocked(text);
  }

  /// Messages containing @p text.
  std::size_t count(const std::string& text)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t found = 0;
    for (const auto& message : messages_)
    {
      found += message.find(text) != std::string::npos ? 1 : 0;
    }
    return found;
  }

  std::string all()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string joined;
    for (const auto& message : messages_)
    {
      joined += message + "\n";
    }
    return joined;
  }

private:
  bool containsLocked(const std::string& text) const
  {
    for (const auto& message : messages_)
    {
      if (message.find(text) != std::string::npos)
      {
        return true;
      }
    }
    return false;
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::string> messages_;
};

/// Records values delivered by callbacks on another thread.
template <typename T>
class EventRecorder
{
public:
  void record(const T& value)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      events_.push_back(value);
    }
    changed_.notify_all();
  }

  /// Waits until at least @p count events arrived.
  bool waitForCount(std::size_t count, std::chrono::milliseconds timeout = EVENT_TIMEOUT)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return events_.size() >= count; });
  }

  std::vector<T> events()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return events_;
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<T> events_;
};

/// The calling thread's name (what `top -H` shows).
inline std::string nameOfThisThread()
{
  char name[16] = {};
  pthread_getname_np(pthread_self(), name, sizeof name);
  return name;
}

/// loopback::onFreeLoopbackPort(), logging to @p log.
template <typename ServerConfig>
ServerConfig onFreeLoopbackPort(ServerConfig config, LogCapture& log)
{
  return loopback::onFreeLoopbackPort(std::move(config), log.handler());
}

/// Polls @p condition until it holds or @p timeout passes; for state that no callback announces.
inline bool waitUntil(const std::function<bool()>& condition, std::chrono::milliseconds timeout = EVENT_TIMEOUT)
{
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition())
  {
    if (std::chrono::steady_clock::now() > deadline)
    {
      return false;
    }
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

/// Number of entries in a /proc directory of this process, e.g. "fd" or "task".
inline std::size_t countProcEntries(const std::string& name)
{
  DIR* directory = opendir(("/proc/self/" + name).c_str());
  if (directory == nullptr)
  {
    ADD_FAILURE() << "cannot open /proc/self/" << name;
    return 0;
  }
  std::size_t count = 0;
  while (const dirent* entry = readdir(directory))
  {
    if (entry->d_name[0] != '.')
    {
      ++count;
    }
  }
  closedir(directory);
  return count;
}

#ifdef ROBOT_PROGRAM_PATH
/// The robot program shipped in urscript/, as a template.
inline std::string shippedProgramTemplate()
{
  std::string text;
  const Status status = loadRobotProgramTemplate(ROBOT_PROGRAM_PATH, text);
  EXPECT_TRUE(status.ok()) << status.reason();
  return text;
}
#endif

/// Big-endian bytes of the given int32 values, written out independently of the codec under test.
inline std::vector<uint8_t> bigEndian(std::initializer_list<int64_t> values)
{
  std::vector<uint8_t> bytes;
  for (const int64_t value : values)
  {
    const uint32_t bits = static_cast<uint32_t>(static_cast<int32_t>(value));
    bytes.push_back(static_cast<uint8_t>((bits >> 24) & 0xff));
    bytes.push_back(static_cast<uint8_t>((bits >> 16) & 0xff));
    bytes.push_back(static_cast<uint8_t>((bits >> 8) & 0xff));
    bytes.push_back(static_cast<uint8_t>(bits & 0xff));
  }
  return bytes;
}

}  // namespace testing_helpers
}  // namespace core
}  // namespace ur_reverse_interface
