// The RTDE packages field by field, as the RTDE guide lays them out (big-endian, size including the 3-byte header).

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

using namespace ur_reverse_interface::core::rtde;
using Bytes = std::vector<uint8_t>;

namespace
{
void putBigEndian(Bytes& out, uint64_t value, int bytes)
{
  for (int shift = 8 * (bytes - 1); shift >= 0; shift -= 8)
  {
    out.push_back(static_cast<uint8_t>(value >> shift));
  }
}

void putDouble(Bytes& out, double value)
{
  uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  putBigEndian(out, bits, 8);
}

Bytes text(const std::string& text)
{
  return Bytes(text.begin(), text.end());
}

Bytes concat(Bytes a, const Bytes& b)
{
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

TEST(RtdeRequests, ProtocolVersionIsAUint16AfterTheHeader)
{
  EXPECT_EQ(encodeRequestProtocolVersion(2), (Bytes{ 0x00, 0x05, 'V', 0x00, 0x02 }));
  EXPECT_EQ(encodeRequestProtocolVersion(0x0102), (Bytes{ 0x00, 0x05, 86, 0x01, 0x02 }));
}

TEST(RtdeRequests, RequestsWithoutPayloadAreTheHeaderAlone)
{
  EXPECT_EQ(encodeGetUrControlVersion(), (Bytes{ 0x00, 0x03, 118 }));
  EXPECT_EQ(encodeStart(), (Bytes{ 0x00, 0x03, 83 }));
  EXPECT_EQ(encodePause(), (Bytes{ 0x00, 0x03, 80 }));
}

TEST(RtdeRequests, SetupOutputsHoldsTheFrequencyAsADoubleThenTheNames)
{
  Bytes package;
  ASSERT_TRUE(encodeSetupOutputs(125.0, { "timestamp", "actual_q" }, package).ok());
  const Bytes names = text("timestamp,actual_q");
  Bytes expected{ 0x00, static_cast<uint8_t>(3 + 8 + names.size()), 'O', 0x40, 0x5F, 0x40, 0, 0, 0, 0, 0 };
  EXPECT_EQ(package, concat(expected, names));

  ASSERT_TRUE(encodeSetupOutputs(500.0, { "timestamp" }, package).ok());
  EXPECT_EQ(Bytes(package.begin() + 3, package.begin() + 11), (Bytes{ 0x40, 0x7F, 0x40, 0, 0, 0, 0, 0 }));
}

TEST(RtdeRequests, SetupOutputsRefusesWhatTheControllerCouldNotRead)
{
  Bytes package{ 1, 2, 3 };
  const std::vector<std::string> recipe{ "timestamp" };
  for (double frequency : { 0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity() })
  {
    const auto status = encodeSetupOutputs(frequency, recipe, package);
    EXPECT_FALSE(status.ok()) << frequency;
    EXPECT_NE(status.reason().find("frequency"), std::string::npos) << status.reason();
  }
  EXPECT_FALSE(encodeSetupOutputs(500.0, {}, package).ok());
  EXPECT_FALSE(encodeSetupOutputs(500.0, { "a,b" }, package).ok());
  EXPECT_FALSE(encodeSetupOutputs(500.0, { "" }, package).ok());
  std::vector<std::string> long_list(300, "target_q");  // 300 * 9 - 1 bytes > 2048
  const auto status = encodeSetupOutputs(500.0, long_list, package);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("2048"), std::string::npos) << status.reason();
  EXPECT_EQ(package, (Bytes{ 1, 2, 3 })) << "a refused request leaves the output alone";
}

TEST(RtdeRequests, SetupInputsHoldsTheNamesAlone)
{
  Bytes package;
  ASSERT_TRUE(encodeSetupInputs({ "input_int_register_24", "speed_slider_mask" }, package).ok());
  const Bytes names = text("input_int_register_24,speed_slider_mask");
  EXPECT_EQ(package, concat({ 0x00, static_cast<uint8_t>(3 + names.size()), 'I' }, names));
  EXPECT_FALSE(encodeSetupInputs({}, package).ok());
  EXPECT_FALSE(encodeSetupInputs({ "a,b" }, package).ok());
}

TEST(RtdeRequests, AClientTextMessageHasTheV2Layout)
{
  Bytes package;
  TextMessage message;
  message.message = "hi";
  message.source = "pc";
  message.level = 1;
  ASSERT_TRUE(encodeTextMessage(message, package).ok());
  EXPECT_EQ(package, (Bytes{ 0x00, 10, 'M', 2, 'h', 'i', 2, 'p', 'c', 1 }));
  TextMessage decoded;
  ASSERT_TRUE(decodeTextMessage(Bytes(package.begin() + 3, package.end()), decoded).ok()) << "the same layout back";
  EXPECT_EQ(decoded.message, "hi");
  message.message = std::string(256, 'x');
  EXPECT_FALSE(encodeTextMessage(message, package).ok());
}

TEST(RtdeAnswers, AcceptedIsOneByteOfZeroOrOne)
{
  bool accepted = false;
  ASSERT_TRUE(decodeAccepted({ 1 }, accepted).ok());
  EXPECT_TRUE(accepted);
  ASSERT_TRUE(decodeAccepted({ 0 }, accepted).ok());
  EXPECT_FALSE(accepted);
  EXPECT_FALSE(decodeAccepted({}, accepted).ok());
  EXPECT_FALSE(decodeAccepted({ 1, 0 }, accepted).ok());
  EXPECT_FALSE(decodeAccepted({ 2 }, accepted).ok());
}

TEST(RtdeAnswers, ControllerVersionIsFourUint32)
{
  Bytes payload;
  for (uint32_t part : { 5u, 23u, 1u, 0x01020304u })
  {
    putBigEndian(payload, part, 4);
  }
  ControllerVersion version;
  ASSERT_TRUE(decodeControllerVersion(payload, version).ok());
  EXPECT_EQ(version.major, 5u);
  EXPECT_EQ(version.minor, 23u);
  EXPECT_EQ(version.bugfix, 1u);
  EXPECT_EQ(version.build, 0x01020304u);
  EXPECT_EQ(version.toString(), "5.23.1.16909060");
  payload.pop_back();
  EXPECT_FALSE(decodeControllerVersion(payload, version).ok());
}

TEST(RtdeAnswers, SetupAnswerIsTheRecipeIdThenTheTypes)
{
  SetupAnswer answer;
  ASSERT_TRUE(decodeSetupAnswer(concat({ 7 }, text("DOUBLE,VECTOR6D,NOT_FOUND")), answer).ok());
  EXPECT_EQ(answer.recipe_id, 7);
  EXPECT_EQ(answer.types, (std::vector<std::string>{ "DOUBLE", "VECTOR6D", "NOT_FOUND" }));
  ASSERT_TRUE(decodeSetupAnswer({ 0 }, answer).ok());
  EXPECT_EQ(answer.recipe_id, 0);
  EXPECT_EQ(answer.types, (std::vector<std::string>{ "" }));
  EXPECT_FALSE(decodeSetupAnswer({}, answer).ok());
}

TEST(RtdeAnswers, TextMessageHoldsMessageSourceAndLevel)
{
  Bytes payload{ 5 };
  payload = concat(payload, text("hello"));
  payload.push_back(3);
  payload = concat(payload, text("src"));
  payload.push_back(2);
  TextMessage message;
  ASSERT_TRUE(decodeTextMessage(payload, message).ok());
  EXPECT_EQ(message.message, "hello");
  EXPECT_EQ(message.source, "src");
  EXPECT_EQ(message.level, 2);
  EXPECT_EQ(textMessageLevelName(message.level), "WARNING");
  EXPECT_EQ(textMessageLevelName(0), "EXCEPTION");
  EXPECT_EQ(textMessageLevelName(9), "UNKNOWN(9)");

  payload.push_back(0);
  EXPECT_FALSE(decodeTextMessage(payload, message).ok()) << "a byte beyond the level";
  payload.resize(payload.size() - 2);
  EXPECT_FALSE(decodeTextMessage(payload, message).ok()) << "no level";
  EXPECT_FALSE(decodeTextMessage({ 9, 'a' }, message).ok()) << "a message shorter than its length";
  EXPECT_EQ(message.message, "hello") << "a failed decode leaves the message alone";
}

TEST(RtdeVariables, NamesAndTypesAreTheGuides)
{
  EXPECT_STREQ(describe(OutputVariable::TIMESTAMP).name, "timestamp");
  EXPECT_EQ(describe(OutputVariable::TIMESTAMP).type, DataType::DOUBLE);
  EXPECT_STREQ(describe(OutputVariable::ACTUAL_TCP_POSE).name, "actual_TCP_pose");
  EXPECT_EQ(describe(OutputVariable::ACTUAL_DIGITAL_INPUT_BITS).type, DataType::UINT64);
  EXPECT_EQ(describe(OutputVariable::ROBOT_MODE).type, DataType::INT32);
  EXPECT_EQ(describe(OutputVariable::JOINT_MODE).type, DataType::VECTOR6INT32);
  EXPECT_EQ(describe(OutputVariable::RUNTIME_STATE).type, DataType::UINT32);
  EXPECT_EQ(describe(OutputVariable::SAFETY_STATUS_BITS).type, DataType::UINT32);
  for (std::size_t i = 0; i < OUTPUT_VARIABLE_COUNT; ++i)
  {
    const auto variable = static_cast<OutputVariable>(i);
    EXPECT_EQ(outputVariableFromName(describe(variable).name), variable) << describe(variable).name;
  }
  EXPECT_FALSE(outputVariableFromName("actual_tcp_pose")) << "names are case-sensitive";
  EXPECT_EQ(defaultOutputRecipe().size(), OUTPUT_VARIABLE_COUNT);
}

TEST(RtdeVariables, TypeNamesAndSizes)
{
  const std::vector<std::pair<const char*, std::size_t>> expected{
    { "BOOL", 1 },   { "UINT8", 1 },     { "UINT32", 4 },    { "UINT64", 8 },        { "INT32", 4 },
    { "DOUBLE", 8 }, { "VECTOR3D", 24 }, { "VECTOR6D", 48 }, { "VECTOR6INT32", 24 }, { "VECTOR6UINT32", 24 },
  };
  for (const auto& [name, size] : expected)
  {
    const auto type = dataTypeFromName(name);
    ASSERT_TRUE(type) << name;
    EXPECT_STREQ(toString(*type), name);
    EXPECT_EQ(wireSize(*type), size) << name;
  }
  EXPECT_FALSE(dataTypeFromName("NOT_FOUND"));
  EXPECT_FALSE(dataTypeFromName("IN_USE"));
}

TEST(RtdeVariables, ModeNames)
{
  EXPECT_EQ(robotModeName(-1), "NO_CONTROLLER");
  EXPECT_EQ(robotModeName(7), "RUNNING");
  EXPECT_EQ(robotModeName(9), "UNKNOWN(9)");
  EXPECT_EQ(safetyModeName(1), "NORMAL");
  EXPECT_EQ(safetyModeName(3), "PROTECTIVE_STOP");
  EXPECT_EQ(safetyModeName(22), "SAFETY_API_SAFEGUARD_STOP");
  EXPECT_EQ(safetyModeName(21), "UNKNOWN(21)");
  EXPECT_EQ(safetyModeName(0), "UNKNOWN(0)");
  EXPECT_TRUE(safetyModeAllowsMotion(1));
  EXPECT_TRUE(safetyModeAllowsMotion(2));
  EXPECT_FALSE(safetyModeAllowsMotion(3));
  EXPECT_FALSE(safetyModeAllowsMotion(7));
  EXPECT_EQ(runtimeStateName(2), "PLAYING");
  EXPECT_EQ(runtimeStateName(4), "PAUSED");
  EXPECT_EQ(runtimeStateName(6), "UNKNOWN(6)");
}

TEST(RtdeSetup, AnAnswerWithTheGuidesTypesIsAccepted)
{
  const std::vector<OutputVariable> recipe{ OutputVariable::TIMESTAMP, OutputVariable::ACTUAL_Q,
                                            OutputVariable::ROBOT_MODE };
  EXPECT_TRUE(checkSetupAnswer(recipe, SetupAnswer{ 1, { "DOUBLE", "VECTOR6D", "INT32" } }).ok());
}

TEST(RtdeSetup, EveryMismatchIsNamed)
{
  const std::vector<OutputVariable> recipe{ OutputVariable::TIMESTAMP, OutputVariable::ACTUAL_Q,
                                            OutputVariable::SAFETY_STATUS };
  const auto status = checkSetupAnswer(recipe, SetupAnswer{ 1, { "DOUBLE", "VECTOR3D", "NOT_FOUND" } });
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("actual_q: VECTOR3D instead of VECTOR6D"), std::string::npos) << status.reason();
  EXPECT_NE(status.reason().find("safety_status: NOT_FOUND"), std::string::npos) << status.reason();
  EXPECT_EQ(status.reason().find("timestamp"), std::string::npos) << status.reason();

  const auto counted = checkSetupAnswer(recipe, SetupAnswer{ 1, { "DOUBLE", "VECTOR6D" } });
  ASSERT_FALSE(counted.ok());
  EXPECT_NE(counted.reason().find("2 types for 3 variables"), std::string::npos) << counted.reason();

  const auto id = checkSetupAnswer(recipe, SetupAnswer{ 0, { "DOUBLE", "VECTOR6D", "INT32" } });
  ASSERT_FALSE(id.ok());
  EXPECT_NE(id.reason().find("id 0"), std::string::npos) << id.reason();
}

TEST(RtdeDataPackage, EveryVariableDecodesFromItsPlace)
{
  const std::vector<OutputVariable> recipe = defaultOutputRecipe();
  Bytes payload{ 3 };  // the recipe id
  // Each variable gets values derived from its index, so a variable read from another's place shows.
  for (std::size_t i = 0; i < recipe.size(); ++i)
  {
    const DataType type = describe(recipe[i]).type;
    switch (type)
    {
      case DataType::DOUBLE:
        putDouble(payload, 100.0 * i + 0.5);
        break;
      case DataType::VECTOR6D:
        for (int j = 0; j < 6; ++j)
        {
          putDouble(payload, 100.0 * i + j);
        }
        break;
      case DataType::UINT64:
        putBigEndian(payload, 0x0100000000000000ull * i + 7, 8);
        break;
      case DataType::INT32:
        putBigEndian(payload, static_cast<uint32_t>(-static_cast<int32_t>(i)), 4);
        break;
      case DataType::UINT32:
        putBigEndian(payload, 0x80000000u + i, 4);
        break;
      case DataType::VECTOR6INT32:
        for (int j = 0; j < 6; ++j)
        {
          putBigEndian(payload, static_cast<uint32_t>(-static_cast<int32_t>(10 * i + j)), 4);
        }
        break;
      default:
        FAIL() << "no test value for " << toString(type);
    }
  }
  ASSERT_EQ(payload.size(), dataPackagePayloadBytes(recipe));
  RobotState state;
  ASSERT_TRUE(decodeDataPackage(payload, 3, recipe, state).ok());

  const auto index = [](OutputVariable variable) { return static_cast<double>(static_cast<int>(variable)); };
  const auto expectVector = [&](const Vector6& values, OutputVariable variable) {
    for (int j = 0; j < 6; ++j)
    {
      EXPECT_EQ(values[j], 100.0 * index(variable) + j) << describe(variable).name << "[" << j << "]";
    }
  };
  EXPECT_EQ(state.timestamp, 100.0 * index(OutputVariable::TIMESTAMP) + 0.5);
  expectVector(state.target_q, OutputVariable::TARGET_Q);
  expectVector(state.target_qd, OutputVariable::TARGET_QD);
  expectVector(state.target_qdd, OutputVariable::TARGET_QDD);
  expectVector(state.target_current, OutputVariable::TARGET_CURRENT);
  expectVector(state.target_moment, OutputVariable::TARGET_MOMENT);
  expectVector(state.actual_q, OutputVariable::ACTUAL_Q);
  expectVector(state.actual_qd, OutputVariable::ACTUAL_QD);
  expectVector(state.actual_current, OutputVariable::ACTUAL_CURRENT);
  expectVector(state.actual_tcp_pose, OutputVariable::ACTUAL_TCP_POSE);
  expectVector(state.actual_tcp_speed, OutputVariable::ACTUAL_TCP_SPEED);
  expectVector(state.actual_tcp_force, OutputVariable::ACTUAL_TCP_FORCE);
  expectVector(state.target_tcp_pose, OutputVariable::TARGET_TCP_POSE);
  expectVector(state.target_tcp_speed, OutputVariable::TARGET_TCP_SPEED);
  expectVector(state.joint_temperatures, OutputVariable::JOINT_TEMPERATURES);
  EXPECT_EQ(state.actual_digital_input_bits, 0x0100000000000000ull * 14 + 7);
  EXPECT_EQ(state.actual_digital_output_bits, 0x0100000000000000ull * 15 + 7);
  EXPECT_EQ(state.robot_mode, -17);
  for (int j = 0; j < 6; ++j)
  {
    EXPECT_EQ(state.joint_mode[j], -(10 * 18 + j));
  }
  EXPECT_EQ(state.safety_mode, -19);
  EXPECT_EQ(state.safety_status, -20);
  EXPECT_EQ(state.speed_scaling, 2100.5);
  EXPECT_EQ(state.target_speed_fraction, 2200.5);
  EXPECT_EQ(state.runtime_state, 0x80000000u + 23);
  EXPECT_EQ(state.robot_status_bits, 0x80000000u + 24);
  EXPECT_EQ(state.safety_status_bits, 0x80000000u + 25);
  for (const OutputVariable variable : recipe)
  {
    EXPECT_TRUE(state.has(variable)) << describe(variable).name;
  }
}

TEST(RtdeDataPackage, ARecipeInAnyOrderDecodesAndMarksOnlyItsVariables)
{
  const std::vector<OutputVariable> recipe{ OutputVariable::SPEED_SCALING, OutputVariable::TIMESTAMP };
  Bytes payload{ 1 };
  putDouble(payload, 0.5);
  putDouble(payload, 12.25);
  RobotState state;
  ASSERT_TRUE(decodeDataPackage(payload, 1, recipe, state).ok());
  EXPECT_EQ(state.speed_scaling, 0.5);
  EXPECT_EQ(state.timestamp, 12.25);
  EXPECT_TRUE(state.has(OutputVariable::SPEED_SCALING));
  EXPECT_FALSE(state.has(OutputVariable::ACTUAL_Q));
}

TEST(RtdeDataPackage, AWrongSizeOrRecipeIdIsRefusedAndChangesNothing)
{
  const std::vector<OutputVariable> recipe{ OutputVariable::TIMESTAMP };
  RobotState state;
  state.timestamp = 42.0;
  Bytes payload{ 1 };
  putDouble(payload, 1.0);
  const auto wrong_id = decodeDataPackage(payload, 2, recipe, state);
  EXPECT_FALSE(wrong_id.ok());
  EXPECT_NE(wrong_id.reason().find("recipe 1, not 2"), std::string::npos) << wrong_id.reason();
  payload.push_back(0);
  const auto too_long = decodeDataPackage(payload, 1, recipe, state);
  EXPECT_FALSE(too_long.ok());
  EXPECT_NE(too_long.reason().find("10 bytes, not 9"), std::string::npos) << too_long.reason();
  payload.resize(5);
  EXPECT_FALSE(decodeDataPackage(payload, 1, recipe, state).ok());
  EXPECT_EQ(state.timestamp, 42.0);
}

TEST(RtdePackageReader, PackagesSplitAnywhereComeOutWhole)
{
  Bytes stream = concat(encodeStart(), encodeRequestProtocolVersion(2));
  Bytes data{ 0x00, 0x0C, 'U', 1 };
  putDouble(data, 3.5);
  stream = concat(stream, data);
  for (std::size_t chunk = 1; chunk <= stream.size(); ++chunk)
  {
    PackageReader reader;
    std::vector<Package> packages;
    for (std::size_t offset = 0; offset < stream.size(); offset += chunk)
    {
      const std::size_t size = std::min(chunk, stream.size() - offset);
      ASSERT_TRUE(reader.feed(stream.data() + offset, size, [&](const Package& p) { packages.push_back(p); }));
    }
    ASSERT_EQ(packages.size(), 3u) << "chunk " << chunk;
    EXPECT_EQ(packages[0].type, 'S');
    EXPECT_TRUE(packages[0].payload.empty());
    EXPECT_EQ(packages[1].type, 'V');
    EXPECT_EQ(packages[1].payload, (Bytes{ 0, 2 }));
    EXPECT_EQ(packages[2].type, 'U');
    EXPECT_EQ(packages[2].payload, Bytes(data.begin() + 3, data.end()));
    EXPECT_EQ(reader.pendingBytes(), 0u);
  }
}

TEST(RtdePackageReader, ASizeBelowTheHeaderBreaksTheStreamUntilReset)
{
  PackageReader reader;
  int packages = 0;
  const Bytes broken{ 0x00, 0x02, 'U', 0x00, 0x03, 'S' };
  EXPECT_FALSE(reader.feed(broken.data(), broken.size(), [&](const Package&) { ++packages; }));
  EXPECT_NE(reader.error().find("size of 2"), std::string::npos) << reader.error();
  const Bytes start = encodeStart();
  EXPECT_FALSE(reader.feed(start.data(), start.size(), [&](const Package&) { ++packages; }));
  EXPECT_EQ(packages, 0);
  reader.reset();
  EXPECT_TRUE(reader.error().empty());
  EXPECT_TRUE(reader.feed(start.data(), start.size(), [&](const Package&) { ++packages; }));
  EXPECT_EQ(packages, 1);
}

TEST(RtdePackageTypes, TheGuidesLetters)
{
  EXPECT_EQ(static_cast<int>(PackageType::REQUEST_PROTOCOL_VERSION), 86);
  EXPECT_EQ(static_cast<int>(PackageType::GET_URCONTROL_VERSION), 118);
  EXPECT_EQ(static_cast<int>(PackageType::TEXT_MESSAGE), 77);
  EXPECT_EQ(static_cast<int>(PackageType::DATA_PACKAGE), 85);
  EXPECT_EQ(static_cast<int>(PackageType::CONTROL_PACKAGE_SETUP_OUTPUTS), 79);
  EXPECT_EQ(static_cast<int>(PackageType::CONTROL_PACKAGE_SETUP_INPUTS), 73);
  EXPECT_EQ(static_cast<int>(PackageType::CONTROL_PACKAGE_START), 83);
  EXPECT_EQ(static_cast<int>(PackageType::CONTROL_PACKAGE_PAUSE), 80);
  EXPECT_TRUE(isPackageType('U'));
  EXPECT_FALSE(isPackageType('X'));
  EXPECT_STREQ(toString(static_cast<PackageType>('X')), "UNKNOWN");
}

TEST(RtdeRobotState, TheSpeedScalingFactorIsTheLimiterTimesTheSliderUnlessPausedOrStopped)
{
  RobotState state;
  for (auto variable :
       { OutputVariable::SPEED_SCALING, OutputVariable::TARGET_SPEED_FRACTION, OutputVariable::RUNTIME_STATE })
  {
    state.present |= 1u << static_cast<unsigned>(variable);
  }
  state.runtime_state = static_cast<uint32_t>(RuntimeState::PLAYING);
  state.speed_scaling = 1.0;
  state.target_speed_fraction = 0.5;
  EXPECT_EQ(speedScalingFactor(state), 0.5);
  state.speed_scaling = 0.8;
  EXPECT_DOUBLE_EQ(speedScalingFactor(state), 0.4);
  // Paused or stopped: no progress, whatever the controller's speed_scaling says.
  for (auto runtime : { RuntimeState::PAUSED, RuntimeState::STOPPED })
  {
    state.runtime_state = static_cast<uint32_t>(runtime);
    EXPECT_EQ(speedScalingFactor(state), 0.0) << state.runtime_state;
  }
  // Pausing and resuming: the arm still moves along its path, at the controller's scaling.
  for (auto runtime : { RuntimeState::PAUSING, RuntimeState::RESUMING })
  {
    state.runtime_state = static_cast<uint32_t>(runtime);
    EXPECT_DOUBLE_EQ(speedScalingFactor(state), 0.4) << state.runtime_state;
  }
  // Variables the recipe lacks count as 1.
  state.present = 1u << static_cast<unsigned>(OutputVariable::TARGET_SPEED_FRACTION);
  EXPECT_EQ(speedScalingFactor(state), 0.5);
}
