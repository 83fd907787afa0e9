#include "ur_reverse_interface/core/execution/trajectory_start_watch.h"

#include <algorithm>
#include <cmath>

#include "format_number.h"

namespace ur_reverse_interface
{
namespace core
{
TrajectoryStartWatch::TrajectoryStartWatch(double timeout_s, double leftover_points_s)
  : timeout_(std::isfinite(timeout_s) && timeout_s > 0.0 ? timeout_s : 0.0),
    leftover_points_(std::isfinite(leftover_points_s) && leftover_points_s > 0.0 ? leftover_points_s : 0.0)
{
}

bool TrajectoryStartWatch::onRobotState(const rtde::RobotState& state, TrajectoryStartStage stage,
                                        double planned_departure)
{
  if (overdue_)
  {
    return true;
  }
  if (stage != stage_)
  {
    stage_ = stage;
    waited_ = 0.0;
  }
  const bool playing = state.has(rtde::OutputVariable::RUNTIME_STATE) &&
                       state.runtime_state == static_cast<uint32_t>(rtde::RuntimeState::PLAYING);
  if (std::isfinite(state.timestamp))
  {
    const double elapsed = state.timestamp - last_timestamp_;
    if (has_state_ && elapsed > 0.0 && playing && !rtde::inSafetyStop(state))
    {
      const double speed = rtde::speedScalingFactor(state);
      waited_ += elapsed * (std::isfinite(speed) ? std::clamp(speed, 0.0, 1.0) : 0.0);
    }
    // Back in time too: the base for the next state (a clock that started again counts on from here).
    has_state_ = true;
    last_timestamp_ = state.timestamp;
  }

  const bool departing = stage == TrajectoryStartStage::DEPARTURE;
  const double departure = departing && std::isfinite(planned_departure) ? std::max(0.0, planned_departure) : 0.0;
  const double leftover = departing ? leftover_points_ : 0.0;
  if (waited_ <= departure + leftover + timeout_)
  {
    return false;
  }
  overdue_ = true;
  const std::string counted = " (robot time while its program played, at the speed it ran)";
  if (stage == TrajectoryStartStage::ARM_AT_REST)
  {
    reason_ = "the arm did not come to rest to start the trajectory within " + formatNumber(timeout_, 4) + " s" +
              counted + ", and the robot reported no result";
  }
  else
  {
    reason_ = "the robot did not start the trajectory: its target was still at the start " + formatNumber(timeout_, 4) +
              " s" + counted + " after the plan left it (at " + formatNumber(departure, 4) +
              " s) and the time to read away a replaced trajectory's points (" + formatNumber(leftover, 4) +
              " s), and it reported no result";
  }
  return true;
}

}  // namespace core
}  // namespace ur_reverse_interface
