#include "ur_reverse_interface/core/streaming/realtime_thread.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <cerrno>
#include <cstring>

namespace ur_reverse_interface
{
namespace core
{
RealtimeStatus applyRealtimeSettings(int priority, bool minimal_timer_slack, bool lock_memory)
{
  RealtimeStatus status;
  std::string summary;
  if (priority > 0)
  {
    sched_param parameters{};
    parameters.sched_priority = priority;
    const int result = pthread_setschedparam(pthread_self(), SCHED_FIFO, &parameters);
    status.fifo_scheduling = result == 0;
    status.priority = status.fifo_scheduling ? priority : 0;
    summary = status.fifo_scheduling
                  ? "SCHED_FIFO " + std::to_string(priority)
                  : std::string("normal scheduling (SCHED_FIFO refused: ") + std::strerror(result) + ")";
  }
  else
  {
    summary = "normal scheduling (not asked for SCHED_FIFO)";
  }
  if (minimal_timer_slack)
  {
    status.minimal_timer_slack = prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0;
    summary += status.minimal_timer_slack ? ", timer slack 1 ns" : ", default timer slack";
  }
  if (lock_memory)
  {
    status.memory_locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    summary +=
        status.memory_locked ? ", memory locked" : std::string(", memory not locked (") + std::strerror(errno) + ")";
  }
  status.summary = summary;
  return status;
}

}  // namespace core
}  // namespace ur_reverse_interface
