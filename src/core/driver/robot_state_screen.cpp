#include "ur_reverse_interface/core/driver/robot_state_screen.h"

#include <cmath>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using rtde::OutputVariable;

bool finite(const rtde::Vector6& values)
{
  for (const double value : values)
  {
    if (!std::isfinite(value))
    {
      return false;
    }
  }
  return true;
}
}  // namespace

const char* toString(StateRefusal refusal)
{
  switch (refusal)
  {
    case StateRefusal::NONE:
      return "NONE";
    case StateRefusal::NON_FINITE:
      return "NON_FINITE";
    case StateRefusal::NOT_AFTER_THE_LAST:
      return "NOT_AFTER_THE_LAST";
  }
  return "unknown";
}

bool allFinite(const rtde::RobotState& state)
{
  const std::pair<OutputVariable, const rtde::Vector6*> vectors[] = {
    { OutputVariable::TARGET_Q, &state.target_q },
    { OutputVariable::TARGET_QD, &state.target_qd },
    { OutputVariable::TARGET_QDD, &state.target_qdd },
    { OutputVariable::TARGET_CURRENT, &state.target_current },
    { OutputVariable::TARGET_MOMENT, &state.target_moment },
    { OutputVariable::ACTUAL_Q, &state.actual_q },
    { OutputVariable::ACTUAL_QD, &state.actual_qd },
    { OutputVariable::ACTUAL_CURRENT, &state.actual_current },
    { OutputVariable::ACTUAL_TCP_POSE, &state.actual_tcp_pose },
    { OutputVariable::ACTUAL_TCP_SPEED, &state.actual_tcp_speed },
    { OutputVariable::ACTUAL_TCP_FORCE, &state.actual_tcp_force },
    { OutputVariable::TARGET_TCP_POSE, &state.target_tcp_pose },
    { OutputVariable::TARGET_TCP_SPEED, &state.target_tcp_speed },
    { OutputVariable::JOINT_TEMPERATURES, &state.joint_temperatures },
  };
  for (const auto& [variable, values] : vectors)
  {
    if (state.has(variable) && !finite(*values))
    {
      return false;
    }
  }
  const std::pair<OutputVariable, double> scalars[] = {
    { OutputVariable::TIMESTAMP, state.timestamp },
    { OutputVariable::SPEED_SCALING, state.speed_scaling },
    { OutputVariable::TARGET_SPEED_FRACTION, state.target_speed_fraction },
  };
  for (const auto& [variable, value] : scalars)
  {
    if (state.has(variable) && !std::isfinite(value))
    {
      return false;
    }
  }
  return true;
}

ScreenedState RobotStateScreen::onState(const rtde::RobotState& state)
{
  ScreenedState screened;
  if (!allFinite(state))
  {
    screened.refusal = StateRefusal::NON_FINITE;
  }
  else if (state.has(OutputVariable::TIMESTAMP) && last_timestamp_ && state.timestamp <= *last_timestamp_)
  {
    screened.refusal = StateRefusal::NOT_AFTER_THE_LAST;
  }
  else if (state.has(OutputVariable::TIMESTAMP))
  {
    if (last_timestamp_)
    {
      screened.since_last = state.timestamp - *last_timestamp_;
    }
    last_timestamp_ = state.timestamp;
  }
  if (!state.has(OutputVariable::SAFETY_MODE))
  {
    return screened;
  }
  if (rtde::inSafetyStop(state))
  {
    clear_states_ = 0;
    if (!stopped_)
    {
      stopped_ = true;
      screened.safety = SafetyChange::STOPPED;
    }
    return screened;
  }
  if (!stopped_)
  {
    return screened;
  }
  clear_states_ = screened.usable() ? clear_states_ + 1 : 0;
  if (clear_states_ >= release_after_)
  {
    stopped_ = false;
    clear_states_ = 0;
    screened.safety = SafetyChange::RELEASED;
  }
  return screened;
}

}  // namespace core
}  // namespace ur_reverse_interface
