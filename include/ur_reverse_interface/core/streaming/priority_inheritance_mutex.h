/**
 * @file priority_inheritance_mutex.h
 * @brief A mutex with priority inheritance, for locks a realtime thread shares with normally scheduled ones.
 */
#pragma once

#include <pthread.h>

#include <system_error>

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief A mutex (BasicLockable: lock and unlock, for std::lock_guard and std::unique_lock) with PTHREAD_PRIO_INHERIT:
 * while a SCHED_FIFO thread waits for it, the holder runs at the waiter's priority, so a normally scheduled holder that
 * the scheduler preempted cannot keep the realtime thread waiting for a time slice (priority inversion).
 *
 * Where the kernel has no priority-inheritance futexes (pthread_mutex_init fails with PTHREAD_PRIO_INHERIT), it is a
 * plain mutex; hasPriorityInheritance() tells. Like std::mutex, lock() throws std::system_error when the mutex cannot
 * be locked.
 */
class PriorityInheritanceMutex
{
public:
  PriorityInheritanceMutex()
  {
    pthread_mutexattr_t attributes;
    int result = pthread_mutexattr_init(&attributes);
    if (result == 0)
    {
      result = pthread_mutexattr_setprotocol(&attributes, PTHREAD_PRIO_INHERIT);
      if (result == 0)
      {
        result = pthread_mutex_init(&mutex_, &attributes);
      }
      pthread_mutexattr_destroy(&attributes);
    }
    priority_inheritance_ = result == 0;
    if (!priority_inheritance_)
    {
      result = pthread_mutex_init(&mutex_, nullptr);
      if (result != 0)
      {
        throw std::system_error(result, std::generic_category(), "pthread_mutex_init");
      }
    }
  }
  ~PriorityInheritanceMutex()
  {
    pthread_mutex_destroy(&mutex_);
  }
  PriorityInheritanceMutex(const PriorityInheritanceMutex&) = delete;
  PriorityInheritanceMutex& operator=(const PriorityInheritanceMutex&) = delete;

  void lock()
  {
    const int result = pthread_mutex_lock(&mutex_);
    if (result != 0)
    {
      throw std::system_error(result, std::generic_category(), "pthread_mutex_lock");
    }
  }
  void unlock()
  {
    pthread_mutex_unlock(&mutex_);  // only the holder unlocks (std::lock_guard), which cannot fail
  }
  /// False where the kernel could not give it priority inheritance.
  bool hasPriorityInheritance() const
  {
    return priority_inheritance_;
  }

private:
  pthread_mutex_t mutex_;
  bool priority_inheritance_ = false;
};

}  // namespace core
}  // namespace ur_reverse_interface
