#include "ur_reverse_interface/core/streaming/robot_step_pacing.h"

#include <cmath>

namespace ur_reverse_interface
{
namespace core
{
bool RobotStepPacing::tellsThePhase(std::optional<double> since_last, Clock::time_point arrived) const
{
  const double step = std::chrono::duration<double>(step_time_).count();
  if (!since_last || std::fabs(*since_last - step) > 0.1 * step)
  {
    return false;  // not one state per step (a lower RTDE rate, skipped packages, the first state)
  }
  const int64_t last = last_paced_ns_.load();
  // A state of a burst (the PC read it late) arrives within a fraction of a step of the one before.
  return last == 0 || nanosecondsOf(arrived) - last >= step_time_.count() / 2;
}

bool RobotStepPacing::recentlyPaced(Clock::time_point now) const
{
  const int64_t last = last_paced_ns_.load();
  return last != 0 && nanosecondsOf(now) - last < 5 * step_time_.count();
}

}  // namespace core
}  // namespace ur_reverse_interface
