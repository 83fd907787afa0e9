/**
 * @file script_command_codec.h
 * @brief Encoding of the script command socket's commands (28 x int32, doc/protocol.md section 7) and which robots run
 * them. No I/O.
 *
 * Every function is pure and thread-safe. Values are scaled like the reverse frame's, round(value * MULT_JOINTSTATE),
 * unless a field says otherwise; fields a command does not use are 0. Invalid input (NaN, infinity, a value out of its
 * range or out of int32 once scaled) is refused with the reason and leaves the output unchanged.
 */
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/software_version.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// The 28 decoded int32 fields of a script command, in wire order.
using ScriptCommandFields = std::array<int32_t, SCRIPT_COMMAND_FIELDS>;
/// A script command as it travels on the wire (big-endian int32s).
using ScriptCommandBytes = std::array<uint8_t, SCRIPT_COMMAND_BYTES>;
/// A point or a vector in 3D: a center of gravity (m), a gravity vector (m/s^2), an offset (m).
using Vector3d = std::array<double, 3>;

/// The tool output voltages a UR tool flange supplies (set_tool_voltage).
constexpr int32_t TOOL_VOLTAGES[] = { 0, 12, 24 };

/// The arguments of START_FORCE_MODE (URScript force_mode and its setters).
struct ForceModeParameters
{
  /// The force frame, a pose [x y z rx ry rz] in the robot's base frame (m, rotation vector in rad).
  Vector6d task_frame{};
  /// 1: compliant along / about that axis of the task frame; 0: not. Nothing else is accepted.
  std::array<int32_t, 6> selection{};
  /// The wrench the robot applies to the environment along / about the compliant axes, N and N*m.
  Vector6d wrench{};
  ForceModeType type = ForceModeType::FRAME;
  /// Compliant axes: the highest TCP speed along / about the axis (m/s, rad/s); the others: the largest deviation
  /// from the programmed position (m, rad). Each >= 0.
  Vector6d limits{};
  /// force_mode_set_damping, in [0, 1]: 0 no damping, 1 full damping.
  double damping = 0.025;
  /// force_mode_set_gain_scaling, in [0, 2]; e-Series only. Unset: 1 (no scaling), which CB3 also runs with.
  std::optional<double> gain_scaling;
};

/// Largest magnitude of a payload inertia component set_target_payload takes, kg*m^2 (the URScript manual).
constexpr double MAX_PAYLOAD_INERTIA = 133.0;

/// The arguments of SET_TARGET_PAYLOAD (set_target_payload).
struct TargetPayload
{
  /// kg, >= 0.
  double mass = 0.0;
  /// Center of gravity in the tool flange frame, m.
  Vector3d center_of_gravity{};
  /// Inertia matrix [Ixx Iyy Izz Ixy Ixz Iyz] about the center of gravity, kg*m^2; all 0: a point mass. Ixx, Iyy and
  /// Izz in [0, MAX_PAYLOAD_INERTIA], the others within +/- MAX_PAYLOAD_INERTIA (beyond, set_target_payload throws).
  Vector6d inertia{};
  /// The time over which the controller changes to the new payload, s, >= 0.
  double transition_time = 0.0;
};

/// The arguments of FT_RTDE_INPUT_ENABLE (ft_rtde_input_enable): an external force/torque sensor fed over RTDE.
struct FtRtdeInput
{
  bool enabled = false;
  /// The sensor's mass, kg, >= 0.
  double sensor_mass = 0.0;
  /// Where the sensor measures, in the tool flange frame, m.
  Vector3d sensor_measuring_offset{};
  /// The sensor's center of gravity in the tool flange frame, m.
  Vector3d sensor_center_of_gravity{};
};

/// ZERO_FTSENSOR, END_FORCE_MODE, START_TOOL_CONTACT, END_TOOL_CONTACT: the command alone.
/// @return failure for another command (one with arguments).
Status encodeCommandWithoutArguments(ScriptCommand command, ScriptCommandFields& fields);

/// SET_PAYLOAD: 1 mass (kg, >= 0), 2-4 center of gravity (m).
Status encodeSetPayload(double mass, const Vector3d& center_of_gravity, ScriptCommandFields& fields);

/// SET_TOOL_VOLTAGE: 1 volts (0, 12 or 24), scaled.
Status encodeSetToolVoltage(int32_t volts, ScriptCommandFields& fields);

/// START_FORCE_MODE: 1-6 task frame, 7-12 selection (scaled), 13-18 wrench, 19 type (scaled), 20-25 limits,
/// 26 damping, 27 gain scaling.
Status encodeStartForceMode(const ForceModeParameters& parameters, ScriptCommandFields& fields);

/// SET_FRICTION_COMPENSATION: 1 enabled, 0 or 1, not scaled.
Status encodeSetFrictionCompensation(bool enabled, ScriptCommandFields& fields);

/// FT_RTDE_INPUT_ENABLE: 1 enabled (0/1, not scaled), 2 sensor mass, 3-5 measuring offset, 6-8 center of gravity.
Status encodeFtRtdeInputEnable(const FtRtdeInput& input, ScriptCommandFields& fields);

/// SET_GRAVITY: 1-3 the gravity vector in the robot's base frame, m/s^2 (down is [0, 0, 9.82]).
Status encodeSetGravity(const Vector3d& gravity, ScriptCommandFields& fields);

/// SET_TCP_OFFSET: 1-6 the TCP as a pose [x y z rx ry rz] in the tool flange frame.
Status encodeSetTcpOffset(const Vector6d& tcp_offset, ScriptCommandFields& fields);

/// SET_FRICTION_SCALES: 1-6 viscous, 7-12 Coulomb scale factors per joint, each in [0, 1].
Status encodeSetFrictionScales(const Vector6d& viscous, const Vector6d& coulomb, ScriptCommandFields& fields);

/// SET_TARGET_PAYLOAD: 1 mass, 2-4 center of gravity, 5-10 inertia, 11 transition time in microseconds.
Status encodeSetTargetPayload(const TargetPayload& payload, ScriptCommandFields& fields);

/**
 * @brief Whether a robot running @p version runs @p command (and, for START_FORCE_MODE with @p uses_gain_scaling, its
 *        gain scaling).
 *
 * Needs a version: FT_RTDE_INPUT_ENABLE (3.14.1 / 5.9.1), SET_TARGET_PAYLOAD (5.10, e-Series), gain scaling
 * (e-Series), SET_FRICTION_COMPENSATION (5.23, torque control) and SET_FRICTION_SCALES (5.25.1, direct_torque's
 * viscous_scale and coulomb_scale). The other commands run on every robot the program runs on.
 * @param version empty (not configured): the commands that need a version are refused, saying so.
 */
Status checkScriptCommandSupported(ScriptCommand command, const std::optional<SoftwareVersion>& version,
                                   bool uses_gain_scaling = false);

/// Serializes a script command.
ScriptCommandBytes encodeScriptCommandFields(const ScriptCommandFields& fields);

}  // namespace core
}  // namespace ur_reverse_interface
