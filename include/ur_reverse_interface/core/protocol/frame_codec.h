/**
 * @file frame_codec.h
 * @brief Encoding and decoding of the reverse-socket frame and the trajectory point message. No I/O.
 *
 * All functions are pure and thread-safe. Successful calls do not allocate. Every field a message does not use is
 * written as 0. Values are scaled with round(value * MULT_JOINTSTATE), rounding half away from zero; NaN, infinity
 * and values whose scaled form does not fit int32 are refused with the reason, never wrapped or truncated.
 */
#pragma once

#include <array>
#include <chrono>
#include <cstdint>

#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// Six values of a motion target: joint values, a twist or a pose, depending on the control mode.
using Vector6d = std::array<double, 6>;

/// The eight decoded int32 fields of a reverse frame, in wire order.
using ReverseFrame = std::array<int32_t, REVERSE_FRAME_FIELDS>;
/// A reverse frame as it travels on the wire (big-endian int32s).
using ReverseFrameBytes = std::array<uint8_t, REVERSE_FRAME_BYTES>;
/// The 21 decoded int32 fields of a trajectory point, in wire order.
using TrajectoryPointFields = std::array<int32_t, TRAJECTORY_POINT_FIELDS>;
/// A trajectory point as it travels on the wire (big-endian int32s).
using TrajectoryPointBytes = std::array<uint8_t, TRAJECTORY_POINT_BYTES>;

/// Largest magnitude accepted by scaleToWire(): INT32_MAX / MULT_JOINTSTATE.
constexpr double MAX_WIRE_MAGNITUDE = 2147.483647;

/**
 * @brief Scales @p value to its wire integer round(value * MULT_JOINTSTATE).
 * @param what names the value in the failure reason, e.g. "joint 3".
 * @return failure, leaving @p wire_value unchanged, when the value is NaN or infinite, or its scaled form lies outside
 *         [-INT32_MAX, INT32_MAX].
 */
Status scaleToWire(double value, int32_t& wire_value, const char* what = "value");

/// Converts a wire integer back to its floating-point value (wire / MULT_JOINTSTATE).
double scaleFromWire(int32_t wire_value);

/**
 * @brief Builds the frame of a realtime motion command.
 * @param mode one of SERVOJ, SPEEDJ, SPEEDL, POSE.
 * @param target the six values in SI units (rad, rad/s, m, m/s).
 * @param read_timeout_ms the already resolved read timeout (see resolveReadTimeout()).
 * @return failure, leaving @p frame unchanged, for another mode or an unrepresentable value.
 */
Status buildMotionFrame(ControlMode mode, const Vector6d& target, int32_t read_timeout_ms, ReverseFrame& frame);

/**
 * @brief Builds a FORWARD frame: field 1 the action, field 2 the number of points that follow, fields 3-6 zero.
 * @return failure, leaving @p frame unchanged, for an unknown action or a negative point count.
 */
Status buildTrajectoryControlFrame(TrajectoryControlMessage action, int32_t point_number, int32_t read_timeout_ms,
                                   ReverseFrame& frame);

/**
 * @brief Builds a FREEDRIVE frame: field 1 the action, fields 2-6 zero.
 * @return failure, leaving @p frame unchanged, for an unknown action.
 */
Status buildFreedriveFrame(FreedriveControlMessage action, int32_t read_timeout_ms, ReverseFrame& frame);

/// Builds an IDLE frame (keepalive, no motion): fields 1-6 zero.
ReverseFrame buildIdleFrame(int32_t read_timeout_ms);

/// Builds a STOPPED frame: read timeout STOPPED_READ_TIMEOUT, fields 1-6 zero.
ReverseFrame buildStoppedFrame();

/**
 * @brief Checks a complete frame against the protocol before it is sent.
 *
 * The mode must be sendable; the read timeout must be what resolveReadTimeout() yields for itself at @p step_time;
 * FORWARD needs a known action and a point count >= 0 with fields 3-6 zero; FREEDRIVE a known action with fields 2-6
 * zero; IDLE and STOPPED fields 1-6 zero.
 * @return failure with the first violation found.
 */
Status validateReverseFrame(const ReverseFrame& frame, std::chrono::milliseconds step_time);

class FrameChooser;

/**
 * @brief A reverse frame known to pass validateReverseFrame() at its step time, so that ReverseInterface sends it
 *        without checking it again.
 *
 * Only check() makes one from any frame, and FrameChooser, which composes frames the builders above made (their values
 * scaled and checked once, when the command came) with read timeouts resolved for its step time; test_frame_chooser
 * holds every frame it chooses to validateReverseFrame(). Default-constructed it has no step time, and no interface
 * sends it.
 */
class CheckedFrame
{
public:
  CheckedFrame() = default;

  /// Checks @p frame at @p step_time (validateReverseFrame()); on success @p checked holds it.
  static Status check(const ReverseFrame& frame, std::chrono::milliseconds step_time, CheckedFrame& checked);

  const ReverseFrame& fields() const
  {
    return fields_;
  }
  operator const ReverseFrame&() const  // NOLINT(google-explicit-constructor): it is that frame, checked
  {
    return fields_;
  }
  int32_t operator[](std::size_t index) const
  {
    return fields_[index];
  }
  /// The robot control period it was checked for; 0 for a default-constructed one.
  std::chrono::milliseconds stepTime() const
  {
    return step_time_;
  }

private:
  friend class FrameChooser;
  CheckedFrame(const ReverseFrame& fields, std::chrono::milliseconds step_time) : fields_(fields), step_time_(step_time)
  {
  }

  ReverseFrame fields_{};
  std::chrono::milliseconds step_time_{ 0 };
};

/// Serializes int32 fields to big-endian bytes.
void encodeFields(const int32_t* fields, std::size_t field_count, uint8_t* bytes);
/// Deserializes big-endian bytes to int32 fields.
void decodeFields(const uint8_t* bytes, std::size_t field_count, int32_t* fields);

/// encodeFields() for a whole message: its N fields as 4 * N bytes.
template <std::size_t N>
std::array<uint8_t, 4 * N> encodeFieldArray(const std::array<int32_t, N>& fields)
{
  std::array<uint8_t, 4 * N> bytes;
  encodeFields(fields.data(), N, bytes.data());
  return bytes;
}

/// decodeFields() for a whole message: its N bytes as N / 4 fields.
template <std::size_t N>
std::array<int32_t, N / 4> decodeFieldArray(const std::array<uint8_t, N>& bytes)
{
  static_assert(N % 4 == 0, "a message is whole int32 fields");
  std::array<int32_t, N / 4> fields;
  decodeFields(bytes.data(), fields.size(), fields.data());
  return fields;
}

/// Serializes a reverse frame.
ReverseFrameBytes encodeReverseFrame(const ReverseFrame& frame);
/// Deserializes a reverse frame. Every byte pattern is a valid frame; interpreting it is the reader's job.
ReverseFrame decodeReverseFrame(const ReverseFrameBytes& bytes);

/**
 * @brief One point of a trajectory sent on the trajectory socket.
 *
 * Fill it with one of the factory functions. Members that the point's type does not use must stay zero:
 * encodeTrajectoryPoint() refuses a point that carries data it would not send.
 */
struct TrajectoryPoint
{
  TrajectoryPointType type = TrajectoryPointType::JOINT;
  /// Joint positions in rad (JOINT, SPLINE) or a pose [x y z rx ry rz] in m and rad (CARTESIAN).
  Vector6d positions{};
  /// Joint velocities in rad/s (SPLINE only).
  Vector6d velocities{};
  /// Joint accelerations in rad/s^2 (QUINTIC SPLINE only).
  Vector6d accelerations{};
  /// Spline type (SPLINE only).
  SplineType spline_type = SplineType::CUBIC;
  /// Tool or joint speed of movej/movel (JOINT, CARTESIAN), >= 0; 0 lets the duration decide.
  double velocity = 0.0;
  /// Tool or joint acceleration of movej/movel (JOINT, CARTESIAN), >= 0.
  double acceleration = 0.0;
  /// Blend radius in m (JOINT, CARTESIAN), >= 0.
  double blend_radius = 0.0;
  /// Duration of the segment ending at this point, in s, >= 0.
  double duration = 0.0;

  /// A movej point.
  static TrajectoryPoint joint(const Vector6d& positions, double duration, double blend_radius = 0.0,
                               double velocity = 0.0, double acceleration = 0.0);
  /// A movel point to a pose [x y z rx ry rz] in the base frame.
  static TrajectoryPoint cartesian(const Vector6d& pose, double duration, double blend_radius = 0.0,
                                   double velocity = 0.0, double acceleration = 0.0);
  /// A cubic spline point (positions and velocities).
  static TrajectoryPoint cubicSpline(const Vector6d& positions, const Vector6d& velocities, double duration);
  /// A quintic spline point (positions, velocities and accelerations).
  static TrajectoryPoint quinticSpline(const Vector6d& positions, const Vector6d& velocities,
                                       const Vector6d& accelerations, double duration);
};

/// Converts a duration in s to wire microseconds, refusing NaN, negative and > 2147.483647 s durations.
Status durationToWire(double duration_s, int32_t& wire_microseconds);

/**
 * @brief Builds the 21 fields of a trajectory point (layout in doc/protocol.md, section 5).
 * @return failure, leaving @p fields unchanged, for an unknown type, an unrepresentable value, a negative velocity,
 *         acceleration, blend radius or duration, or data in a member the point's type does not use.
 */
Status encodeTrajectoryPoint(const TrajectoryPoint& point, TrajectoryPointFields& fields);

/**
 * @brief Reads the 21 fields of a trajectory point back into a TrajectoryPoint (for tests and tools that play the
 * robot).
 * @return failure, leaving @p point unchanged, for an unknown point type or spline type.
 */
Status decodeTrajectoryPoint(const TrajectoryPointFields& fields, TrajectoryPoint& point);

/// Serializes trajectory point fields.
TrajectoryPointBytes encodeTrajectoryPointFields(const TrajectoryPointFields& fields);
/// Deserializes trajectory point fields.
TrajectoryPointFields decodeTrajectoryPointFields(const TrajectoryPointBytes& bytes);

}  // namespace core
}  // namespace ur_reverse_interface
