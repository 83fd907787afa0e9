#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ur_reverse_interface
{
namespace core
{
namespace rtde
{
namespace
{
const OutputVariableInfo OUTPUT_VARIABLES[OUTPUT_VARIABLE_COUNT] = {
  { "timestamp", DataType::DOUBLE },
  { "target_q", DataType::VECTOR6D },
  { "target_qd", DataType::VECTOR6D },
  { "target_qdd", DataType::VECTOR6D },
  { "target_current", DataType::VECTOR6D },
  { "target_moment", DataType::VECTOR6D },
  { "actual_q", DataType::VECTOR6D },
  { "actual_qd", DataType::VECTOR6D },
  { "actual_current", DataType::VECTOR6D },
  { "actual_TCP_pose", DataType::VECTOR6D },
  { "actual_TCP_speed", DataType::VECTOR6D },
  { "actual_TCP_force", DataType::VECTOR6D },
  { "target_TCP_pose", DataType::VECTOR6D },
  { "target_TCP_speed", DataType::VECTOR6D },
  { "actual_digital_input_bits", DataType::UINT64 },
  { "actual_digital_output_bits", DataType::UINT64 },
  { "joint_temperatures", DataType::VECTOR6D },
  { "robot_mode", DataType::INT32 },
  { "joint_mode", DataType::VECTOR6INT32 },
  { "safety_mode", DataType::INT32 },
  { "safety_status", DataType::INT32 },
  { "speed_scaling", DataType::DOUBLE },
  { "target_speed_fraction", DataType::DOUBLE },
  { "runtime_state", DataType::UINT32 },
  { "robot_status_bits", DataType::UINT32 },
  { "safety_status_bits", DataType::UINT32 },
};

const char* const DATA_TYPE_NAMES[] = { "BOOL",   "UINT8",    "UINT32",   "UINT64",       "INT32",
                                        "DOUBLE", "VECTOR3D", "VECTOR6D", "VECTOR6INT32", "VECTOR6UINT32" };

void putUint16(std::vector<uint8_t>& out, uint16_t value)
{
  out.push_back(static_cast<uint8_t>(value >> 8));
  out.push_back(static_cast<uint8_t>(value));
}

std::vector<uint8_t> packageWithoutPayload(PackageType type)
{
  std::vector<uint8_t> package;
  putUint16(package, static_cast<uint16_t>(HEADER_BYTES));
  package.push_back(static_cast<uint8_t>(type));
  return package;
}

/// Reads big-endian values from a payload; every read fails once past its end.
class PayloadReader
{
public:
  PayloadReader(const uint8_t* data, std::size_t size) : data_(data), size_(size)
  {
  }

  bool readUint8(uint8_t& value)
  {
    uint64_t raw = 0;
    return readUnsigned(1, raw) && (value = static_cast<uint8_t>(raw), true);
  }
  bool readUint32(uint32_t& value)
  {
    uint64_t raw = 0;
    return readUnsigned(4, raw) && (value = static_cast<uint32_t>(raw), true);
  }
  bool readInt32(int32_t& value)
  {
    uint32_t raw = 0;
    return readUint32(raw) && (value = static_cast<int32_t>(raw), true);
  }
  bool readUint64(uint64_t& value)
  {
    return readUnsigned(8, value);
  }
  bool readDouble(double& value)
  {
    uint64_t raw = 0;
    if (!readUnsigned(8, raw))
    {
      return false;
    }
    std::memcpy(&value, &raw, sizeof value);
    return true;
  }
  bool readText(std::size_t length, std::string& text)
  {
    if (size_ - offset_ < length)
    {
      return false;
    }
    text.assign(reinterpret_cast<const char*>(data_ + offset_), length);
    offset_ += length;
    return true;
  }
  std::size_t remaining() const
  {
    return size_ - offset_;
  }

private:
  bool readUnsigned(std::size_t bytes, uint64_t& value)
  {
    if (size_ - offset_ < bytes)
    {
      return false;
    }
    value = 0;
    for (std::size_t i = 0; i < bytes; ++i)
    {
      value = (value << 8) | data_[offset_ + i];
    }
    offset_ += bytes;
    return true;
  }

  const uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

bool readVector6(PayloadReader& reader, Vector6& values)
{
  for (double& value : values)
  {
    if (!reader.readDouble(value))
    {
      return false;
    }
  }
  return true;
}

bool readVariable(PayloadReader& reader, OutputVariable variable, RobotState& state)
{
  switch (variable)
  {
    case OutputVariable::TIMESTAMP:
      return reader.readDouble(state.timestamp);
    case OutputVariable::TARGET_Q:
      return readVector6(reader, state.target_q);
    case OutputVariable::TARGET_QD:
      return readVector6(reader, state.target_qd);
    case OutputVariable::TARGET_QDD:
      return readVector6(reader, state.target_qdd);
    case OutputVariable::TARGET_CURRENT:
      return readVector6(reader, state.target_current);
    case OutputVariable::TARGET_MOMENT:
      return readVector6(reader, state.target_moment);
    case OutputVariable::ACTUAL_Q:
      return readVector6(reader, state.actual_q);
    case OutputVariable::ACTUAL_QD:
      return readVector6(reader, state.actual_qd);
    case OutputVariable::ACTUAL_CURRENT:
      return readVector6(reader, state.actual_current);
    case OutputVariable::ACTUAL_TCP_POSE:
      return readVector6(reader, state.actual_tcp_pose);
    case OutputVariable::ACTUAL_TCP_SPEED:
      return readVector6(reader, state.actual_tcp_speed);
    case OutputVariable::ACTUAL_TCP_FORCE:
      return readVector6(reader, state.actual_tcp_force);
    case OutputVariable::TARGET_TCP_POSE:
      return readVector6(reader, state.target_tcp_pose);
    case OutputVariable::TARGET_TCP_SPEED:
      return readVector6(reader, state.target_tcp_speed);
    case OutputVariable::ACTUAL_DIGITAL_INPUT_BITS:
      return reader.readUint64(state.actual_digital_input_bits);
    case OutputVariable::ACTUAL_DIGITAL_OUTPUT_BITS:
      return reader.readUint64(state.actual_digital_output_bits);
    case OutputVariable::JOINT_TEMPERATURES:
      return readVector6(reader, state.joint_temperatures);
    case OutputVariable::ROBOT_MODE:
      return reader.readInt32(state.robot_mode);
    case OutputVariable::JOINT_MODE:
      for (int32_t& mode : state.joint_mode)
      {
        if (!reader.readInt32(mode))
        {
          return false;
        }
      }
      return true;
    case OutputVariable::SAFETY_MODE:
      return reader.readInt32(state.safety_mode);
    case OutputVariable::SAFETY_STATUS:
      return reader.readInt32(state.safety_status);
    case OutputVariable::SPEED_SCALING:
      return reader.readDouble(state.speed_scaling);
    case OutputVariable::TARGET_SPEED_FRACTION:
      return reader.readDouble(state.target_speed_fraction);
    case OutputVariable::RUNTIME_STATE:
      return reader.readUint32(state.runtime_state);
    case OutputVariable::ROBOT_STATUS_BITS:
      return reader.readUint32(state.robot_status_bits);
    case OutputVariable::SAFETY_STATUS_BITS:
      return reader.readUint32(state.safety_status_bits);
  }
  return false;
}

std::string unknownName(int64_t value)
{
  return "UNKNOWN(" + std::to_string(value) + ")";
}

Status payloadOfSize(const std::vector<uint8_t>& payload, std::size_t expected, const char* what)
{
  if (payload.size() != expected)
  {
    return Status::failure(std::string(what) + " of " + std::to_string(payload.size()) + " bytes, not " +
                           std::to_string(expected));
  }
  return Status::success();
}

}  // namespace

const char* toString(PackageType type)
{
  switch (type)
  {
    case PackageType::REQUEST_PROTOCOL_VERSION:
      return "REQUEST_PROTOCOL_VERSION";
    case PackageType::GET_URCONTROL_VERSION:
      return "GET_URCONTROL_VERSION";
    case PackageType::TEXT_MESSAGE:
      return "TEXT_MESSAGE";
    case PackageType::DATA_PACKAGE:
      return "DATA_PACKAGE";
    case PackageType::CONTROL_PACKAGE_SETUP_OUTPUTS:
      return "CONTROL_PACKAGE_SETUP_OUTPUTS";
    case PackageType::CONTROL_PACKAGE_SETUP_INPUTS:
      return "CONTROL_PACKAGE_SETUP_INPUTS";
    case PackageType::CONTROL_PACKAGE_START:
      return "CONTROL_PACKAGE_START";
    case PackageType::CONTROL_PACKAGE_PAUSE:
      return "CONTROL_PACKAGE_PAUSE";
  }
  return "UNKNOWN";
}

bool isPackageType(uint8_t value)
{
  return std::strcmp(toString(static_cast<PackageType>(value)), "UNKNOWN") != 0;
}

const char* toString(DataType type)
{
  return DATA_TYPE_NAMES[static_cast<std::size_t>(type)];
}

std::optional<DataType> dataTypeFromName(const std::string& name)
{
  for (std::size_t i = 0; i < sizeof DATA_TYPE_NAMES / sizeof DATA_TYPE_NAMES[0]; ++i)
  {
    if (name == DATA_TYPE_NAMES[i])
    {
      return static_cast<DataType>(i);
    }
  }
  return std::nullopt;
}

std::size_t wireSize(DataType type)
{
  switch (type)
  {
    case DataType::BOOL:
    case DataType::UINT8:
      return 1;
    case DataType::UINT32:
    case DataType::INT32:
      return 4;
    case DataType::UINT64:
    case DataType::DOUBLE:
      return 8;
    case DataType::VECTOR3D:
      return 24;
    case DataType::VECTOR6D:
      return 48;
    case DataType::VECTOR6INT32:
    case DataType::VECTOR6UINT32:
      return 24;
  }
  return 0;
}

const OutputVariableInfo& describe(OutputVariable variable)
{
  return OUTPUT_VARIABLES[static_cast<std::size_t>(variable)];
}

std::optional<OutputVariable> outputVariableFromName(const std::string& name)
{
  for (std::size_t i = 0; i < OUTPUT_VARIABLE_COUNT; ++i)
  {
    if (name == OUTPUT_VARIABLES[i].name)
    {
      return static_cast<OutputVariable>(i);
    }
  }
  return std::nullopt;
}

std::vector<OutputVariable> defaultOutputRecipe()
{
  std::vector<OutputVariable> recipe;
  for (std::size_t i = 0; i < OUTPUT_VARIABLE_COUNT; ++i)
  {
    recipe.push_back(static_cast<OutputVariable>(i));
  }
  return recipe;
}

std::vector<OutputVariable> requiredOutputs()
{
  return { OutputVariable::TIMESTAMP,       OutputVariable::ACTUAL_Q,     OutputVariable::ACTUAL_QD,
           OutputVariable::ACTUAL_TCP_POSE, OutputVariable::ROBOT_MODE,   OutputVariable::SAFETY_MODE,
           OutputVariable::SPEED_SCALING,   OutputVariable::RUNTIME_STATE };
}

std::string robotModeName(int32_t value)
{
  static const char* const NAMES[] = {
    "NO_CONTROLLER", "DISCONNECTED", "CONFIRM_SAFETY", "BOOTING", "POWER_OFF",
    "POWER_ON",      "IDLE",         "BACKDRIVE",      "RUNNING", "UPDATING_FIRMWARE"
  };
  return value >= -1 && value <= 8 ? NAMES[value + 1] : unknownName(value);
}

std::string safetyModeName(int32_t value)
{
  static const char* const NAMES[] = { "NORMAL",
                                       "REDUCED",
                                       "PROTECTIVE_STOP",
                                       "RECOVERY",
                                       "SAFEGUARD_STOP",
                                       "SYSTEM_EMERGENCY_STOP",
                                       "ROBOT_EMERGENCY_STOP",
                                       "VIOLATION",
                                       "FAULT",
                                       "VALIDATE_JOINT_ID",
                                       "UNDEFINED_SAFETY_MODE",
                                       "AUTOMATIC_MODE_SAFEGUARD_STOP",
                                       "SYSTEM_THREE_POSITION_ENABLING_STOP",
                                       "TP_THREE_POSITION_ENABLING_STOP",
                                       "IMMI_EMERGENCY_STOP",
                                       "IMMI_SAFEGUARD_STOP",
                                       "PROFISAFE_WAITING_FOR_PARAMETERS",
                                       "PROFISAFE_AUTOMATIC_MODE_SAFEGUARD_STOP",
                                       "PROFISAFE_SAFEGUARD_STOP",
                                       "PROFISAFE_EMERGENCY_STOP",
                                       nullptr,
                                       "SAFETY_API_SAFEGUARD_STOP" };
  return value >= 1 && value <= 22 && NAMES[value - 1] != nullptr ? std::string(NAMES[value - 1]) : unknownName(value);
}

bool safetyModeAllowsMotion(int32_t value)
{
  return value == static_cast<int32_t>(SafetyMode::NORMAL) || value == static_cast<int32_t>(SafetyMode::REDUCED);
}

bool inSafetyStop(const RobotState& state)
{
  return state.has(OutputVariable::SAFETY_MODE) && !safetyModeAllowsMotion(state.safety_mode);
}

std::optional<bool> jointTargetsAtRest(const RobotState& state)
{
  if (!state.has(OutputVariable::TARGET_QD))
  {
    return std::nullopt;
  }
  return std::all_of(state.target_qd.begin(), state.target_qd.end(),
                     [](double speed) { return std::fabs(speed) < REST_JOINT_SPEED; });
}

double speedScalingFactor(const RobotState& state)
{
  if (state.has(OutputVariable::RUNTIME_STATE) && (state.runtime_state == static_cast<uint32_t>(RuntimeState::PAUSED) ||
                                                   state.runtime_state == static_cast<uint32_t>(RuntimeState::STOPPED)))
  {
    return 0.0;
  }
  const double limiter = state.has(OutputVariable::SPEED_SCALING) ? state.speed_scaling : 1.0;
  const double slider = state.has(OutputVariable::TARGET_SPEED_FRACTION) ? state.target_speed_fraction : 1.0;
  return limiter * slider;
}

std::string runtimeStateName(uint32_t value)
{
  static const char* const NAMES[] = { "STOPPING", "STOPPED", "PLAYING", "PAUSING", "PAUSED", "RESUMING" };
  return value <= 5 ? NAMES[value] : unknownName(value);
}

std::string textMessageLevelName(uint8_t level)
{
  static const char* const NAMES[] = { "EXCEPTION", "ERROR", "WARNING", "INFO" };
  return level <= 3 ? NAMES[level] : unknownName(level);
}

std::string ControllerVersion::toString() const
{
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix) + "." +
         std::to_string(build);
}

std::vector<uint8_t> encodeRequestProtocolVersion(uint16_t version)
{
  std::vector<uint8_t> package;
  putUint16(package, static_cast<uint16_t>(HEADER_BYTES + 2));
  package.push_back(static_cast<uint8_t>(PackageType::REQUEST_PROTOCOL_VERSION));
  putUint16(package, version);
  return package;
}

std::vector<uint8_t> encodeGetUrControlVersion()
{
  return packageWithoutPayload(PackageType::GET_URCONTROL_VERSION);
}

namespace
{
/// The comma-separated list of a setup, checked as the controller reads it.
Status variableList(const std::vector<std::string>& names, std::string& list)
{
  if (names.empty())
  {
    return Status::failure("a recipe needs at least one variable");
  }
  list.clear();
  for (const std::string& name : names)
  {
    if (name.empty() || name.find(',') != std::string::npos)
    {
      return Status::failure("'" + name + "' is no variable name");
    }
    list += (list.empty() ? "" : ",") + name;
  }
  if (list.size() > MAX_VARIABLE_LIST_BYTES)
  {
    return Status::failure("a variable list of " + std::to_string(list.size()) + " bytes exceeds the controller's " +
                           std::to_string(MAX_VARIABLE_LIST_BYTES));
  }
  return Status::success();
}
}  // namespace

Status encodeSetupInputs(const std::vector<std::string>& names, std::vector<uint8_t>& package)
{
  std::string list;
  const Status valid = variableList(names, list);
  if (!valid.ok())
  {
    return valid;
  }
  package.clear();
  putUint16(package, static_cast<uint16_t>(HEADER_BYTES + list.size()));
  package.push_back(static_cast<uint8_t>(PackageType::CONTROL_PACKAGE_SETUP_INPUTS));
  package.insert(package.end(), list.begin(), list.end());
  return Status::success();
}

Status encodeTextMessage(const TextMessage& message, std::vector<uint8_t>& package)
{
  if (message.message.size() > 255 || message.source.size() > 255)
  {
    return Status::failure("a text message and its source have at most 255 bytes each");
  }
  package.clear();
  putUint16(package, static_cast<uint16_t>(HEADER_BYTES + 3 + message.message.size() + message.source.size()));
  package.push_back(static_cast<uint8_t>(PackageType::TEXT_MESSAGE));
  package.push_back(static_cast<uint8_t>(message.message.size()));
  package.insert(package.end(), message.message.begin(), message.message.end());
  package.push_back(static_cast<uint8_t>(message.source.size()));
  package.insert(package.end(), message.source.begin(), message.source.end());
  package.push_back(message.level);
  return Status::success();
}

Status encodeSetupOutputs(double frequency, const std::vector<std::string>& names, std::vector<uint8_t>& package)
{
  if (!std::isfinite(frequency) || frequency <= 0.0)
  {
    return Status::failure("an output frequency must be positive and finite, not " + std::to_string(frequency));
  }
  std::string list;
  const Status valid = variableList(names, list);
  if (!valid.ok())
  {
    return valid;
  }
  const std::size_t size = HEADER_BYTES + 8 + list.size();
  package.clear();
  putUint16(package, static_cast<uint16_t>(size));
  package.push_back(static_cast<uint8_t>(PackageType::CONTROL_PACKAGE_SETUP_OUTPUTS));
  uint64_t raw = 0;
  std::memcpy(&raw, &frequency, sizeof raw);
  for (int shift = 56; shift >= 0; shift -= 8)
  {
    package.push_back(static_cast<uint8_t>(raw >> shift));
  }
  package.insert(package.end(), list.begin(), list.end());
  return Status::success();
}

std::vector<uint8_t> encodeStart()
{
  return packageWithoutPayload(PackageType::CONTROL_PACKAGE_START);
}

std::vector<uint8_t> encodePause()
{
  return packageWithoutPayload(PackageType::CONTROL_PACKAGE_PAUSE);
}

Status decodeAccepted(const std::vector<uint8_t>& payload, bool& accepted)
{
  const Status size = payloadOfSize(payload, 1, "an answer");
  if (!size.ok())
  {
    return size;
  }
  if (payload[0] > 1)
  {
    return Status::failure("an answer of " + std::to_string(payload[0]) + ", neither 0 nor 1");
  }
  accepted = payload[0] == 1;
  return Status::success();
}

Status decodeControllerVersion(const std::vector<uint8_t>& payload, ControllerVersion& version)
{
  const Status size = payloadOfSize(payload, 16, "a controller version");
  if (!size.ok())
  {
    return size;
  }
  PayloadReader reader(payload.data(), payload.size());
  ControllerVersion read;
  reader.readUint32(read.major);
  reader.readUint32(read.minor);
  reader.readUint32(read.bugfix);
  reader.readUint32(read.build);
  version = read;
  return Status::success();
}

Status decodeSetupAnswer(const std::vector<uint8_t>& payload, SetupAnswer& answer)
{
  if (payload.empty())
  {
    return Status::failure("a setup answer without a recipe id");
  }
  SetupAnswer read;
  read.recipe_id = payload[0];
  const std::string list(payload.begin() + 1, payload.end());
  std::size_t begin = 0;
  while (begin <= list.size())
  {
    const std::size_t comma = list.find(',', begin);
    const std::size_t end = comma == std::string::npos ? list.size() : comma;
    read.types.push_back(list.substr(begin, end - begin));
    begin = end + 1;
  }
  answer = std::move(read);
  return Status::success();
}

Status decodeTextMessage(const std::vector<uint8_t>& payload, TextMessage& message)
{
  PayloadReader reader(payload.data(), payload.size());
  TextMessage read;
  uint8_t message_length = 0;
  uint8_t source_length = 0;
  if (!reader.readUint8(message_length) || !reader.readText(message_length, read.message) ||
      !reader.readUint8(source_length) || !reader.readText(source_length, read.source) ||
      !reader.readUint8(read.level) || reader.remaining() != 0)
  {
    return Status::failure("a text message of " + std::to_string(payload.size()) +
                           " bytes that does not hold a message, a source and a level");
  }
  message = std::move(read);
  return Status::success();
}

Status checkSetupAnswer(const std::vector<OutputVariable>& recipe, const SetupAnswer& answer)
{
  if (answer.types.size() != recipe.size())
  {
    return Status::failure("the controller answered " + std::to_string(answer.types.size()) + " types for " +
                           std::to_string(recipe.size()) + " variables");
  }
  std::string problems;
  for (std::size_t i = 0; i < recipe.size(); ++i)
  {
    const OutputVariableInfo& info = describe(recipe[i]);
    const std::optional<DataType> type = dataTypeFromName(answer.types[i]);
    if (type && *type == info.type)
    {
      continue;
    }
    problems += (problems.empty() ? "" : ", ") + std::string(info.name) + ": " + answer.types[i] +
                (type ? std::string(" instead of ") + toString(info.type) : "");
  }
  if (!problems.empty())
  {
    return Status::failure("the controller cannot give " + problems);
  }
  if (answer.recipe_id == 0)
  {
    return Status::failure("the controller gave the recipe the id 0, which marks a failed setup");
  }
  return Status::success();
}

std::size_t dataPackagePayloadBytes(const std::vector<OutputVariable>& recipe)
{
  std::size_t bytes = 1;
  for (const OutputVariable variable : recipe)
  {
    bytes += wireSize(describe(variable).type);
  }
  return bytes;
}

Status decodeDataPackage(const std::vector<uint8_t>& payload, uint8_t recipe_id,
                         const std::vector<OutputVariable>& recipe, RobotState& state)
{
  const Status size = payloadOfSize(payload, dataPackagePayloadBytes(recipe), "a data package");
  if (!size.ok())
  {
    return size;
  }
  if (payload[0] != recipe_id)
  {
    return Status::failure("a data package of recipe " + std::to_string(payload[0]) + ", not " +
                           std::to_string(recipe_id));
  }
  PayloadReader reader(payload.data() + 1, payload.size() - 1);
  RobotState read;
  for (const OutputVariable variable : recipe)
  {
    readVariable(reader, variable, read);  // the size was checked: every read succeeds
    read.present |= 1u << static_cast<unsigned>(variable);
  }
  state = read;
  return Status::success();
}

bool PackageReader::feed(const uint8_t* data, std::size_t size, const std::function<void(const Package&)>& on_package)
{
  if (!error_.empty())
  {
    return false;
  }
  pending_.insert(pending_.end(), data, data + size);
  std::size_t offset = 0;
  while (pending_.size() - offset >= HEADER_BYTES)
  {
    const std::size_t package_size = (static_cast<std::size_t>(pending_[offset]) << 8) | pending_[offset + 1];
    if (package_size < HEADER_BYTES)
    {
      error_ = "a package header gives a size of " + std::to_string(package_size) + " bytes, less than its own " +
               std::to_string(HEADER_BYTES);
      pending_.clear();
      return false;
    }
    if (pending_.size() - offset < package_size)
    {
      break;
    }
    Package package;
    package.type = pending_[offset + 2];
    package.payload.assign(pending_.begin() + static_cast<std::ptrdiff_t>(offset + HEADER_BYTES),
                           pending_.begin() + static_cast<std::ptrdiff_t>(offset + package_size));
    offset += package_size;
    on_package(package);
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(offset));
  return true;
}

void PackageReader::reset()
{
  pending_.clear();
  error_.clear();
}

}  // namespace rtde
}  // namespace core
}  // namespace ur_reverse_interface
