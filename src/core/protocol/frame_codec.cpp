#include "ur_reverse_interface/core/protocol/frame_codec.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "format_number.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr double MAX_SCALED = static_cast<double>(std::numeric_limits<int32_t>::max());

Status scaleVectorToWire(const Vector6d& values, int32_t* wire_values, const char* what)
{
  for (std::size_t i = 0; i < values.size(); ++i)
  {
    const Status status = scaleToWire(values[i], wire_values[i], what);
    if (!status.ok())
    {
      return Status::failure(status.reason() + " (index " + std::to_string(i) + ")");
    }
  }
  return Status::success();
}

Status checkNonNegative(double value, const char* what)
{
  // NaN fails the comparison too; scaleToWire() reports it more precisely later.
  if (value < 0.0)
  {
    return Status::failure(std::string(what) + " = " + formatNumber(value) + " is negative");
  }
  return Status::success();
}

bool isZero(const Vector6d& values)
{
  for (const double value : values)
  {
    if (value != 0.0)
    {
      return false;
    }
  }
  return true;
}

template <std::size_t N>
bool fieldsAreZero(const std::array<int32_t, N>& fields, std::size_t first, std::size_t last)
{
  for (std::size_t i = first; i <= last; ++i)
  {
    if (fields[i] != 0)
    {
      return false;
    }
  }
  return true;
}

ReverseFrame makeFrame(int32_t read_timeout_ms, ControlMode mode)
{
  ReverseFrame frame{};
  frame[FRAME_READ_TIMEOUT_INDEX] = read_timeout_ms;
  frame[FRAME_CONTROL_MODE_INDEX] = static_cast<int32_t>(mode);
  return frame;
}

bool isKnownAction(TrajectoryControlMessage action)
{
  return action == TrajectoryControlMessage::CANCEL || action == TrajectoryControlMessage::NOOP ||
         action == TrajectoryControlMessage::START;
}

bool isKnownAction(FreedriveControlMessage action)
{
  return action == FreedriveControlMessage::STOP || action == FreedriveControlMessage::NOOP ||
         action == FreedriveControlMessage::START;
}

}  // namespace

Status scaleToWire(double value, int32_t& wire_value, const char* what)
{
  if (std::isnan(value))
  {
    return Status::failure(std::string(what) + " is NaN");
  }
  if (std::isinf(value))
  {
    return Status::failure(std::string(what) + " is " + (value > 0 ? "+" : "-") + "infinite");
  }
  const double scaled = std::round(value * MULT_JOINTSTATE);
  if (scaled > MAX_SCALED || scaled < -MAX_SCALED)
  {
    return Status::failure(std::string(what) + " = " + formatNumber(value) +
                           " does not fit the wire format (|value| <= 2147.483647)");
  }
  wire_value = static_cast<int32_t>(scaled);
  return Status::success();
}

double scaleFromWire(int32_t wire_value)
{
  return static_cast<double>(wire_value) / MULT_JOINTSTATE;
}

Status buildMotionFrame(ControlMode mode, const Vector6d& target, int32_t read_timeout_ms, ReverseFrame& frame)
{
  if (!isRealtimeMode(mode))
  {
    return Status::failure(std::string("control mode ") + toString(mode) +
                           " is not a motion mode (SERVOJ, SPEEDJ, SPEEDL, POSE)");
  }
  ReverseFrame built = makeFrame(read_timeout_ms, mode);
  const Status status = scaleVectorToWire(target, &built[FRAME_FIRST_VALUE_INDEX], "motion target value");
  if (!status.ok())
  {
    return status;
  }
  frame = built;
  return Status::success();
}

Status buildTrajectoryControlFrame(TrajectoryControlMessage action, int32_t point_number, int32_t read_timeout_ms,
                                   ReverseFrame& frame)
{
  if (!isKnownAction(action))
  {
    return Status::failure("unknown trajectory action " + std::to_string(static_cast<int32_t>(action)));
  }
  if (point_number < 0)
  {
    return Status::failure("trajectory point count " + std::to_string(point_number) + " is negative");
  }
  frame = makeFrame(read_timeout_ms, ControlMode::FORWARD);
  frame[FRAME_ACTION_INDEX] = static_cast<int32_t>(action);
  frame[FRAME_POINT_COUNT_INDEX] = point_number;
  return Status::success();
}

Status buildFreedriveFrame(FreedriveControlMessage action, int32_t read_timeout_ms, ReverseFrame& frame)
{
  if (!isKnownAction(action))
  {
    return Status::failure("unknown freedrive action " + std::to_string(static_cast<int32_t>(action)));
  }
  frame = makeFrame(read_timeout_ms, ControlMode::FREEDRIVE);
  frame[FRAME_ACTION_INDEX] = static_cast<int32_t>(action);
  return Status::success();
}

ReverseFrame buildIdleFrame(int32_t read_timeout_ms)
{
  return makeFrame(read_timeout_ms, ControlMode::IDLE);
}

ReverseFrame buildStoppedFrame()
{
  return makeFrame(static_cast<int32_t>(STOPPED_READ_TIMEOUT.count()), ControlMode::STOPPED);
}

Status validateReverseFrame(const ReverseFrame& frame, std::chrono::milliseconds step_time)
{
  ControlMode mode = ControlMode::UNINITIALIZED;
  if (!controlModeFromWire(frame[FRAME_CONTROL_MODE_INDEX], mode))
  {
    return Status::failure("unknown control mode " + std::to_string(frame[FRAME_CONTROL_MODE_INDEX]));
  }
  const int32_t timeout = frame[FRAME_READ_TIMEOUT_INDEX];
  int32_t resolved = 0;
  const Status timeout_status = resolveReadTimeout(mode, std::chrono::milliseconds(timeout), step_time, resolved);
  if (!timeout_status.ok())
  {
    return timeout_status;
  }
  if (resolved != timeout)
  {
    return Status::failure(std::string("read timeout ") + std::to_string(timeout) + " ms is not allowed for " +
                           toString(mode) + " (the policy makes it " + std::to_string(resolved) + " ms)");
  }
  switch (mode)
  {
    case ControlMode::FORWARD:
      if (!isKnownAction(static_cast<TrajectoryControlMessage>(frame[FRAME_ACTION_INDEX])))
      {
        return Status::failure("unknown trajectory action " + std::to_string(frame[FRAME_ACTION_INDEX]));
      }
      if (frame[FRAME_POINT_COUNT_INDEX] < 0)
      {
        return Status::failure("trajectory point count " + std::to_string(frame[FRAME_POINT_COUNT_INDEX]) +
                               " is negative");
      }
      if (!fieldsAreZero(frame, 3, 6))
      {
        return Status::failure("FORWARD frame has data in fields 3-6");
      }
      break;
    case ControlMode::FREEDRIVE:
      if (!isKnownAction(static_cast<FreedriveControlMessage>(frame[FRAME_ACTION_INDEX])))
      {
        return Status::failure("unknown freedrive action " + std::to_string(frame[FRAME_ACTION_INDEX]));
      }
      if (!fieldsAreZero(frame, 2, 6))
      {
        return Status::failure("FREEDRIVE frame has data in fields 2-6");
      }
      break;
    case ControlMode::IDLE:
    case ControlMode::STOPPED:
      if (!fieldsAreZero(frame, 1, 6))
      {
        return Status::failure(std::string(toString(mode)) + " frame has data in fields 1-6");
      }
      break;
    default:
      break;
  }
  return Status::success();
}

Status CheckedFrame::check(const ReverseFrame& frame, std::chrono::milliseconds step_time, CheckedFrame& checked)
{
  const Status valid = validateReverseFrame(frame, step_time);
  if (valid.ok())
  {
    checked = CheckedFrame(frame, step_time);
  }
  return valid;
}

void encodeFields(const int32_t* fields, std::size_t field_count, uint8_t* bytes)
{
  for (std::size_t i = 0; i < field_count; ++i)
  {
    const uint32_t value = static_cast<uint32_t>(fields[i]);
    bytes[4 * i + 0] = static_cast<uint8_t>(value >> 24);
    bytes[4 * i + 1] = static_cast<uint8_t>(value >> 16);
    bytes[4 * i + 2] = static_cast<uint8_t>(value >> 8);
    bytes[4 * i + 3] = static_cast<uint8_t>(value);
  }
}

void decodeFields(const uint8_t* bytes, std::size_t field_count, int32_t* fields)
{
  for (std::size_t i = 0; i < field_count; ++i)
  {
    const uint32_t value = (static_cast<uint32_t>(bytes[4 * i + 0]) << 24) |
                           (static_cast<uint32_t>(bytes[4 * i + 1]) << 16) |
                           (static_cast<uint32_t>(bytes[4 * i + 2]) << 8) | static_cast<uint32_t>(bytes[4 * i + 3]);
    fields[i] = static_cast<int32_t>(value);
  }
}

ReverseFrameBytes encodeReverseFrame(const ReverseFrame& frame)
{
  return encodeFieldArray(frame);
}

ReverseFrame decodeReverseFrame(const ReverseFrameBytes& bytes)
{
  return decodeFieldArray(bytes);
}

TrajectoryPoint TrajectoryPoint::joint(const Vector6d& positions, double duration, double blend_radius, double velocity,
                                       double acceleration)
{
  TrajectoryPoint point;
  point.type = TrajectoryPointType::JOINT;
  point.positions = positions;
  point.duration = duration;
  point.blend_radius = blend_radius;
  point.velocity = velocity;
  point.acceleration = acceleration;
  return point;
}

TrajectoryPoint TrajectoryPoint::cartesian(const Vector6d& pose, double duration, double blend_radius, double velocity,
                                           double acceleration)
{
  TrajectoryPoint point = joint(pose, duration, blend_radius, velocity, acceleration);
  point.type = TrajectoryPointType::CARTESIAN;
  return point;
}

TrajectoryPoint TrajectoryPoint::cubicSpline(const Vector6d& positions, const Vector6d& velocities, double duration)
{
  TrajectoryPoint point;
  point.type = TrajectoryPointType::SPLINE;
  point.spline_type = SplineType::CUBIC;
  point.positions = positions;
  point.velocities = velocities;
  point.duration = duration;
  return point;
}

TrajectoryPoint TrajectoryPoint::quinticSpline(const Vector6d& positions, const Vector6d& velocities,
                                               const Vector6d& accelerations, double duration)
{
  TrajectoryPoint point = cubicSpline(positions, velocities, duration);
  point.spline_type = SplineType::QUINTIC;
  point.accelerations = accelerations;
  return point;
}

Status durationToWire(double duration_s, int32_t& wire_microseconds)
{
  const Status negative = checkNonNegative(duration_s, "trajectory point duration");
  if (!negative.ok())
  {
    return negative;
  }
  return scaleToWire(duration_s, wire_microseconds, "trajectory point duration");
}

Status encodeTrajectoryPoint(const TrajectoryPoint& point, TrajectoryPointFields& fields)
{
  TrajectoryPointFields built{};
  Status status = scaleVectorToWire(point.positions, &built[POINT_FIRST_POSITION_INDEX], "trajectory point position");
  if (!status.ok())
  {
    return status;
  }
  status = durationToWire(point.duration, built[POINT_DURATION_INDEX]);
  if (!status.ok())
  {
    return status;
  }
  built[POINT_TYPE_INDEX] = static_cast<int32_t>(point.type);

  switch (point.type)
  {
    case TrajectoryPointType::SPLINE: {
      if (point.velocity != 0.0 || point.acceleration != 0.0 || point.blend_radius != 0.0)
      {
        return Status::failure("spline point carries a movej/movel velocity, acceleration or blend radius");
      }
      if (point.spline_type != SplineType::CUBIC && point.spline_type != SplineType::QUINTIC)
      {
        return Status::failure("unknown spline type " + std::to_string(static_cast<int32_t>(point.spline_type)));
      }
      status = scaleVectorToWire(point.velocities, &built[POINT_FIRST_VELOCITY_INDEX], "trajectory point velocity");
      if (!status.ok())
      {
        return status;
      }
      if (point.spline_type == SplineType::QUINTIC)
      {
        status = scaleVectorToWire(point.accelerations, &built[POINT_FIRST_ACCELERATION_INDEX],
                                   "trajectory point acceleration");
        if (!status.ok())
        {
          return status;
        }
      }
      else if (!isZero(point.accelerations))
      {
        return Status::failure("cubic spline point carries accelerations; use a quintic spline");
      }
      built[POINT_BLEND_OR_SPLINE_TYPE_INDEX] = static_cast<int32_t>(point.spline_type);
      break;
    }
    case TrajectoryPointType::JOINT:
    case TrajectoryPointType::CARTESIAN: {
      if (!isZero(point.velocities) || !isZero(point.accelerations))
      {
        return Status::failure(std::string(toString(point.type)) +
                               " point carries per-joint velocities or accelerations; use a spline point");
      }
      for (const auto& [value, what] : { std::pair<double, const char*>{ point.velocity, "point velocity" },
                                         { point.acceleration, "point acceleration" },
                                         { point.blend_radius, "blend radius" } })
      {
        status = checkNonNegative(value, what);
        if (!status.ok())
        {
          return status;
        }
      }
      status = scaleToWire(point.velocity, built[POINT_MOVE_VELOCITY_INDEX], "point velocity");
      if (status.ok())
      {
        status = scaleToWire(point.acceleration, built[POINT_MOVE_ACCELERATION_INDEX], "point acceleration");
      }
      if (status.ok())
      {
        status = scaleToWire(point.blend_radius, built[POINT_BLEND_OR_SPLINE_TYPE_INDEX], "blend radius");
      }
      if (!status.ok())
      {
        return status;
      }
      break;
    }
    default:
      return Status::failure("unknown trajectory point type " + std::to_string(static_cast<int32_t>(point.type)));
  }
  fields = built;
  return Status::success();
}

Status decodeTrajectoryPoint(const TrajectoryPointFields& fields, TrajectoryPoint& point)
{
  TrajectoryPoint decoded;
  decoded.type = static_cast<TrajectoryPointType>(fields[POINT_TYPE_INDEX]);
  for (std::size_t i = 0; i < 6; ++i)
  {
    decoded.positions[i] = scaleFromWire(fields[i]);
  }
  decoded.duration = scaleFromWire(fields[POINT_DURATION_INDEX]);
  switch (decoded.type)
  {
    case TrajectoryPointType::SPLINE:
      decoded.spline_type = static_cast<SplineType>(fields[POINT_BLEND_OR_SPLINE_TYPE_INDEX]);
      if (decoded.spline_type != SplineType::CUBIC && decoded.spline_type != SplineType::QUINTIC)
      {
        return Status::failure("unknown spline type " + std::to_string(fields[POINT_BLEND_OR_SPLINE_TYPE_INDEX]));
      }
      if (decoded.spline_type == SplineType::CUBIC && !fieldsAreZero(fields, 12, 17))
      {
        return Status::failure("cubic spline point has data in the acceleration fields 12-17");
      }
      for (std::size_t i = 0; i < 6; ++i)
      {
        decoded.velocities[i] = scaleFromWire(fields[POINT_FIRST_VELOCITY_INDEX + i]);
        decoded.accelerations[i] = scaleFromWire(fields[POINT_FIRST_ACCELERATION_INDEX + i]);
      }
      break;
    case TrajectoryPointType::JOINT:
    case TrajectoryPointType::CARTESIAN:
      if (!fieldsAreZero(fields, 6, 11) || !fieldsAreZero(fields, 14, 17))
      {
        return Status::failure(std::string(toString(decoded.type)) + " point has data in fields 6-11 or 14-17");
      }
      decoded.velocity = scaleFromWire(fields[POINT_MOVE_VELOCITY_INDEX]);
      decoded.acceleration = scaleFromWire(fields[POINT_MOVE_ACCELERATION_INDEX]);
      decoded.blend_radius = scaleFromWire(fields[POINT_BLEND_OR_SPLINE_TYPE_INDEX]);
      break;
    default:
      return Status::failure("unknown trajectory point type " + std::to_string(fields[POINT_TYPE_INDEX]));
  }
  point = decoded;
  return Status::success();
}

TrajectoryPointBytes encodeTrajectoryPointFields(const TrajectoryPointFields& fields)
{
  return encodeFieldArray(fields);
}

TrajectoryPointFields decodeTrajectoryPointFields(const TrajectoryPointBytes& bytes)
{
  return decodeFieldArray(bytes);
}

}  // namespace core
}  // namespace ur_reverse_interface
