#include "ur_reverse_interface/core/execution/trajectory_monitor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "format_number.h"
#include "spline_polynomial.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
/// Four significant digits: enough to read a tolerance violation by.
std::string brief(double value)
{
  return formatNumber(value, 4);
}
}  // namespace

const char* toString(TrajectoryVerdict verdict)
{
  switch (verdict)
  {
    case TrajectoryVerdict::RUNNING:
      return "RUNNING";
    case TrajectoryVerdict::SUCCEEDED:
      return "SUCCEEDED";
    case TrajectoryVerdict::PATH_TOLERANCE_VIOLATED:
      return "PATH_TOLERANCE_VIOLATED";
    case TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED:
      return "GOAL_TOLERANCE_VIOLATED";
  }
  return "UNKNOWN";
}

TrajectoryMonitor::TrajectoryMonitor(const std::vector<TrajectoryPoint>& points, const Vector6d& start,
                                     TrajectoryTolerances tolerances, std::vector<std::string> joint_names)
  : tolerances_(tolerances), joint_names_(std::move(joint_names))
{
  if (points.empty())
  {
    throw std::invalid_argument("a monitored trajectory needs at least one point");
  }
  if (joint_names_.size() != 6)
  {
    joint_names_.clear();
    for (std::size_t joint = 0; joint < 6; ++joint)
    {
      joint_names_.push_back("joint " + std::to_string(joint));
    }
  }
  // The state the next segment starts from, as the robot program carries it: the point's own values.
  Vector6d q0 = start, qd0{}, qdd0{};
  double time = 0.0;
  for (std::size_t k = 0; k < points.size(); ++k)
  {
    const TrajectoryPoint& point = points[k];
    if (point.type == TrajectoryPointType::CARTESIAN)
    {
      throw std::invalid_argument("a monitored trajectory has joint points only; point " + std::to_string(k) +
                                  " is a Cartesian one");
    }
    if (!std::isfinite(point.duration) || point.duration < 0.0)
    {
      throw std::invalid_argument("point " + std::to_string(k) + " has the duration " + brief(point.duration) + " s");
    }
    const bool last = k + 1 == points.size();
    const Vector6d& q1 = point.positions;
    Vector6d qd1{}, qdd1{};
    Segment segment;
    segment.start_time = time;
    segment.duration = point.duration;
    const double T = point.duration;
    if (point.type == TrajectoryPointType::SPLINE)
    {
      // The last point ends at rest (the robot program does the same).
      if (!last)
      {
        qd1 = point.velocities;
        qdd1 = point.accelerations;
      }
      const bool quintic = point.spline_type == SplineType::QUINTIC;
      if (T <= 0.0)
      {
        // Zero length (a first point at time 0, where the arm is): the point itself.
        for (std::size_t j = 0; j < 6; ++j)
        {
          segment.coefficients[0][j] = q1[j];
          segment.coefficients[1][j] = qd1[j];
          segment.coefficients[2][j] = 0.5 * qdd1[j];
        }
      }
      for (std::size_t j = 0; j < 6 && T > 0.0; ++j)
      {
        const std::array<double, 6> c = splineCoefficients(q0[j], qd0[j], qdd0[j], q1[j], qd1[j], qdd1[j], T, quintic);
        for (std::size_t order = 0; order < 6; ++order)
        {
          segment.coefficients[order][j] = c[order];
        }
      }
    }
    else
    {
      // movej: from rest to rest on the robot's own speed profile, which this plan does not model: a straight line
      // at constant speed for the feedback, and no path check.
      segment.movej = true;
      for (std::size_t j = 0; j < 6; ++j)
      {
        segment.coefficients[0][j] = q0[j];
        segment.coefficients[1][j] = T > 0.0 ? (q1[j] - q0[j]) / T : 0.0;
      }
    }
    segments_.push_back(segment);
    time += T;
    q0 = q1;
    qd0 = qd1;
    qdd0 = qdd1;
  }
  duration_ = time;
  end_.time = duration_;
  end_.positions = q0;
  start_.positions = start;
  departure_time_ = firstTimeAwayFromStart();
  desired_ = plannedAt(0.0);
  // Before the first state the arm is taken to be where the plan starts.
  actual_ = desired_;
}

double TrajectoryMonitor::firstTimeAwayFromStart() const
{
  const auto away = [this](double time) {
    const JointSample sample = plannedAt(time);
    for (std::size_t j = 0; j < 6; ++j)
    {
      if (std::abs(sample.positions[j] - start_.positions[j]) > MOVED_POSITION_RAD)
      {
        return true;
      }
    }
    return false;
  };
  // Sampled segment by segment (a segment that leaves and comes back within a sample's length is not seen: the
  // departure is then later, which only gives the robot more time), then narrowed down between two samples.
  constexpr int SAMPLES_PER_SEGMENT = 64;
  double before = 0.0;
  // A segment that holds the start (its polynomial the start itself) cannot leave it: a long hold of many points costs
  // no sampling (the monitor is made on the robot state's thread).
  const auto holds_start = [this](const Segment& segment) {
    for (std::size_t j = 0; j < 6; ++j)
    {
      if (std::abs(segment.coefficients[0][j] - start_.positions[j]) > MOVED_POSITION_RAD)
      {
        return false;
      }
      for (std::size_t order = 1; order < 6; ++order)
      {
        if (segment.coefficients[order][j] != 0.0)
        {
          return false;
        }
      }
    }
    return true;
  };
  for (const Segment& segment : segments_)
  {
    if (holds_start(segment))
    {
      before = segment.start_time + segment.duration;
      continue;
    }
    for (int k = 1; k <= SAMPLES_PER_SEGMENT && segment.duration > 0.0; ++k)
    {
      const double time = segment.start_time + segment.duration * k / SAMPLES_PER_SEGMENT;
      if (!away(time))
      {
        before = time;
        continue;
      }
      double after = time;
      for (int halving = 0; halving < 40; ++halving)
      {
        const double middle = 0.5 * (before + after);
        (away(middle) ? after : before) = middle;
      }
      return after;
    }
  }
  return duration_;
}

const TrajectoryMonitor::Segment* TrajectoryMonitor::segmentAt(double time) const
{
  // The last segment starting at or before time; a zero-length one is never it while a later one starts there too.
  auto next = std::upper_bound(segments_.begin(), segments_.end(), time,
                               [](double t, const Segment& segment) { return t < segment.start_time; });
  return next == segments_.begin() ? &segments_.front() : &*(next - 1);
}

JointSample TrajectoryMonitor::plannedAt(double time) const
{
  JointSample sample;
  sample.time = time;
  if (time >= duration_)
  {
    sample = end_;
    sample.time = time;
    return sample;
  }
  if (time <= 0.0)
  {
    sample = start_;
    sample.time = time;
    return sample;
  }
  const Segment* segment = segmentAt(time);
  const double t = std::min(time - segment->start_time, segment->duration);
  const std::array<Vector6d, 6>& c = segment->coefficients;
  for (std::size_t j = 0; j < 6; ++j)
  {
    if (segment->movej)
    {
      sample.positions[j] = c[0][j] + c[1][j] * t;
      sample.velocities[j] = c[1][j];
      continue;
    }
    sample.positions[j] = c[0][j] + t * (c[1][j] + t * (c[2][j] + t * (c[3][j] + t * (c[4][j] + t * c[5][j]))));
    sample.velocities[j] =
        c[1][j] + t * (2.0 * c[2][j] + t * (3.0 * c[3][j] + t * (4.0 * c[4][j] + t * 5.0 * c[5][j])));
    sample.accelerations[j] = 2.0 * c[2][j] + t * (6.0 * c[3][j] + t * (12.0 * c[4][j] + t * 20.0 * c[5][j]));
  }
  return sample;
}

std::string TrajectoryMonitor::firstViolation(const JointTolerances& limits, const JointSample& target,
                                              const char* which) const
{
  for (std::size_t j = 0; j < 6; ++j)
  {
    const double position_error = std::abs(actual_.positions[j] - target.positions[j]);
    if (limits.position[j] > 0.0 && !(position_error <= limits.position[j]))
    {
      return jointName(j) + " is " + brief(position_error) + " rad from its " + which + " position (tolerance " +
             brief(limits.position[j]) + " rad) at " + brief(time_) + " s of the trajectory";
    }
    const double velocity_error = std::abs(actual_.velocities[j] - target.velocities[j]);
    if (limits.velocity[j] > 0.0 && !(velocity_error <= limits.velocity[j]))
    {
      return jointName(j) + " moves " + brief(velocity_error) + " rad/s off its " + which + " velocity (tolerance " +
             brief(limits.velocity[j]) + " rad/s) at " + brief(time_) + " s of the trajectory";
    }
  }
  return "";
}

TrajectoryVerdict TrajectoryMonitor::checkGoal()
{
  if (!has_state_)
  {
    reason_ = "no robot state arrived while the trajectory ran: the goal tolerances cannot be checked";
    return verdict_ = TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED;
  }
  const std::string violation = firstViolation(tolerances_.goal, end_, "goal");
  // Before the robot's own end, only goal positions checked for every joint tell an arm at the goal from one that
  // has not left yet.
  const bool positions_checked = std::all_of(tolerances_.goal.position.begin(), tolerances_.goal.position.end(),
                                             [](double tolerance) { return tolerance > 0.0; });
  if (violation.empty() && (robot_finished_ || positions_checked))
  {
    return verdict_ = TrajectoryVerdict::SUCCEEDED;
  }
  if (!violation.empty() && tolerances_.goal_time > 0.0 && time_ > duration_ + tolerances_.goal_time)
  {
    reason_ = violation + ", " + brief(tolerances_.goal_time) + " s (goal_time_tolerance) after the planned end";
    return verdict_ = TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED;
  }
  if (!violation.empty() && robot_finished_ && tolerances_.goal_time <= 0.0)
  {
    reason_ = "the robot ended the trajectory, but " + violation;
    return verdict_ = TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED;
  }
  if (!robot_finished_ && time_ > duration_ + std::max(0.0, tolerances_.goal_time) + ROBOT_END_BACKSTOP_SECONDS)
  {
    reason_ = "the robot had not ended the trajectory " + brief(ROBOT_END_BACKSTOP_SECONDS) +
              " s (trajectory time) after its planned end" + (violation.empty() ? "" : ", and " + violation);
    return verdict_ = TrajectoryVerdict::GOAL_TOLERANCE_VIOLATED;
  }
  return TrajectoryVerdict::RUNNING;
}

TrajectoryVerdict TrajectoryMonitor::onRobotState(const Vector6d& positions, const Vector6d& velocities,
                                                  double timestamp, double speed_scaling)
{
  if (verdict_ != TrajectoryVerdict::RUNNING)
  {
    return verdict_;
  }
  if (has_state_)
  {
    const double elapsed = timestamp - last_timestamp_;
    const double scaling = std::isfinite(speed_scaling) ? std::clamp(speed_scaling, 0.0, 1.0) : 0.0;
    if (std::isfinite(elapsed) && elapsed > 0.0)
    {
      time_ += elapsed * scaling;
    }
  }
  has_state_ = true;
  last_timestamp_ = timestamp;
  actual_.time = time_;
  actual_.positions = positions;
  actual_.velocities = velocities;
  desired_ = plannedAt(time_);
  if (robot_finished_ || time_ >= duration_)
  {
    // As joint_trajectory_controller: from the planned end on, within the goal tolerances is success.
    return checkGoal();
  }
  if (!segmentAt(time_)->movej)
  {
    std::string violation = firstViolation(tolerances_.path, desired_, "planned");
    if (!violation.empty())
    {
      reason_ = std::move(violation);
      return verdict_ = TrajectoryVerdict::PATH_TOLERANCE_VIOLATED;
    }
  }
  return TrajectoryVerdict::RUNNING;
}

TrajectoryVerdict TrajectoryMonitor::onRobotFinished()
{
  robot_finished_ = true;
  if (verdict_ != TrajectoryVerdict::RUNNING)
  {
    return verdict_;
  }
  return checkGoal();
}

}  // namespace core
}  // namespace ur_reverse_interface
