/**
 * @file protocol.h
 * @brief Constants and enumerations of the reverse-interface wire protocol (doc/protocol.md).
 *
 * Every value here is part of the contract with the robot program in `urscript/`. The script sender
 * fills the robot program's constants from these, so there is exactly one copy of each number.
 */
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>

namespace ur_reverse_interface
{
namespace core
{
/// Scale between a floating-point value and its int32 wire representation: wire = round(value * MULT_JOINTSTATE).
constexpr int32_t MULT_JOINTSTATE = 1000000;

/// Number of int32 fields in one reverse-socket frame (read timeout, six values, control mode).
constexpr std::size_t REVERSE_FRAME_FIELDS = 8;
/// Size of one reverse-socket frame on the wire.
constexpr std::size_t REVERSE_FRAME_BYTES = REVERSE_FRAME_FIELDS * sizeof(int32_t);
/// Number of int32 fields in one trajectory point message.
constexpr std::size_t TRAJECTORY_POINT_FIELDS = 21;
/// Size of one trajectory point message on the wire.
constexpr std::size_t TRAJECTORY_POINT_BYTES = TRAJECTORY_POINT_FIELDS * sizeof(int32_t);
/// Size of one trajectory result message (robot to PC) on the wire.
constexpr std::size_t TRAJECTORY_RESULT_BYTES = sizeof(int32_t);
/// The robot program's report on the reverse socket (robot -> PC; an extension: the reference PC side acts on nothing
/// it receives there, though it logs each message): after each frame it read, one int32, the count of frames it has
/// read on this connection modulo FRAMES_READ_MODULUS.
constexpr std::size_t FRAMES_READ_REPORT_BYTES = sizeof(int32_t);
constexpr int32_t FRAMES_READ_MODULUS = 1 << 30;
/// Number of int32 fields in one script command (field 0 the command, the rest its arguments or 0).
constexpr std::size_t SCRIPT_COMMAND_FIELDS = 28;
/// Size of one script command on the wire.
constexpr std::size_t SCRIPT_COMMAND_BYTES = SCRIPT_COMMAND_FIELDS * sizeof(int32_t);
/// Size of one tool contact result (robot to PC, on the script command socket).
constexpr std::size_t TOOL_CONTACT_RESULT_BYTES = sizeof(int32_t);

/// Index of the read-timeout field in a reverse frame.
constexpr std::size_t FRAME_READ_TIMEOUT_INDEX = 0;
/// Index of the first of the six value fields in a reverse frame.
constexpr std::size_t FRAME_FIRST_VALUE_INDEX = 1;
/// Index of the control-mode field in a reverse frame.
constexpr std::size_t FRAME_CONTROL_MODE_INDEX = 7;
/// Index of the action field of a FORWARD or FREEDRIVE frame (TrajectoryControlMessage, FreedriveControlMessage).
constexpr std::size_t FRAME_ACTION_INDEX = 1;
/// Index of the point count of a FORWARD START frame.
constexpr std::size_t FRAME_POINT_COUNT_INDEX = 2;

/// Fields of a trajectory point message: six positions (or a pose) first.
constexpr std::size_t POINT_FIRST_POSITION_INDEX = 0;
/// Spline points: six velocities, then six accelerations (quintic).
constexpr std::size_t POINT_FIRST_VELOCITY_INDEX = 6;
constexpr std::size_t POINT_FIRST_ACCELERATION_INDEX = 12;
/// JOINT and CARTESIAN points: the movej/movel velocity and acceleration.
constexpr std::size_t POINT_MOVE_VELOCITY_INDEX = 12;
constexpr std::size_t POINT_MOVE_ACCELERATION_INDEX = 13;
/// Segment duration (all point types).
constexpr std::size_t POINT_DURATION_INDEX = 18;
/// Blend radius (JOINT, CARTESIAN) or spline type (SPLINE).
constexpr std::size_t POINT_BLEND_OR_SPLINE_TYPE_INDEX = 19;
/// Point type (TrajectoryPointType).
constexpr std::size_t POINT_TYPE_INDEX = 20;

/// Default TCP ports of the three servers.
constexpr uint16_t DEFAULT_REVERSE_PORT = 50001;
constexpr uint16_t DEFAULT_SCRIPT_SENDER_PORT = 50002;
constexpr uint16_t DEFAULT_TRAJECTORY_PORT = 50003;
constexpr uint16_t DEFAULT_SCRIPT_COMMAND_PORT = 50004;

/// Robot control periods: e-Series runs at 500 Hz, CB3 at 125 Hz.
constexpr std::chrono::milliseconds E_SERIES_STEP_TIME{ 2 };
constexpr std::chrono::milliseconds CB3_STEP_TIME{ 8 };

/// Read timeout that makes the robot's next read block (non-realtime modes only).
constexpr std::chrono::milliseconds BLOCKING_READ{ 0 };
/// Upper bound of the read timeout in realtime modes.
constexpr std::chrono::milliseconds MAX_REALTIME_READ_TIMEOUT{ 200 };
/// Read timeout always sent with STOPPED.
constexpr std::chrono::milliseconds STOPPED_READ_TIMEOUT{ 100 };
/// Default read timeout for realtime writes (SERVOJ, SPEEDJ, SPEEDL, POSE).
constexpr std::chrono::milliseconds DEFAULT_REALTIME_READ_TIMEOUT{ 20 };
/// Default read timeout for trajectory-control and freedrive messages.
constexpr std::chrono::milliseconds DEFAULT_NON_REALTIME_READ_TIMEOUT{ 200 };

/// Control mode, field 7 of a reverse frame.
enum class ControlMode : int32_t
{
  STOPPED = -2,         ///< Tells the robot program to leave its control loop and exit.
  UNINITIALIZED = -1,   ///< Status only, never sent.
  IDLE = 0,             ///< No motion; keepalive.
  SERVOJ = 1,           ///< Joint positions in rad, streamed.
  SPEEDJ = 2,           ///< Joint velocities in rad/s, streamed.
  FORWARD = 3,          ///< Trajectory instruction; points follow on the trajectory socket.
  SPEEDL = 4,           ///< Cartesian twist [vx vy vz wx wy wz] in m/s and rad/s, base frame, streamed.
  POSE = 5,             ///< Cartesian pose [x y z rx ry rz] in m and rad (rotation vector), base frame, streamed.
  FREEDRIVE = 6,        ///< Freedrive instruction.
  TOOL_IN_CONTACT = 7,  ///< Status only, never sent.
};

/// Field 1 of a FORWARD frame.
enum class TrajectoryControlMessage : int32_t
{
  CANCEL = -1,  ///< Cancel the running trajectory.
  NOOP = 0,     ///< Keepalive while a trajectory runs.
  START = 1,    ///< Receive and execute a trajectory of the announced number of points.
};

/// Field 1 of a FREEDRIVE frame.
enum class FreedriveControlMessage : int32_t
{
  STOP = -1,  ///< Leave freedrive mode.
  NOOP = 0,   ///< Keepalive while freedrive is active.
  START = 1,  ///< Enter freedrive mode.
};

/// Result of a trajectory, sent by the robot on the trajectory socket.
enum class TrajectoryResult : int32_t
{
  SUCCESS = 0,
  CANCELED = 1,
  FAILURE = 2,
};

/// Field 0 of a script command: what the robot program's script command thread runs (doc/protocol.md, section 7).
enum class ScriptCommand : int32_t
{
  ZERO_FTSENSOR = 0,              ///< zero_ftsensor()
  SET_PAYLOAD = 1,                ///< set_payload(mass, cog)
  SET_TOOL_VOLTAGE = 2,           ///< set_tool_voltage(volts)
  START_FORCE_MODE = 3,           ///< force_mode_set_damping, force_mode_set_gain_scaling, force_mode(...)
  END_FORCE_MODE = 4,             ///< end_force_mode()
  START_TOOL_CONTACT = 5,         ///< watch for tool contact in the direction of TCP motion
  END_TOOL_CONTACT = 6,           ///< stop watching; CANCELED if no contact happened
  SET_FRICTION_COMPENSATION = 7,  ///< torque mode's friction compensation on or off
  FT_RTDE_INPUT_ENABLE = 8,       ///< ft_rtde_input_enable(...)
  SET_GRAVITY = 9,                ///< set_gravity(g)
  SET_TCP_OFFSET = 10,            ///< set_tcp(pose)
  SET_FRICTION_SCALES = 11,       ///< torque mode's friction model
  SET_TARGET_PAYLOAD = 12,        ///< set_target_payload(mass, cog, inertia, transition time)
};

/// Result of a tool contact detection, sent by the robot on the script command socket.
enum class ToolContactResult : int32_t
{
  SUCCESS = 0,   ///< Contact: the robot stopped the motion, backed off to the contact point, mode TOOL_IN_CONTACT.
  CANCELED = 1,  ///< END_TOOL_CONTACT came before any contact.
};

/// Field 19 of START_FORCE_MODE (scaled like a value): how the task frame is read (force_mode's type).
enum class ForceModeType : int32_t
{
  /// The force frame is transformed so that its y axis points from the TCP towards the task frame's origin.
  POINT = 1,
  /// The force frame is the task frame.
  FRAME = 2,
  /// The force frame is transformed so that its x axis is the TCP's velocity projected onto the task frame's x-y
  /// plane.
  MOTION = 3,
};

/// Field 20 of a trajectory point message.
enum class TrajectoryPointType : int32_t
{
  JOINT = 0,      ///< movej to joint positions.
  CARTESIAN = 1,  ///< movel to a pose [x y z rx ry rz].
  SPLINE = 51,    ///< Spline segment in joint space.
};

/// Field 19 of a spline trajectory point.
enum class SplineType : int32_t
{
  CUBIC = 1,    ///< Positions and velocities.
  QUINTIC = 2,  ///< Positions, velocities and accelerations.
};

/// True for the streamed modes whose read timeout is clamped to [step time, 200 ms]: SERVOJ, SPEEDJ, SPEEDL, POSE.
constexpr bool isRealtimeMode(ControlMode mode)
{
  return mode == ControlMode::SERVOJ || mode == ControlMode::SPEEDJ || mode == ControlMode::SPEEDL ||
         mode == ControlMode::POSE;
}

/// True for the streamed velocity modes, SPEEDJ and SPEEDL: the deadman stops them with zero velocity (the position
/// modes hold the last target).
constexpr bool isVelocityMode(ControlMode mode)
{
  return mode == ControlMode::SPEEDJ || mode == ControlMode::SPEEDL;
}

/// True for the modes whose read timeout may be 0 (blocking): IDLE, FORWARD, FREEDRIVE.
constexpr bool isNonRealtimeMode(ControlMode mode)
{
  return mode == ControlMode::IDLE || mode == ControlMode::FORWARD || mode == ControlMode::FREEDRIVE;
}

/// True for the modes that only describe a state and are never sent: UNINITIALIZED, TOOL_IN_CONTACT.
constexpr bool isStatusOnlyMode(ControlMode mode)
{
  return mode == ControlMode::UNINITIALIZED || mode == ControlMode::TOOL_IN_CONTACT;
}

/// Protocol name of a control mode ("SERVOJ", ...), or "INVALID" for a value outside the enumeration.
const char* toString(ControlMode mode);
/// Protocol name of a trajectory action ("START", "CANCEL", "NOOP"), or "INVALID".
const char* toString(TrajectoryControlMessage action);
/// Protocol name of a freedrive action ("START", "STOP", "NOOP"), or "INVALID".
const char* toString(FreedriveControlMessage action);
/// Protocol name of a trajectory result ("SUCCESS", "CANCELED", "FAILURE"), or "INVALID".
const char* toString(TrajectoryResult result);
/// Protocol name of a trajectory point type ("JOINT", "CARTESIAN", "SPLINE"), or "INVALID".
const char* toString(TrajectoryPointType type);
/// Protocol name of a script command ("SET_PAYLOAD", ...), or "INVALID".
const char* toString(ScriptCommand command);
/// Protocol name of a tool contact result ("SUCCESS", "CANCELED"), or "INVALID".
const char* toString(ToolContactResult result);

/// Converts a wire value to a control mode. Returns false, leaving @p mode unchanged, for an unknown value.
bool controlModeFromWire(int32_t value, ControlMode& mode);
/// Converts a wire value to a trajectory result. Returns false, leaving @p result unchanged, for an unknown value.
bool trajectoryResultFromWire(int32_t value, TrajectoryResult& result);
/// Converts a wire value to a tool contact result. Returns false, leaving @p result unchanged, for an unknown value.
bool toolContactResultFromWire(int32_t value, ToolContactResult& result);

}  // namespace core
}  // namespace ur_reverse_interface
