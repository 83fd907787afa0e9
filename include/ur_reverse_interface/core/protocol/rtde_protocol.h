/**
 * @file rtde_protocol.h
 * @brief The client side of the robot's Real-Time Data Exchange (RTDE, TCP port 30004), protocol version 2: the
 *        packages, their encoding and decoding, the output variables the driver asks for, and a stream reader. No I/O.
 *
 * Every package is a header (uint16 size of the whole package including the header, uint8 type) and a payload, all
 * big-endian (Universal Robots' RTDE guide). The client asks for protocol version 2, reads the controller version,
 * sets up one output recipe (a frequency and a comma-separated list of variable names; the controller answers with a
 * recipe id and the type of each variable, or NOT_FOUND), starts, and then receives one data package per output
 * period: the recipe id and the values, packed in the recipe's order.
 */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
namespace rtde
{
/// The robot's RTDE port.
constexpr uint16_t DEFAULT_RTDE_PORT = 30004;
/// The protocol version this client speaks.
constexpr uint16_t PROTOCOL_VERSION = 2;
/// uint16 size + uint8 type.
constexpr std::size_t HEADER_BYTES = 3;
/// The largest package the uint16 size can describe.
constexpr std::size_t MAX_PACKAGE_BYTES = 65535;
/// The longest comma-separated variable list a setup may hold (the guide's limit).
constexpr std::size_t MAX_VARIABLE_LIST_BYTES = 2048;

/// Package types: the ASCII letter of each is its number on the wire.
enum class PackageType : uint8_t
{
  REQUEST_PROTOCOL_VERSION = 'V',
  GET_URCONTROL_VERSION = 'v',
  TEXT_MESSAGE = 'M',
  DATA_PACKAGE = 'U',
  CONTROL_PACKAGE_SETUP_OUTPUTS = 'O',
  CONTROL_PACKAGE_SETUP_INPUTS = 'I',
  CONTROL_PACKAGE_START = 'S',
  CONTROL_PACKAGE_PAUSE = 'P',
};
/// "REQUEST_PROTOCOL_VERSION", ...; "UNKNOWN" for a value that is none of them.
const char* toString(PackageType type);
/// True when @p value is one of PackageType's values.
bool isPackageType(uint8_t value);

/// The value types of RTDE variables, by the names the controller uses in its setup answers.
enum class DataType
{
  BOOL,           ///< uint8, 0 or 1
  UINT8,          ///< uint8
  UINT32,         ///< uint32
  UINT64,         ///< uint64
  INT32,          ///< int32
  DOUBLE,         ///< IEEE 754 double
  VECTOR3D,       ///< 3 doubles
  VECTOR6D,       ///< 6 doubles
  VECTOR6INT32,   ///< 6 int32
  VECTOR6UINT32,  ///< 6 uint32
};
/// The controller's name of a type ("VECTOR6D").
const char* toString(DataType type);
/// The type the controller calls @p name; nothing for any other text (NOT_FOUND, IN_USE, ...).
std::optional<DataType> dataTypeFromName(const std::string& name);
/// Bytes of one value of @p type on the wire.
std::size_t wireSize(DataType type);

/// The robot's output variables this driver reads (a subset of the guide's list).
enum class OutputVariable
{
  TIMESTAMP,                   ///< s since the controller started (DOUBLE)
  TARGET_Q,                    ///< target joint positions, rad
  TARGET_QD,                   ///< target joint velocities, rad/s
  TARGET_QDD,                  ///< target joint accelerations, rad/s^2
  TARGET_CURRENT,              ///< target joint currents, A
  TARGET_MOMENT,               ///< target joint moments (torques), Nm
  ACTUAL_Q,                    ///< actual joint positions, rad
  ACTUAL_QD,                   ///< actual joint velocities, rad/s
  ACTUAL_CURRENT,              ///< actual joint currents, A
  ACTUAL_TCP_POSE,             ///< x, y, z (m) and rotation vector (rad) of the TCP in the base frame
  ACTUAL_TCP_SPEED,            ///< TCP speed, base frame
  ACTUAL_TCP_FORCE,            ///< generalised forces at the TCP
  TARGET_TCP_POSE,             ///< target TCP pose
  TARGET_TCP_SPEED,            ///< target TCP speed
  ACTUAL_DIGITAL_INPUT_BITS,   ///< all digital inputs (UINT64)
  ACTUAL_DIGITAL_OUTPUT_BITS,  ///< all digital outputs (UINT64)
  JOINT_TEMPERATURES,          ///< degrees Celsius
  ROBOT_MODE,                  ///< RobotMode (INT32)
  JOINT_MODE,                  ///< per joint (VECTOR6INT32)
  SAFETY_MODE,                 ///< SafetyMode (INT32)
  SAFETY_STATUS,               ///< SafetyMode plus the newer values (INT32)
  SPEED_SCALING,               ///< the scaling the controller applies to motion now, 0..1 (DOUBLE)
  TARGET_SPEED_FRACTION,       ///< the speed slider, 0..1 (DOUBLE)
  RUNTIME_STATE,               ///< RuntimeState of the program (UINT32)
  ROBOT_STATUS_BITS,           ///< RobotStatusBit (UINT32)
  SAFETY_STATUS_BITS,          ///< SafetyStatusBit (UINT32)
};
/// Number of OutputVariable values.
constexpr std::size_t OUTPUT_VARIABLE_COUNT = 26;

/// The controller's name of a variable ("actual_TCP_pose") and the type the guide gives it.
struct OutputVariableInfo
{
  const char* name;
  DataType type;
};
const OutputVariableInfo& describe(OutputVariable variable);
/// The variable the controller calls @p name; nothing for any other.
std::optional<OutputVariable> outputVariableFromName(const std::string& name);
/// What the driver asks for by default: every OutputVariable, in their order.
std::vector<OutputVariable> defaultOutputRecipe();
/// Without these a recipe is refused: the driver cannot publish joint states or know the robot's state.
std::vector<OutputVariable> requiredOutputs();

/// robot_mode (the guide's ROBOT_MODE_* values).
enum class RobotMode : int32_t
{
  NO_CONTROLLER = -1,
  DISCONNECTED = 0,
  CONFIRM_SAFETY = 1,
  BOOTING = 2,
  POWER_OFF = 3,
  POWER_ON = 4,
  IDLE = 5,
  BACKDRIVE = 6,
  RUNNING = 7,
  UPDATING_FIRMWARE = 8,
};
/// "RUNNING", ...; "UNKNOWN(<value>)" for a value the guide does not list.
std::string robotModeName(int32_t value);

/// safety_mode and safety_status (the guide's SAFETY_MODE_* values; newer controllers add 14 to 22).
enum class SafetyMode : int32_t
{
  NORMAL = 1,
  REDUCED = 2,
  PROTECTIVE_STOP = 3,
  RECOVERY = 4,
  SAFEGUARD_STOP = 5,
  SYSTEM_EMERGENCY_STOP = 6,
  ROBOT_EMERGENCY_STOP = 7,
  VIOLATION = 8,
  FAULT = 9,
  VALIDATE_JOINT_ID = 10,
  UNDEFINED_SAFETY_MODE = 11,
  AUTOMATIC_MODE_SAFEGUARD_STOP = 12,
  SYSTEM_THREE_POSITION_ENABLING_STOP = 13,
};
/// "PROTECTIVE_STOP", ...; "UNKNOWN(<value>)" for a value the guide does not list.
std::string safetyModeName(int32_t value);
/// True for the modes in which the arm may move: NORMAL and REDUCED.
bool safetyModeAllowsMotion(int32_t value);

/// runtime_state: the program's state.
enum class RuntimeState : uint32_t
{
  STOPPING = 0,
  STOPPED = 1,
  PLAYING = 2,
  PAUSING = 3,
  PAUSED = 4,
  RESUMING = 5,
};
/// "PLAYING", ...; "UNKNOWN(<value>)" for a value the guide does not list.
std::string runtimeStateName(uint32_t value);

/// Bits of robot_status_bits.
enum RobotStatusBit : uint32_t
{
  ROBOT_STATUS_POWER_ON = 1u << 0,
  ROBOT_STATUS_PROGRAM_RUNNING = 1u << 1,
  ROBOT_STATUS_TEACH_BUTTON_PRESSED = 1u << 2,
  ROBOT_STATUS_POWER_BUTTON_PRESSED = 1u << 3,
};

/// Bits of safety_status_bits.
enum SafetyStatusBit : uint32_t
{
  SAFETY_STATUS_NORMAL_MODE = 1u << 0,
  SAFETY_STATUS_REDUCED_MODE = 1u << 1,
  SAFETY_STATUS_PROTECTIVE_STOPPED = 1u << 2,
  SAFETY_STATUS_RECOVERY_MODE = 1u << 3,
  SAFETY_STATUS_SAFEGUARD_STOPPED = 1u << 4,
  SAFETY_STATUS_SYSTEM_EMERGENCY_STOPPED = 1u << 5,
  SAFETY_STATUS_ROBOT_EMERGENCY_STOPPED = 1u << 6,
  SAFETY_STATUS_EMERGENCY_STOPPED = 1u << 7,
  SAFETY_STATUS_VIOLATION = 1u << 8,
  SAFETY_STATUS_FAULT = 1u << 9,
  SAFETY_STATUS_STOPPED_DUE_TO_SAFETY = 1u << 10,
};

using Vector6 = std::array<double, 6>;

/// One data package of the output recipe, decoded. A variable the recipe did not hold keeps its default; has() says.
struct RobotState
{
  double timestamp = 0.0;
  Vector6 target_q{};
  Vector6 target_qd{};
  Vector6 target_qdd{};
  Vector6 target_current{};
  Vector6 target_moment{};
  Vector6 actual_q{};
  Vector6 actual_qd{};
  Vector6 actual_current{};
  Vector6 actual_tcp_pose{};
  Vector6 actual_tcp_speed{};
  Vector6 actual_tcp_force{};
  Vector6 target_tcp_pose{};
  Vector6 target_tcp_speed{};
  uint64_t actual_digital_input_bits = 0;
  uint64_t actual_digital_output_bits = 0;
  Vector6 joint_temperatures{};
  int32_t robot_mode = static_cast<int32_t>(RobotMode::NO_CONTROLLER);
  std::array<int32_t, 6> joint_mode{};
  int32_t safety_mode = static_cast<int32_t>(SafetyMode::UNDEFINED_SAFETY_MODE);
  int32_t safety_status = static_cast<int32_t>(SafetyMode::UNDEFINED_SAFETY_MODE);
  double speed_scaling = 0.0;
  double target_speed_fraction = 0.0;
  uint32_t runtime_state = static_cast<uint32_t>(RuntimeState::STOPPED);
  uint32_t robot_status_bits = 0;
  uint32_t safety_status_bits = 0;

  /// One bit per OutputVariable: set when the package held it.
  uint32_t present = 0;
  bool has(OutputVariable variable) const
  {
    return (present & (1u << static_cast<unsigned>(variable))) != 0;
  }
};

/// Whether @p state says the robot's safety system stopped it: it holds a safety mode, neither NORMAL nor REDUCED.
bool inSafetyStop(const RobotState& state);

/**
 * @brief The fraction of programmed speed the robot's motion runs at: speed_scaling (the controller's own limiting)
 *        times target_speed_fraction (the speed slider); 0 while the program is PAUSED or STOPPED (the controller's
 *        speed_scaling does not drop for that, yet its motion makes no progress; while PAUSING and RESUMING the arm
 *        still moves along its path). A variable the state lacks counts as 1 (the runtime state: as playing).
 */
double speedScalingFactor(const RobotState& state);

/// Joint target speed below which a joint counts as at rest, rad/s (the robot program's FINAL_SPEED_TOLERANCE).
constexpr double REST_JOINT_SPEED = 1e-3;

/// Whether every joint's target speed (target_qd) is below REST_JOINT_SPEED; nothing when @p state lacks target_qd.
std::optional<bool> jointTargetsAtRest(const RobotState& state);

/// The controller's software version, as RTDE_GET_URCONTROL_VERSION answers it.
struct ControllerVersion
{
  uint32_t major = 0;
  uint32_t minor = 0;
  uint32_t bugfix = 0;
  uint32_t build = 0;
  /// "5.23.0.12345".
  std::string toString() const;
};

/// A text message from the controller (protocol version 2).
struct TextMessage
{
  /// The guide's levels.
  enum class Level : uint8_t
  {
    EXCEPTION = 0,
    ERROR = 1,
    WARNING = 2,
    INFO = 3,
  };
  std::string message;
  std::string source;
  uint8_t level = static_cast<uint8_t>(Level::INFO);
};
/// "EXCEPTION", "ERROR", "WARNING", "INFO"; "UNKNOWN(<value>)" otherwise.
std::string textMessageLevelName(uint8_t level);

/// One package: its type (any byte; see isPackageType()) and its payload.
struct Package
{
  uint8_t type = 0;
  std::vector<uint8_t> payload;
};

/// @name Requests the client sends (whole packages, header included)
/// @{
std::vector<uint8_t> encodeRequestProtocolVersion(uint16_t version);
std::vector<uint8_t> encodeGetUrControlVersion();
/**
 * @brief RTDE_CONTROL_PACKAGE_SETUP_OUTPUTS (v2): @p frequency as a double, then the variables' names comma-separated.
 * @return failure when the frequency is not positive and finite, the recipe is empty, a name is empty or holds a
 *         comma, or the list exceeds MAX_VARIABLE_LIST_BYTES.
 */
Status encodeSetupOutputs(double frequency, const std::vector<std::string>& names, std::vector<uint8_t>& package);
std::vector<uint8_t> encodeStart();
std::vector<uint8_t> encodePause();
/// RTDE_CONTROL_PACKAGE_SETUP_INPUTS: the input variables' names comma-separated (no frequency); failure as for
/// encodeSetupOutputs(). The driver sets up no inputs today; the answer has the setup answer's shape
/// (decodeSetupAnswer(), IN_USE for a variable another client or a fieldbus holds).
Status encodeSetupInputs(const std::vector<std::string>& names, std::vector<uint8_t>& package);
/// RTDE_TEXT_MESSAGE from the client (protocol v2): message and source of at most 255 bytes each, then the level.
Status encodeTextMessage(const TextMessage& message, std::vector<uint8_t>& package);
/// @}

/// @name Answers of the controller (the payload only); each fails with the reason for a payload of another shape.
/// @{
Status decodeAccepted(const std::vector<uint8_t>& payload, bool& accepted);
Status decodeControllerVersion(const std::vector<uint8_t>& payload, ControllerVersion& version);
/// The answer to a setup: the recipe id and one type name per requested variable ("VECTOR6D", "NOT_FOUND", ...).
struct SetupAnswer
{
  uint8_t recipe_id = 0;
  std::vector<std::string> types;
};
Status decodeSetupAnswer(const std::vector<uint8_t>& payload, SetupAnswer& answer);
Status decodeTextMessage(const std::vector<uint8_t>& payload, TextMessage& message);
/// @}

/**
 * @brief Checks the controller's answer to a setup of @p recipe: a recipe id other than 0, one type per variable, each
 *        the type the guide gives it.
 * @return failure naming every variable the controller does not know (NOT_FOUND) or gave another type.
 */
Status checkSetupAnswer(const std::vector<OutputVariable>& recipe, const SetupAnswer& answer);

/**
 * @brief Decodes a data package of @p recipe (set up with @p recipe_id) into @p state.
 * @return failure, @p state unchanged, when the recipe id differs or the payload's size is not the recipe's.
 */
Status decodeDataPackage(const std::vector<uint8_t>& payload, uint8_t recipe_id,
                         const std::vector<OutputVariable>& recipe, RobotState& state);

/// Bytes of a data package's payload for @p recipe (the recipe id included).
std::size_t dataPackagePayloadBytes(const std::vector<OutputVariable>& recipe);

/**
 * @brief Cuts the byte stream from the controller into packages, however TCP splits it. Not thread-safe.
 *
 * A header whose size is below HEADER_BYTES leaves the stream unreadable (where the next package starts is lost):
 * feed() then returns false and reads nothing more until reset(); the owner reconnects.
 */
class PackageReader
{
public:
  /// Consumes @p size bytes; calls @p on_package for each complete package. @return false once the stream is broken.
  bool feed(const uint8_t* data, std::size_t size, const std::function<void(const Package&)>& on_package);
  /// Why the stream broke; empty while it is not.
  const std::string& error() const
  {
    return error_;
  }
  /// Bytes of a package not complete yet.
  std::size_t pendingBytes() const
  {
    return pending_.size();
  }
  void reset();

private:
  std::vector<uint8_t> pending_;
  std::string error_;
};

}  // namespace rtde
}  // namespace core
}  // namespace ur_reverse_interface
