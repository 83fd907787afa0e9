// The thread a benchmark nodelet does its work on, so that the manager's threads stay free.
#pragma once

#include <atomic>
#include <thread>
#include <utility>

namespace ur_reverse_interface
{
namespace bench
{
/// A thread that is told to stop and joined when this is destroyed: declare it after every member its body uses.
class WorkerThread
{
public:
  WorkerThread() = default;
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  ~WorkerThread()
  {
    stop_ = true;
    if (thread_.joinable())
    {
      thread_.join();
    }
  }

  /// Runs @p body on the thread; @p body ends soon after stopping() turned true.
  template <typename Body>
  void start(Body body)
  {
    thread_ = std::thread(std::move(body));
  }

  /// True once the thread is to stop.
  const std::atomic<bool>& stopping() const
  {
    return stop_;
  }

private:
  std::atomic<bool> stop_{ false };
  std::thread thread_;
};

}  // namespace bench
}  // namespace ur_reverse_interface
