#include "ur_reverse_interface/core/protocol/spline_speed.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "format_number.h"
#include "spline_polynomial.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
/// Samples of a quintic segment's velocity (a quartic): between two of them its peak exceeds the larger by at most
/// max|v''| (T / 200)^2 / 8, a few millionths of the segment's own scale.
constexpr int QUINTIC_VELOCITY_SAMPLES = 200;

}  // namespace

PeakJointSpeed peakSplineJointSpeed(const SplineState& start, const TrajectoryPoint& end)
{
  PeakJointSpeed peak;
  const double T = end.duration;
  if (!(T > 0.0))
  {
    return peak;
  }
  const bool quintic = end.spline_type == SplineType::QUINTIC;
  for (std::size_t j = 0; j < 6; ++j)
  {
    // Cubic segments take no accelerations (the robot program's are zero there).
    const std::array<double, 6> c =
        splineCoefficients(start.positions[j], start.velocities[j], quintic ? start.accelerations[j] : 0.0,
                           end.positions[j], end.velocities[j], quintic ? end.accelerations[j] : 0.0, T, quintic);
    const auto consider = [&](double t) {
      const double velocity = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
      if (std::fabs(velocity) > peak.speed)
      {
        peak.speed = std::fabs(velocity);
        peak.joint = j;
      }
    };
    consider(0.0);
    consider(T);
    if (quintic)
    {
      for (int k = 1; k < QUINTIC_VELOCITY_SAMPLES; ++k)
      {
        consider(T * k / QUINTIC_VELOCITY_SAMPLES);
      }
    }
    else if (c[3] != 0.0)
    {
      // A cubic's velocity is a parabola: its extreme is where the acceleration 2 c[2] + 6 c[3] t is zero.
      const double vertex = -c[2] / (3.0 * c[3]);
      if (vertex > 0.0 && vertex < T)
      {
        consider(vertex);
      }
    }
  }
  return peak;
}

Status checkSplineSpeeds(const std::vector<TrajectoryPoint>& points, const std::optional<Vector6d>& arm_target,
                         double max_joint_speed)
{
  std::optional<SplineState> state;
  if (arm_target)
  {
    state = SplineState{ *arm_target, Vector6d{}, Vector6d{} };
  }
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    const TrajectoryPoint& point = points[i];
    switch (point.type)
    {
      case TrajectoryPointType::SPLINE: {
        TrajectoryPoint end = point;
        if (i + 1 == points.size())
        {
          // The robot program ends a trajectory at rest at its last point.
          end.velocities = Vector6d{};
          end.accelerations = Vector6d{};
        }
        if (state)
        {
          const PeakJointSpeed peak = peakSplineJointSpeed(*state, end);
          if (peak.speed > max_joint_speed * (1.0 + 1e-9))
          {
            return Status::failure("point " + std::to_string(i) + ": its spline segment (" +
                                   formatNumber(point.duration, 4) + " s) needs joint " + std::to_string(peak.joint) +
                                   " at " + formatNumber(peak.speed, 4) + " rad/s, beyond max_joint_speed " +
                                   formatNumber(max_joint_speed, 4) + " rad/s");
          }
        }
        const bool quintic = point.spline_type == SplineType::QUINTIC;
        state = SplineState{ end.positions, end.velocities, quintic ? end.accelerations : Vector6d{} };
        break;
      }
      case TrajectoryPointType::JOINT:
        state = SplineState{ point.positions, Vector6d{}, Vector6d{} };
        break;
      case TrajectoryPointType::CARTESIAN:
        state.reset();
        break;
    }
  }
  return Status::success();
}

}  // namespace core
}  // namespace ur_reverse_interface
