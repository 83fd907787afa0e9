// Helpers shared by the rostest checkers.
#pragma once

#include <ros/ros.h>

#include <cmath>
#include <cstdint>
#include <functional>

#include "ur_reverse_interface/core/protocol.h"

namespace ur_reverse_interface
{
namespace rostest_helpers
{
/// Polls @p condition every 5 ms until it holds, @p timeout passes or ROS shuts down.
inline bool waitFor(const std::function<bool()>& condition, ros::WallDuration timeout = ros::WallDuration(10.0))
{
  const ros::WallTime deadline = ros::WallTime::now() + timeout;
  while (!condition())
  {
    if (ros::WallTime::now() > deadline || !ros::ok())
    {
      return false;
    }
    ros::WallDuration(0.005).sleep();
  }
  return true;
}

/// The wire integer of a value, computed independently of the codec: round(value * 1e6).
inline int32_t wire(double value)
{
  return static_cast<int32_t>(std::lround(value * core::MULT_JOINTSTATE));
}

}  // namespace rostest_helpers
}  // namespace ur_reverse_interface
