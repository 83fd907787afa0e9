/**
 * @file realtime_thread.h
 * @brief The realtime settings of the calling thread (SCHED_FIFO, timer slack, locked memory), asked for in one place.
 */
#pragma once

#include <string>

namespace ur_reverse_interface
{
namespace core
{
/// What a thread got of the realtime settings it asked for.
struct RealtimeStatus
{
  bool fifo_scheduling = false;
  int priority = 0;
  bool minimal_timer_slack = false;
  bool memory_locked = false;
  /// Human-readable summary, e.g. "SCHED_FIFO 80, timer slack 1 ns, memory not locked (lock_memory is off)".
  std::string summary = "not started";
};

/**
 * @brief Asks for the calling thread's realtime settings and says what it got; never fails, a refused setting is
 *        reported in the result (the thread then runs normally scheduled).
 * @param priority SCHED_FIFO priority 1..99; 0 leaves the scheduling alone.
 * @param minimal_timer_slack 1 ns timer slack, so that absolute-deadline sleeps wake on time.
 * @param lock_memory mlockall(MCL_CURRENT | MCL_FUTURE): the whole process's memory, every other nodelet of a shared
 *        manager included; an opt-in for a process of its own. The summary mentions memory only when asked to lock it.
 */
RealtimeStatus applyRealtimeSettings(int priority, bool minimal_timer_slack, bool lock_memory);

}  // namespace core
}  // namespace ur_reverse_interface
