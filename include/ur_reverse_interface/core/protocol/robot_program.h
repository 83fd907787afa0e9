/**
 * @file robot_program.h
 * @brief The robot program (urscript/external_control.urscript): loading it and filling its placeholders.
 *
 * The program contains placeholders of the form {{NAME}}. Protocol constants (control modes, MULT_JOINTSTATE, frame
 * lengths, trajectory actions, result codes, point types) are filled from the C++ definitions in protocol.h, so the
 * robot and the PC can never disagree on a number; the connection settings are filled from RobotProgramSettings. The
 * built-ins that only some controllers have (tool_contact and force_mode_set_gain_scaling on e-Series,
 * set_target_payload from PolyScope 5.10, get_inverse_kin_has_solution from 3.15 / 5.10) are called through
 * placeholders that name the built-in where the settings' step time and robot_software_version have it and a stand-in
 * of the program otherwise, since a controller refuses a program that names a built-in it does not know.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// Allowed range of the servoj gain.
constexpr double MIN_SERVOJ_GAIN = 100.0;
constexpr double MAX_SERVOJ_GAIN = 2000.0;
/// Allowed range of the servoj lookahead time, in s.
constexpr double MIN_SERVOJ_LOOKAHEAD_TIME = 0.03;
constexpr double MAX_SERVOJ_LOOKAHEAD_TIME = 0.2;
/// Allowed range of the speedj joint acceleration, rad/s^2.
constexpr double MIN_SPEEDJ_ACCELERATION = 0.1;
constexpr double MAX_SPEEDJ_ACCELERATION = 40.0;
/// Allowed range of the speedl tool acceleration, m/s^2.
constexpr double MIN_SPEEDL_ACCELERATION = 0.05;
constexpr double MAX_SPEEDL_ACCELERATION = 10.0;
/// Allowed range of the jump guard's joint speed, rad/s.
constexpr double MIN_JUMP_GUARD_JOINT_SPEED = 0.1;
constexpr double MAX_JUMP_GUARD_JOINT_SPEED = 6.3;

/// Oldest PolyScope versions that run the robot program (it computes with lists): CB3 and e-Series.
constexpr int MIN_CB3_SOFTWARE_VERSION[3] = { 3, 14, 3 };
constexpr int MIN_E_SERIES_SOFTWARE_VERSION[3] = { 5, 9, 4 };

/// What the robot program needs to know about the PC side.
struct RobotProgramSettings
{
  /// The PC's address as the robot sees it. Empty: the ScriptSender uses the local address of each robot's
  /// connection, which is by construction an address the robot can reach.
  std::string pc_address;
  /// The ports actually bound by the reverse interface, the trajectory point interface and the script command
  /// interface.
  uint16_t reverse_port = DEFAULT_REVERSE_PORT;
  uint16_t trajectory_port = DEFAULT_TRAJECTORY_PORT;
  uint16_t script_command_port = DEFAULT_SCRIPT_COMMAND_PORT;
  /// servoj gain, in [100, 2000].
  double servoj_gain = 2000.0;
  /// servoj lookahead time in s, in [0.03, 0.2].
  double servoj_lookahead_time = 0.03;
  /// The robot's control period the PC plans its read timeouts with.
  std::chrono::milliseconds step_time = E_SERIES_STEP_TIME;
  /// speedj's joint acceleration in rad/s^2, in [0.1, 40].
  double speedj_acceleration = 10.0;
  /// speedl's tool acceleration in m/s^2, in [0.05, 10].
  double speedl_acceleration = 1.0;
  /// Jump guard: the robot ignores a SERVOJ or POSE target that needs a joint faster than this (rad/s) from the last
  /// target it followed (over the periods since, at most 5) and is more than one period at it from the arm; it never
  /// commands a joint faster than this. Default: 180 deg/s, the joint speed limit of a UR3e/UR5e (and the wrists of
  /// every model); set 2.09 (120 deg/s) for the base and shoulder of a UR10e/UR16e/UR10. In [0.1, 6.3].
  double max_joint_speed = 3.14159;
  /// PolyScope version of the robot ("5.11.4"), as the integrator configured it; empty: not checked. Versions below
  /// 3.14.3 (CB3) or 5.9.4 (e-Series) cannot run the program and are refused.
  std::string robot_software_version;
};

/// Checks what a user sets (validateRobotProgramTuning()), the ports (non-zero) and a positive step time.
Status validateRobotProgramSettings(const RobotProgramSettings& settings);

/**
 * @brief Checks what a user sets, without the ports and the step time the driver fills in: the ranges of gain,
 *        lookahead, accelerations and jump guard speed (NaN is outside every one), and, when set, that
 *        robot_software_version is a CB3 or e-Series version the program runs on.
 */
Status validateRobotProgramTuning(const RobotProgramSettings& settings);

/**
 * @brief Checks a PolyScope version ("3.15.7", "5.11.4.108123") against the oldest the robot program runs on.
 * @return failure naming the version and the minimum for a version below 3.14.3 (CB3) or 5.9.4 (e-Series), a major
 *         version other than 3 or 5, or text that is not two to four dot-separated numbers.
 */
Status checkRobotSoftwareVersion(const std::string& version);

/**
 * @brief Every placeholder the robot program may use, with its value for @p settings, in a fixed order.
 *
 * PC_ADDRESS is included with @p settings.pc_address, which may be empty here.
 */
std::vector<std::pair<std::string, std::string>> robotProgramPlaceholders(const RobotProgramSettings& settings);

/**
 * @brief Reads a program template from @p path.
 * @return failure naming the path when the file cannot be read or is empty.
 */
Status loadRobotProgramTemplate(const std::string& path, std::string& template_text);

/**
 * @brief Replaces every {{NAME}} in @p template_text with its value for @p settings.
 * @return failure, leaving @p program unchanged, for invalid settings, an empty pc_address, an unknown placeholder
 *         (named with its line) or an unterminated "{{". On success no placeholder is left.
 */
Status fillRobotProgram(const std::string& template_text, const RobotProgramSettings& settings, std::string& program);

/**
 * @brief Wraps a program body in "def NAME():" ... "end", indenting every line, as the robot's primary and secondary
 *        interfaces expect a complete program.
 */
std::string wrapAsProgram(const std::string& body, const std::string& name = "external_control");

}  // namespace core
}  // namespace ur_reverse_interface
