// Unit tests of the protocol constants and the frame codec: scaling, rounding, range checks, byte layout.

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <limits>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using testing_helpers::bigEndian;

template <std::size_t N>
std::vector<uint8_t> toVector(const std::array<uint8_t, N>& bytes)
{
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

ReverseFrame sentinelFrame()
{
  ReverseFrame frame;
  frame.fill(12345);
  return frame;
}

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double INF = std::numeric_limits<double>::infinity();

TEST(Protocol, ConstantsMatchTheContract)
{
  EXPECT_EQ(MULT_JOINTSTATE, 1000000);
  EXPECT_EQ(REVERSE_FRAME_BYTES, 32u);
  EXPECT_EQ(TRAJECTORY_POINT_BYTES, 84u);
  EXPECT_EQ(TRAJECTORY_RESULT_BYTES, 4u);
  EXPECT_EQ(DEFAULT_REVERSE_PORT, 50001);
  EXPECT_EQ(DEFAULT_SCRIPT_SENDER_PORT, 50002);
  EXPECT_EQ(DEFAULT_TRAJECTORY_PORT, 50003);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::STOPPED), -2);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::UNINITIALIZED), -1);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::IDLE), 0);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::SERVOJ), 1);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::SPEEDJ), 2);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::FORWARD), 3);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::SPEEDL), 4);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::POSE), 5);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::FREEDRIVE), 6);
  EXPECT_EQ(static_cast<int32_t>(ControlMode::TOOL_IN_CONTACT), 7);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryControlMessage::CANCEL), -1);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryControlMessage::NOOP), 0);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryControlMessage::START), 1);
  EXPECT_EQ(static_cast<int32_t>(FreedriveControlMessage::STOP), -1);
  EXPECT_EQ(static_cast<int32_t>(FreedriveControlMessage::NOOP), 0);
  EXPECT_EQ(static_cast<int32_t>(FreedriveControlMessage::START), 1);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryResult::SUCCESS), 0);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryResult::CANCELED), 1);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryResult::FAILURE), 2);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryPointType::JOINT), 0);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryPointType::CARTESIAN), 1);
  EXPECT_EQ(static_cast<int32_t>(TrajectoryPointType::SPLINE), 51);
  EXPECT_EQ(static_cast<int32_t>(SplineType::CUBIC), 1);
  EXPECT_EQ(static_cast<int32_t>(SplineType::QUINTIC), 2);
}

TEST(Protocol, ClassifiesEveryMode)
{
  struct Expected
  {
    ControlMode mode;
    bool realtime;
    bool non_realtime;
    bool status_only;
  };
  const Expected table[] = {
    { ControlMode::STOPPED, false, false, false },  { ControlMode::UNINITIALIZED, false, false, true },
    { ControlMode::IDLE, false, true, false },      { ControlMode::SERVOJ, true, false, false },
    { ControlMode::SPEEDJ, true, false, false },    { ControlMode::FORWARD, false, true, false },
    { ControlMode::SPEEDL, true, false, false },    { ControlMode::POSE, true, false, false },
    { ControlMode::FREEDRIVE, false, true, false }, { ControlMode::TOOL_IN_CONTACT, false, false, true },
  };
  for (const Expected& expected : table)
  {
    SCOPED_TRACE(toString(expected.mode));
    EXPECT_EQ(isRealtimeMode(expected.mode), expected.realtime);
    EXPECT_EQ(isNonRealtimeMode(expected.mode), expected.non_realtime);
    EXPECT_EQ(isStatusOnlyMode(expected.mode), expected.status_only);
  }
}

TEST(Protocol, ModesRoundTripThroughTheWireAndUnknownValuesAreRefused)
{
  for (int32_t value = -2; value <= 7; ++value)
  {
    ControlMode mode = ControlMode::UNINITIALIZED;
    ASSERT_TRUE(controlModeFromWire(value, mode)) << value;
    EXPECT_EQ(static_cast<int32_t>(mode), value);
    EXPECT_STRNE(toString(mode), "INVALID");
  }
  ControlMode untouched = ControlMode::SERVOJ;
  EXPECT_FALSE(controlModeFromWire(-3, untouched));
  EXPECT_FALSE(controlModeFromWire(8, untouched));
  EXPECT_EQ(untouched, ControlMode::SERVOJ);
  EXPECT_STREQ(toString(static_cast<ControlMode>(42)), "INVALID");

  TrajectoryResult result = TrajectoryResult::FAILURE;
  EXPECT_TRUE(trajectoryResultFromWire(1, result));
  EXPECT_EQ(result, TrajectoryResult::CANCELED);
  EXPECT_FALSE(trajectoryResultFromWire(3, result));
  EXPECT_FALSE(trajectoryResultFromWire(-1, result));
  EXPECT_EQ(result, TrajectoryResult::CANCELED);
}

TEST(Scaling, RoundsHalfAwayFromZero)
{
  struct Case
  {
    double value;
    int32_t wire;
  };
  const Case cases[] = { { 0.4e-6, 0 },      { -0.4e-6, 0 },          { -0.5e-6, -1 }, { 0.5e-6, 1 },
                         { 1.5e-6, 2 },      { -2.5e-6, -3 },         { 2.5e-6, 3 },   { 1.0, 1000000 },
                         { -1.0, -1000000 }, { 3.14159265, 3141593 }, { 0.0, 0 },      { -0.0, 0 } };
  for (const Case& c : cases)
  {
    int32_t wire = 999;
    ASSERT_TRUE(scaleToWire(c.value, wire).ok()) << c.value;
    EXPECT_EQ(wire, c.wire) << c.value;
  }
}

TEST(Scaling, AcceptsTheInt32LimitsAndRefusesBeyond)
{
  int32_t wire = 0;
  ASSERT_TRUE(scaleToWire(2147.483647, wire).ok());
  EXPECT_EQ(wire, std::numeric_limits<int32_t>::max());
  ASSERT_TRUE(scaleToWire(-2147.483647, wire).ok());
  EXPECT_EQ(wire, -std::numeric_limits<int32_t>::max());

  for (const double bad : { 2147.4837, -2147.4837, 2147.483648, -2147.483648, 1e12, -1e300 })
  {
    wire = 777;
    const Status status = scaleToWire(bad, wire, "joint 2");
    EXPECT_FALSE(status.ok()) << bad;
    EXPECT_EQ(wire, 777) << "a refused value must leave the output alone";
    EXPECT_NE(status.reason().find("joint 2"), std::string::npos) << status.reason();
    EXPECT_NE(status.reason().find("does not fit"), std::string::npos) << status.reason();
  }
}

TEST(Scaling, RefusesNaNAndInfinityWithTheReason)
{
  int32_t wire = 5;
  Status status = scaleToWire(NaN, wire, "x");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.reason(), "x is NaN");
  status = scaleToWire(INF, wire, "x");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.reason(), "x is +infinite");
  status = scaleToWire(-INF, wire, "x");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.reason(), "x is -infinite");
  EXPECT_EQ(wire, 5);
}

TEST(Scaling, FromWireIsTheInverse)
{
  EXPECT_DOUBLE_EQ(scaleFromWire(1500000), 1.5);
  EXPECT_DOUBLE_EQ(scaleFromWire(-3), -3e-6);
  EXPECT_DOUBLE_EQ(scaleFromWire(std::numeric_limits<int32_t>::max()), 2147.483647);
}

TEST(ReverseFrameCodec, EncodesBigEndianAndDecodesBack)
{
  const ReverseFrame frame{ 20, 1, -1, 500000, -2147483647, 2147483647, 0, 1 };
  const ReverseFrameBytes bytes = encodeReverseFrame(frame);
  EXPECT_EQ(toVector(bytes), bigEndian({ 20, 1, -1, 500000, -2147483647, 2147483647, 0, 1 }));
  const std::vector<uint8_t> by_hand = { 0x00, 0x00, 0x00, 0x14, 0x00, 0x00, 0x00, 0x01, 0xff, 0xff, 0xff,
                                         0xff, 0x00, 0x07, 0xa1, 0x20, 0x80, 0x00, 0x00, 0x01, 0x7f, 0xff,
                                         0xff, 0xff, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01 };
  EXPECT_EQ(toVector(bytes), by_hand);
  EXPECT_EQ(decodeReverseFrame(bytes), frame);

  const ReverseFrame extremes{ std::numeric_limits<int32_t>::min(), -2, 0, 7, 255, 256, -256, 65536 };
  EXPECT_EQ(decodeReverseFrame(encodeReverseFrame(extremes)), extremes);
}

TEST(ReverseFrameCodec, BuildsEveryMotionMode)
{
  const Vector6d target{ 1e-6, -1e-6, 0.5, -2147.483647, 2147.483647, -2.5e-6 };
  for (const ControlMode mode : { ControlMode::SERVOJ, ControlMode::SPEEDJ, ControlMode::SPEEDL, ControlMode::POSE })
  {
    SCOPED_TRACE(toString(mode));
    ReverseFrame frame = sentinelFrame();
    ASSERT_TRUE(buildMotionFrame(mode, target, 20, frame).ok());
    EXPECT_EQ(toVector(encodeReverseFrame(frame)),
              bigEndian({ 20, 1, -1, 500000, -2147483647, 2147483647, -3, static_cast<int32_t>(mode) }));
  }
}

TEST(ReverseFrameCodec, MotionFrameRefusesOtherModesAndBadValuesLeavingTheFrameAlone)
{
  const Vector6d target{};
  for (const ControlMode mode : { ControlMode::IDLE, ControlMode::FORWARD, ControlMode::FREEDRIVE, ControlMode::STOPPED,
                                  ControlMode::UNINITIALIZED, ControlMode::TOOL_IN_CONTACT })
  {
    ReverseFrame frame = sentinelFrame();
    EXPECT_FALSE(buildMotionFrame(mode, target, 20, frame).ok()) << toString(mode);
    EXPECT_EQ(frame, sentinelFrame());
  }
  for (const double bad : { NaN, INF, -INF, 2147.4837, -2147.4837 })
  {
    for (std::size_t index = 0; index < 6; ++index)
    {
      Vector6d values{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
      values[index] = bad;
      ReverseFrame frame = sentinelFrame();
      const Status status = buildMotionFrame(ControlMode::SERVOJ, values, 20, frame);
      EXPECT_FALSE(status.ok()) << bad << " at " << index;
      EXPECT_NE(status.reason().find("index " + std::to_string(index)), std::string::npos) << status.reason();
      EXPECT_EQ(frame, sentinelFrame());
    }
  }
}

TEST(ReverseFrameCodec, BuildsTrajectoryControlFrames)
{
  ReverseFrame frame = sentinelFrame();
  ASSERT_TRUE(buildTrajectoryControlFrame(TrajectoryControlMessage::START, 42, 200, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 200, 1, 42, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(buildTrajectoryControlFrame(TrajectoryControlMessage::NOOP, 0, 0, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 0, 0, 0, 0, 0, 0, 0, 3 }));
  ASSERT_TRUE(buildTrajectoryControlFrame(TrajectoryControlMessage::CANCEL, 0, 8, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 8, -1, 0, 0, 0, 0, 0, 3 }));

  frame = sentinelFrame();
  EXPECT_FALSE(buildTrajectoryControlFrame(TrajectoryControlMessage::START, -1, 200, frame).ok());
  EXPECT_FALSE(buildTrajectoryControlFrame(static_cast<TrajectoryControlMessage>(2), 1, 200, frame).ok());
  EXPECT_EQ(frame, sentinelFrame());
}

TEST(ReverseFrameCodec, BuildsFreedriveFrames)
{
  ReverseFrame frame = sentinelFrame();
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::START, 200, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 200, 1, 0, 0, 0, 0, 0, 6 }));
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::NOOP, 200, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 200, 0, 0, 0, 0, 0, 0, 6 }));
  ASSERT_TRUE(buildFreedriveFrame(FreedriveControlMessage::STOP, 200, frame).ok());
  EXPECT_EQ(toVector(encodeReverseFrame(frame)), bigEndian({ 200, -1, 0, 0, 0, 0, 0, 6 }));

  frame = sentinelFrame();
  EXPECT_FALSE(buildFreedriveFrame(static_cast<FreedriveControlMessage>(-2), 200, frame).ok());
  EXPECT_EQ(frame, sentinelFrame());
}

TEST(ReverseFrameCodec, BuildsIdleAndStoppedFrames)
{
  EXPECT_EQ(toVector(encodeReverseFrame(buildIdleFrame(0))), bigEndian({ 0, 0, 0, 0, 0, 0, 0, 0 }));
  EXPECT_EQ(toVector(encodeReverseFrame(buildIdleFrame(200))), bigEndian({ 200, 0, 0, 0, 0, 0, 0, 0 }));
  EXPECT_EQ(toVector(encodeReverseFrame(buildStoppedFrame())), bigEndian({ 100, 0, 0, 0, 0, 0, 0, -2 }));
}

TEST(ReverseFrameCodec, ValidatesCompleteFrames)
{
  const std::chrono::milliseconds step(2);
  EXPECT_TRUE(validateReverseFrame({ 20, 1, 2, 3, 4, 5, 6, 1 }, step).ok());
  EXPECT_TRUE(validateReverseFrame({ 0, 0, 0, 0, 0, 0, 0, 0 }, step).ok());
  EXPECT_TRUE(validateReverseFrame({ 200, 1, 5, 0, 0, 0, 0, 3 }, step).ok());
  EXPECT_TRUE(validateReverseFrame({ 200, -1, 0, 0, 0, 0, 0, 6 }, step).ok());
  EXPECT_TRUE(validateReverseFrame({ 100, 0, 0, 0, 0, 0, 0, -2 }, step).ok());

  struct Bad
  {
    ReverseFrame frame;
    const char* reason_part;
  };
  const Bad bad_frames[] = {
    { { 20, 0, 0, 0, 0, 0, 0, 9 }, "unknown control mode" },
    { { 20, 0, 0, 0, 0, 0, 0, -1 }, "status only" },
    { { 20, 0, 0, 0, 0, 0, 0, 7 }, "status only" },
    { { 1, 0, 0, 0, 0, 0, 0, 1 }, "not allowed" },    // below the step time in a realtime mode
    { { 500, 0, 0, 0, 0, 0, 0, 2 }, "not allowed" },  // above 200 ms in a realtime mode
    { { -5, 0, 0, 0, 0, 0, 0, 0 }, "negative" },
    { { 20, 0, 0, 0, 0, 0, 0, -2 }, "not allowed" },  // STOPPED must carry 100 ms
    { { 20, 1, 0, 0, 0, 0, 0, 0 }, "fields 1-6" },    // IDLE with data
    { { 200, 2, 1, 0, 0, 0, 0, 3 }, "trajectory action" },
    { { 200, 1, -1, 0, 0, 0, 0, 3 }, "negative" },
    { { 200, 1, 1, 0, 0, 1, 0, 3 }, "fields 3-6" },
    { { 200, 3, 0, 0, 0, 0, 0, 6 }, "freedrive action" },
    { { 200, 1, 1, 0, 0, 0, 0, 6 }, "fields 2-6" },
  };
  for (const Bad& bad : bad_frames)
  {
    const Status status = validateReverseFrame(bad.frame, step);
    EXPECT_FALSE(status.ok()) << bad.reason_part;
    EXPECT_NE(status.reason().find(bad.reason_part), std::string::npos) << status.reason();
  }
}

TEST(TrajectoryPointCodec, EncodesAJointPoint)
{
  const TrajectoryPoint point = TrajectoryPoint::joint({ 0.1, -0.2, 0.3, -0.4, 0.5, -0.6 }, 2.5, 0.05, 1.05, 1.4);
  TrajectoryPointFields fields;
  ASSERT_TRUE(encodeTrajectoryPoint(point, fields).ok());
  EXPECT_EQ(toVector(encodeTrajectoryPointFields(fields)),
            bigEndian({ 100000,  -200000, 300000, -400000, 500000, -600000,  // positions
                        0,       0,       0,      0,       0,      0,        // no velocities
                        1050000, 1400000, 0,      0,       0,      0,        // velocity, acceleration
                        2500000,                                             // duration in us
                        50000,                                               // blend radius
                        0 }));                                               // joint point
}

TEST(TrajectoryPointCodec, EncodesACartesianPoint)
{
  const TrajectoryPoint point = TrajectoryPoint::cartesian({ 0.4, -0.1, 0.3, 3.1415926, 0.0, -1e-6 }, 1.0, 0.0, 0.25);
  TrajectoryPointFields fields;
  ASSERT_TRUE(encodeTrajectoryPoint(point, fields).ok());
  EXPECT_EQ(
      toVector(encodeTrajectoryPointFields(fields)),
      bigEndian({ 400000, -100000, 300000, 3141593, 0, -1, 0, 0, 0, 0, 0, 0, 250000, 0, 0, 0, 0, 0, 1000000, 0, 1 }));
}

TEST(TrajectoryPointCodec, EncodesACubicSplinePoint)
{
  const TrajectoryPoint point =
      TrajectoryPoint::cubicSpline({ 1.0, 2.0, 3.0, 4.0, 5.0, 6.0 }, { -0.1, -0.2, -0.3, -0.4, -0.5, -0.6 }, 0.008);
  TrajectoryPointFields fields;
  ASSERT_TRUE(encodeTrajectoryPoint(point, fields).ok());
  EXPECT_EQ(
      toVector(encodeTrajectoryPointFields(fields)),
      bigEndian({ 1000000, 2000000, 3000000, 4000000, 5000000, 6000000, -100000, -200000, -300000, -400000, -500000,
                  -600000, 0,       0,       0,       0,       0,       0,       8000,    1,       51 }));
}

TEST(TrajectoryPointCodec, EncodesAQuinticSplinePoint)
{
  const TrajectoryPoint point =
      TrajectoryPoint::quinticSpline({ 1.0, 2.0, 3.0, 4.0, 5.0, 6.0 }, { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 },
                                     { -1.5e-6, 2.5e-6, 0.0, 9.0, -9.0, 0.4e-6 }, 0.5);
  TrajectoryPointFields fields;
  ASSERT_TRUE(encodeTrajectoryPoint(point, fields).ok());
  EXPECT_EQ(toVector(encodeTrajectoryPointFields(fields)),
            bigEndian({ 1000000, 2000000, 3000000, 4000000, 5000000, 6000000,  100000, 200000, 300000, 400000, 500000,
                        600000,  -2,      3,       0,       9000000, -9000000, 0,      500000, 2,      51 }));
}

TEST(TrajectoryPointCodec, DurationLimits)
{
  int32_t wire = 0;
  ASSERT_TRUE(durationToWire(2147.483647, wire).ok());
  EXPECT_EQ(wire, std::numeric_limits<int32_t>::max());
  ASSERT_TRUE(durationToWire(0.0, wire).ok());
  EXPECT_EQ(wire, 0);
  for (const double bad : { 2147.4837, -0.001, NaN, INF })
  {
    wire = 3;
    EXPECT_FALSE(durationToWire(bad, wire).ok()) << bad;
    EXPECT_EQ(wire, 3);
  }
  TrajectoryPointFields fields{};
  EXPECT_FALSE(encodeTrajectoryPoint(TrajectoryPoint::joint({}, 3000.0), fields).ok());
  EXPECT_EQ(fields, TrajectoryPointFields{});
}

TEST(TrajectoryPointCodec, RefusesPointsCarryingDataTheyWouldNotSend)
{
  TrajectoryPointFields fields{};
  TrajectoryPoint cubic_with_accelerations = TrajectoryPoint::cubicSpline({}, {}, 1.0);
  cubic_with_accelerations.accelerations[2] = 0.1;
  EXPECT_FALSE(encodeTrajectoryPoint(cubic_with_accelerations, fields).ok());

  TrajectoryPoint joint_with_velocities = TrajectoryPoint::joint({}, 1.0);
  joint_with_velocities.velocities[0] = 0.1;
  EXPECT_FALSE(encodeTrajectoryPoint(joint_with_velocities, fields).ok());

  TrajectoryPoint spline_with_blend = TrajectoryPoint::quinticSpline({}, {}, {}, 1.0);
  spline_with_blend.blend_radius = 0.01;
  EXPECT_FALSE(encodeTrajectoryPoint(spline_with_blend, fields).ok());

  EXPECT_FALSE(encodeTrajectoryPoint(TrajectoryPoint::joint({}, 1.0, -0.01), fields).ok());
  EXPECT_FALSE(encodeTrajectoryPoint(TrajectoryPoint::cartesian({}, 1.0, 0.0, -1.0), fields).ok());
  EXPECT_FALSE(encodeTrajectoryPoint(TrajectoryPoint::cartesian({}, 1.0, 0.0, 0.0, NaN), fields).ok());

  TrajectoryPoint unknown_type = TrajectoryPoint::joint({}, 1.0);
  unknown_type.type = static_cast<TrajectoryPointType>(7);
  EXPECT_FALSE(encodeTrajectoryPoint(unknown_type, fields).ok());

  TrajectoryPoint unknown_spline = TrajectoryPoint::cubicSpline({}, {}, 1.0);
  unknown_spline.spline_type = static_cast<SplineType>(3);
  EXPECT_FALSE(encodeTrajectoryPoint(unknown_spline, fields).ok());

  TrajectoryPoint nan_position = TrajectoryPoint::joint({ 0, 0, 0, NaN, 0, 0 }, 1.0);
  const Status status = encodeTrajectoryPoint(nan_position, fields);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("index 3"), std::string::npos) << status.reason();
  EXPECT_EQ(fields, TrajectoryPointFields{});
}

TEST(TrajectoryPointCodec, DecodesWhatItEncodes)
{
  const TrajectoryPoint points[] = {
    TrajectoryPoint::joint({ 0.1, -0.2, 0.3, -0.4, 0.5, -0.6 }, 2.5, 0.05, 1.05, 1.4),
    TrajectoryPoint::cartesian({ 0.4, -0.1, 0.3, 3.141593, 0.0, 0.0 }, 1.0, 0.01, 0.25, 1.2),
    TrajectoryPoint::cubicSpline({ 1, 2, 3, 4, 5, 6 }, { -1, -2, -3, -4, -5, -6 }, 0.002),
    TrajectoryPoint::quinticSpline({ 1, 2, 3, 4, 5, 6 }, { 1, 1, 1, 1, 1, 1 }, { 2, 2, 2, 2, 2, -2 }, 0.004),
  };
  for (const TrajectoryPoint& point : points)
  {
    TrajectoryPointFields fields;
    ASSERT_TRUE(encodeTrajectoryPoint(point, fields).ok());
    const TrajectoryPointFields round_trip = decodeTrajectoryPointFields(encodeTrajectoryPointFields(fields));
    ASSERT_EQ(round_trip, fields);
    TrajectoryPoint decoded;
    ASSERT_TRUE(decodeTrajectoryPoint(round_trip, decoded).ok());
    EXPECT_EQ(decoded.type, point.type);
    EXPECT_EQ(decoded.positions, point.positions);
    EXPECT_EQ(decoded.velocities, point.velocities);
    EXPECT_EQ(decoded.accelerations, point.accelerations);
    EXPECT_DOUBLE_EQ(decoded.duration, point.duration);
    EXPECT_DOUBLE_EQ(decoded.blend_radius, point.blend_radius);
    EXPECT_DOUBLE_EQ(decoded.velocity, point.velocity);
    EXPECT_DOUBLE_EQ(decoded.acceleration, point.acceleration);
    if (point.type == TrajectoryPointType::SPLINE)
    {
      EXPECT_EQ(decoded.spline_type, point.spline_type);
    }
  }
}

TEST(TrajectoryPointCodec, DecodeRefusesMalformedPoints)
{
  TrajectoryPoint untouched = TrajectoryPoint::joint({ 9, 9, 9, 9, 9, 9 }, 9.0);
  TrajectoryPointFields fields{};
  fields[20] = 2;  // unknown point type
  EXPECT_FALSE(decodeTrajectoryPoint(fields, untouched).ok());
  fields[20] = 51;
  fields[19] = 0;  // unknown spline type
  EXPECT_FALSE(decodeTrajectoryPoint(fields, untouched).ok());
  fields[19] = 1;
  fields[12] = 5;  // a cubic spline with accelerations
  EXPECT_FALSE(decodeTrajectoryPoint(fields, untouched).ok());
  fields = TrajectoryPointFields{};
  fields[7] = 5;  // a joint point with velocities
  EXPECT_FALSE(decodeTrajectoryPoint(fields, untouched).ok());
  EXPECT_EQ(untouched.positions[0], 9.0);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
