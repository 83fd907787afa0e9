// Tests of the script command socket: each command's 28 fields on the wire, every refusal, which robots run which
// command, and the tool contact results coming back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "result_socket_test.h"
#include "ur_reverse_interface/core/protocol/result_stream_reader.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double INF = std::numeric_limits<double>::infinity();

/// The 28 fields of a command as the test expects them: @p leading, then zeros.
std::vector<uint8_t> command(std::initializer_list<int64_t> leading)
{
  std::vector<int64_t> fields(leading);
  fields.resize(SCRIPT_COMMAND_FIELDS, 0);
  std::vector<uint8_t> bytes;
  for (const int64_t field : fields)
  {
    const std::vector<uint8_t> one = bigEndian({ field });
    bytes.insert(bytes.end(), one.begin(), one.end());
  }
  return bytes;
}

std::optional<SoftwareVersion> version(const std::string& text)
{
  SoftwareVersion parsed;
  EXPECT_TRUE(SoftwareVersion::parse(text, parsed).ok()) << text;
  return parsed;
}

class ScriptCommandInterfaceTest
  : public ResultSocketTest<ScriptCommandInterface, ScriptCommandInterfaceConfig, ToolContactResult>
{
protected:
  void SetUp() override
  {
    ScriptCommandInterfaceConfig config;
    config.robot_software_version = "5.25.1";
    start(config);
  }

  std::vector<uint8_t> readCommand(RobotSocket& robot)
  {
    std::vector<uint8_t> bytes(SCRIPT_COMMAND_BYTES);
    const ReadResult result = robot.readExact(bytes.data(), bytes.size(), EVENT_TIMEOUT);
    EXPECT_EQ(result, ReadResult::OK) << toString(result);
    return bytes;
  }

  /// Nothing more arrives at @p robot within a moment.
  static bool nothingMore(RobotSocket& robot)
  {
    return !robot.waitReadable(100ms);
  }
};

TEST_F(ScriptCommandInterfaceTest, SendsEachCommandFieldByField)
{
  RobotSocket robot;
  connectRobot(robot);

  ASSERT_TRUE(interface_->zeroFtSensor().ok());
  EXPECT_EQ(readCommand(robot), command({ 0 }));

  // 1.2345675 kg: to the nearest millionth, half away from zero.
  ASSERT_TRUE(interface_->setPayload(1.2345675, { 0.01, -0.02, 0.0000005 }).ok());
  EXPECT_EQ(readCommand(robot), command({ 1, 1234568, 10000, -20000, 1 }));

  ASSERT_TRUE(interface_->setToolVoltage(24).ok());
  EXPECT_EQ(readCommand(robot), command({ 2, 24000000 }));
  ASSERT_TRUE(interface_->setToolVoltage(0).ok());
  EXPECT_EQ(readCommand(robot), command({ 2, 0 }));

  ForceModeParameters force;
  force.task_frame = { 0.1, 0.2, 0.3, 0.0, 3.14159265, -1.5 };
  force.selection = { 0, 0, 1, 0, 0, 0 };
  force.wrench = { 0, 0, -10.5, 0, 0, 0.25 };
  force.type = ForceModeType::POINT;
  force.limits = { 0.1, 0.1, 0.15, 0.17, 0.17, 0.17 };
  force.damping = 0.5;
  force.gain_scaling = 1.5;
  ASSERT_TRUE(interface_->startForceMode(force).ok());
  EXPECT_EQ(readCommand(robot),
            command({ 3,      100000, 200000, 300000, 0,      3141593,   -1500000, 0,      0,      1000000,
                      0,      0,      0,      0,      0,      -10500000, 0,        0,      250000, 1000000,
                      100000, 100000, 150000, 170000, 170000, 170000,    500000,   1500000 }));
  force.gain_scaling.reset();
  force.type = ForceModeType::MOTION;
  ASSERT_TRUE(interface_->startForceMode(force).ok());
  const std::vector<uint8_t> without_gain = readCommand(robot);
  EXPECT_EQ(std::vector<uint8_t>(without_gain.begin() + 19 * 4, without_gain.begin() + 20 * 4), bigEndian({ 3000000 }));
  EXPECT_EQ(std::vector<uint8_t>(without_gain.end() - 4, without_gain.end()), bigEndian({ 1000000 }))
      << "unset gain scaling goes as 1";

  ASSERT_TRUE(interface_->endForceMode().ok());
  EXPECT_EQ(readCommand(robot), command({ 4 }));
  ASSERT_TRUE(interface_->startToolContact().ok());
  EXPECT_EQ(readCommand(robot), command({ 5 }));
  ASSERT_TRUE(interface_->endToolContact().ok());
  EXPECT_EQ(readCommand(robot), command({ 6 }));

  ASSERT_TRUE(interface_->setFrictionCompensation(true).ok());
  EXPECT_EQ(readCommand(robot), command({ 7, 1 })) << "the flag is not scaled";
  ASSERT_TRUE(interface_->setFrictionCompensation(false).ok());
  EXPECT_EQ(readCommand(robot), command({ 7, 0 }));

  FtRtdeInput sensor;
  sensor.enabled = true;
  sensor.sensor_mass = 0.3;
  sensor.sensor_measuring_offset = { 0, 0, 0.045 };
  sensor.sensor_center_of_gravity = { 0.001, -0.002, 0.02 };
  ASSERT_TRUE(interface_->ftRtdeInputEnable(sensor).ok());
  EXPECT_EQ(readCommand(robot), command({ 8, 1, 300000, 0, 0, 45000, 1000, -2000, 20000 }));

  ASSERT_TRUE(interface_->setGravity({ 0, 0, 9.82 }).ok());
  EXPECT_EQ(readCommand(robot), command({ 9, 0, 0, 9820000 }));

  ASSERT_TRUE(interface_->setTcpOffset({ 0, 0, 0.15, 0, 0, -1.5707963 }).ok());
  EXPECT_EQ(readCommand(robot), command({ 10, 0, 0, 150000, 0, 0, -1570796 }));

  ASSERT_TRUE(interface_->setFrictionScales({ 0.9, 0.9, 0.8, 0.9, 0.9, 0.9 }, { 0.8, 0.8, 0.7, 0.8, 0.8, 1 }).ok());
  EXPECT_EQ(readCommand(robot), command({ 11, 900000, 900000, 800000, 900000, 900000, 900000, 800000, 800000, 700000,
                                          800000, 800000, 1000000 }));

  TargetPayload payload;
  payload.mass = 2.5;
  payload.center_of_gravity = { 0, 0.01, 0.05 };
  payload.inertia = { 0.01, 0.02, 0.03, -0.001, 0, 0.0005 };
  payload.transition_time = 0.5;
  ASSERT_TRUE(interface_->setTargetPayload(payload).ok());
  EXPECT_EQ(readCommand(robot), command({ 12, 2500000, 0, 10000, 50000, 10000, 20000, 30000, -1000, 0, 500, 500000 }));

  EXPECT_TRUE(nothingMore(robot));
  const ScriptCommandInterfaceStatistics statistics = interface_->statistics();
  EXPECT_EQ(statistics.commands_sent, 16u);
  EXPECT_EQ(statistics.refused_commands, 0u);
  EXPECT_EQ(statistics.server.bytes_sent, 16u * SCRIPT_COMMAND_BYTES);
}

TEST_F(ScriptCommandInterfaceTest, RefusesInvalidArgumentsWithTheReasonAndSendsNothing)
{
  RobotSocket robot;
  connectRobot(robot);
  struct Case
  {
    Status status;
    std::string reason;
  };
  ForceModeParameters force;
  force.limits = { 0.1, 0.1, 0.1, 0.1, 0.1, 0.1 };
  const auto forceWith = [&](auto change) {
    ForceModeParameters changed = force;
    change(changed);
    return interface_->startForceMode(changed);
  };
  TargetPayload payload;
  const auto payloadWith = [&](auto change) {
    TargetPayload changed = payload;
    change(changed);
    return interface_->setTargetPayload(changed);
  };
  FtRtdeInput sensor;
  const std::vector<Case> cases = {
    { interface_->setPayload(-0.1, { 0, 0, 0 }), "payload mass = -0.1 is negative" },
    { interface_->setPayload(NaN, { 0, 0, 0 }), "payload mass is NaN" },
    { interface_->setPayload(1.0, { 0, INF, 0 }), "payload center of gravity 1 is +infinite" },
    { interface_->setPayload(1.0, { 0, 0, 2200.0 }), "payload center of gravity 2 = 2200 does not fit" },
    { interface_->setToolVoltage(5), "tool voltage 5 V: the tool supplies 0, 12 or 24 V" },
    { interface_->setToolVoltage(-12), "tool voltage -12 V" },
    { forceWith([](ForceModeParameters& f) { f.selection[3] = 2; }), "force mode selection 3 = 2" },
    { forceWith([](ForceModeParameters& f) { f.selection[0] = -1; }), "force mode selection 0 = -1" },
    { forceWith([](ForceModeParameters& f) { f.type = static_cast<ForceModeType>(4); }), "force mode type 4" },
    { forceWith([](ForceModeParameters& f) { f.type = static_cast<ForceModeType>(0); }), "force mode type 0" },
    { forceWith([](ForceModeParameters& f) { f.damping = 1.01; }), "force mode damping = 1.01 is outside [0, 1]" },
    { forceWith([](ForceModeParameters& f) { f.damping = -0.1; }), "force mode damping = -0.1 is outside [0, 1]" },
    { forceWith([](ForceModeParameters& f) { f.damping = NaN; }), "force mode damping = nan is outside [0, 1]" },
    { forceWith([](ForceModeParameters& f) { f.gain_scaling = 2.5; }),
      "force mode gain scaling = 2.5 is outside [0, 2]" },
    { forceWith([](ForceModeParameters& f) { f.limits[5] = -0.1; }), "force mode limit 5 = -0.1 is negative" },
    { forceWith([](ForceModeParameters& f) { f.wrench[2] = NaN; }), "force mode wrench 2 is NaN" },
    { forceWith([](ForceModeParameters& f) { f.task_frame[4] = -INF; }), "force mode task frame 4 is -infinite" },
    { interface_->setGravity({ 0, NaN, 9.82 }), "gravity 1 is NaN" },
    { interface_->setTcpOffset({ 0, 0, 0, 0, 0, INF }), "TCP offset 5 is +infinite" },
    { interface_->setFrictionScales({ 0, 0, 1.5, 0, 0, 0 }, {}), "viscous friction scale 2 = 1.5 is outside [0, 1]" },
    { interface_->setFrictionScales({}, { 0, 0, 0, 0, -0.5, 0 }), "Coulomb friction scale 4 = -0.5 is outside" },
    { payloadWith([](TargetPayload& p) { p.mass = -1.0; }), "payload mass = -1 is negative" },
    { payloadWith([](TargetPayload& p) { p.inertia[4] = NaN; }), "payload inertia 4 is NaN" },
    { payloadWith([](TargetPayload& p) { p.inertia[1] = -0.01; }),
      "payload inertia Iyy [kg*m^2] = -0.01 is outside [0, 133]" },
    { payloadWith([](TargetPayload& p) { p.inertia[5] = -133.5; }),
      "payload inertia Iyz [kg*m^2] = -133.5 is outside [-133, 133]" },
    { payloadWith([](TargetPayload& p) { p.transition_time = -0.5; }), "payload transition time = -0.5 is negative" },
    { payloadWith([](TargetPayload& p) { p.transition_time = 3000.0; }),
      "payload transition time = 3000 does not fit" },
    { [&] {
       FtRtdeInput s = sensor;
       s.sensor_mass = -0.2;
       return interface_->ftRtdeInputEnable(s);
     }(),
      "force/torque sensor mass = -0.2 is negative" },
    { [&] {
       FtRtdeInput s = sensor;
       s.sensor_center_of_gravity[2] = NaN;
       return interface_->ftRtdeInputEnable(s);
     }(),
      "force/torque sensor center of gravity 2 is NaN" },
  };
  for (const Case& c : cases)
  {
    EXPECT_FALSE(c.status.ok()) << c.reason;
    EXPECT_NE(c.status.reason().find(c.reason), std::string::npos) << c.status.reason() << " lacks: " << c.reason;
  }
  // The log has the first refusal at once; the repeats within a second are counted in its next line.
  EXPECT_TRUE(log_.contains("refused SET_PAYLOAD: payload mass = -0.1 is negative; nothing was sent")) << log_.all();
  EXPECT_TRUE(nothingMore(robot));
  EXPECT_EQ(interface_->statistics().refused_commands, cases.size());
  EXPECT_EQ(interface_->statistics().commands_sent, 0u);
  EXPECT_EQ(interface_->statistics().server.bytes_sent, 0u);
}

TEST(ScriptCommandSupport, EachRobotGetsOnlyWhatItsPolyScopeRuns)
{
  const std::optional<SoftwareVersion> unknown;
  const auto cb3 = version("3.15.7");
  const auto old_e = version("5.9.4");
  const auto e_5_10 = version("5.10.0");
  const auto e_5_22 = version("5.22.3.1234");
  const auto e_5_23 = version("5.23.0");
  struct Case
  {
    ScriptCommand command;
    bool uses_gain_scaling;
    std::optional<SoftwareVersion> version;
    bool supported;
  };
  const std::vector<Case> cases = {
    { ScriptCommand::SET_PAYLOAD, false, unknown, true },
    { ScriptCommand::SET_PAYLOAD, false, cb3, true },
    { ScriptCommand::ZERO_FTSENSOR, false, unknown, true },
    { ScriptCommand::SET_TOOL_VOLTAGE, false, cb3, true },
    { ScriptCommand::SET_GRAVITY, false, unknown, true },
    { ScriptCommand::SET_TCP_OFFSET, false, unknown, true },
    { ScriptCommand::START_TOOL_CONTACT, false, unknown, true },
    { ScriptCommand::END_TOOL_CONTACT, false, cb3, true },
    { ScriptCommand::END_FORCE_MODE, false, unknown, true },
    { ScriptCommand::START_FORCE_MODE, false, unknown, true },
    { ScriptCommand::START_FORCE_MODE, false, cb3, true },
    { ScriptCommand::START_FORCE_MODE, true, cb3, false },
    { ScriptCommand::START_FORCE_MODE, true, unknown, false },
    { ScriptCommand::START_FORCE_MODE, true, old_e, true },
    { ScriptCommand::FT_RTDE_INPUT_ENABLE, false, unknown, false },
    { ScriptCommand::FT_RTDE_INPUT_ENABLE, false, version("3.14.0"), false },
    { ScriptCommand::FT_RTDE_INPUT_ENABLE, false, version("3.14.1"), true },
    { ScriptCommand::FT_RTDE_INPUT_ENABLE, false, version("5.9.0"), false },
    { ScriptCommand::FT_RTDE_INPUT_ENABLE, false, version("5.9.1"), true },
    { ScriptCommand::SET_TARGET_PAYLOAD, false, unknown, false },
    { ScriptCommand::SET_TARGET_PAYLOAD, false, cb3, false },
    { ScriptCommand::SET_TARGET_PAYLOAD, false, old_e, false },
    { ScriptCommand::SET_TARGET_PAYLOAD, false, e_5_10, true },
    { ScriptCommand::SET_FRICTION_COMPENSATION, false, unknown, false },
    { ScriptCommand::SET_FRICTION_COMPENSATION, false, e_5_22, false },
    { ScriptCommand::SET_FRICTION_COMPENSATION, false, e_5_23, true },
    { ScriptCommand::SET_FRICTION_SCALES, false, cb3, false },
    // The scales are direct_torque's viscous_scale and coulomb_scale, which 5.23 to 5.25.0 do not have.
    { ScriptCommand::SET_FRICTION_SCALES, false, e_5_23, false },
    { ScriptCommand::SET_FRICTION_SCALES, false, version("5.25.0"), false },
    { ScriptCommand::SET_FRICTION_SCALES, false, version("5.25.1"), true },
  };
  for (const Case& c : cases)
  {
    const Status status = checkScriptCommandSupported(c.command, c.version, c.uses_gain_scaling);
    EXPECT_EQ(status.ok(), c.supported) << toString(c.command) << " on "
                                        << (c.version ? c.version->toString() : std::string("an unknown version"))
                                        << (c.uses_gain_scaling ? " with gain scaling" : "") << ": " << status.reason();
    if (!c.supported && !c.version)
    {
      EXPECT_NE(status.reason().find("robot_software_version is not set"), std::string::npos) << status.reason();
    }
    if (!c.supported && c.version)
    {
      EXPECT_NE(status.reason().find("this robot runs PolyScope " + c.version->toString()), std::string::npos)
          << status.reason();
    }
  }
  EXPECT_FALSE(checkScriptCommandSupported(static_cast<ScriptCommand>(13), e_5_23).ok());
}

TEST_F(ScriptCommandInterfaceTest, ARobotTooOldForACommandGetsNothingAndTheCallerIsToldWhy)
{
  ScriptCommandInterfaceConfig config;
  config.robot_software_version = "3.15.7";
  start(config);
  RobotSocket robot;
  connectRobot(robot);
  TargetPayload payload;
  payload.mass = 1.0;
  const Status refused = interface_->setTargetPayload(payload);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.reason().find("refused SET_TARGET_PAYLOAD"), std::string::npos) << refused.reason();
  EXPECT_NE(refused.reason().find("this robot runs PolyScope 3.15.7"), std::string::npos) << refused.reason();
  ForceModeParameters force;
  force.gain_scaling = 0.5;
  const Status no_gain_scaling = interface_->startForceMode(force);
  ASSERT_FALSE(no_gain_scaling.ok());
  EXPECT_NE(no_gain_scaling.reason().find("force mode gain scaling (force_mode_set_gain_scaling) needs an e-Series"),
            std::string::npos)
      << no_gain_scaling.reason();
  EXPECT_TRUE(nothingMore(robot));
  EXPECT_EQ(interface_->statistics().refused_commands, 2u);

  // What CB3 runs still goes.
  ASSERT_TRUE(interface_->setPayload(1.0, { 0, 0, 0.1 }).ok());
  EXPECT_EQ(readCommand(robot), command({ 1, 1000000, 0, 0, 100000 }));

  config.robot_software_version = "";
  start(config);
  const Status unknown_version = interface_->setFrictionCompensation(true);
  ASSERT_FALSE(unknown_version.ok());
  EXPECT_NE(unknown_version.reason().find("robot_software_version is not set"), std::string::npos)
      << unknown_version.reason();

  config.robot_software_version = "five";
  EXPECT_THROW(start(config), std::invalid_argument);
}

TEST_F(ScriptCommandInterfaceTest, WithoutARobotACommandFailsAndIsNotKeptForTheNextOne)
{
  const Status failed = interface_->setToolVoltage(12);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.reason().find("no robot program is connected"), std::string::npos) << failed.reason();
  EXPECT_EQ(interface_->statistics().failed_commands, 1u);

  RobotSocket robot;
  connectRobot(robot);
  ASSERT_TRUE(interface_->setToolVoltage(24).ok());
  EXPECT_EQ(readCommand(robot), command({ 2, 24000000 })) << "the command given without a robot must not arrive";

  // The same robot reconnects (a restarted program): the new connection gets only what is sent after it.
  RobotSocket again;
  connectRobot(again, 2);  // the old connection's end and the new one: true, false, true
  ASSERT_TRUE(connections_->waitForCount(3));
  ASSERT_TRUE(interface_->zeroFtSensor().ok());
  EXPECT_EQ(readCommand(again), command({ 0 }));
  EXPECT_TRUE(nothingMore(again));
}

TEST_F(ScriptCommandInterfaceTest, CommandsFromSeveralThreadsArriveWholeOneAfterAnother)
{
  RobotSocket robot;
  connectRobot(robot);
  constexpr int THREADS = 4;
  constexpr int COMMANDS = 50;
  std::vector<std::thread> callers;
  for (int t = 0; t < THREADS; ++t)
  {
    callers.emplace_back([this, t] {
      for (int i = 0; i < COMMANDS; ++i)
      {
        // Each thread its own command and values, so that a torn or interleaved command would show.
        EXPECT_TRUE(interface_->setGravity({ static_cast<double>(t), static_cast<double>(i), 9.82 }).ok());
      }
    });
  }
  std::vector<int> next(THREADS, 0);
  for (int received = 0; received < THREADS * COMMANDS; ++received)
  {
    const std::vector<uint8_t> bytes = readCommand(robot);
    ASSERT_EQ(bytes.size(), SCRIPT_COMMAND_BYTES);
    ScriptCommandFields fields;
    decodeFields(bytes.data(), fields.size(), fields.data());
    ASSERT_EQ(fields[0], static_cast<int32_t>(ScriptCommand::SET_GRAVITY)) << "command " << received;
    const int thread = fields[1] / MULT_JOINTSTATE;
    ASSERT_GE(thread, 0);
    ASSERT_LT(thread, THREADS);
    EXPECT_EQ(fields[2], next[thread] * MULT_JOINTSTATE) << "thread " << thread << "'s commands in its order";
    ++next[thread];
    EXPECT_EQ(fields[3], 9820000);
    EXPECT_TRUE(std::all_of(fields.begin() + 4, fields.end(), [](int32_t field) { return field == 0; }));
  }
  for (std::thread& caller : callers)
  {
    caller.join();
  }
  EXPECT_TRUE(nothingMore(robot));
  EXPECT_EQ(interface_->statistics().commands_sent, static_cast<uint64_t>(THREADS * COMMANDS));
}

TEST_F(ScriptCommandInterfaceTest, ToolContactResultsArriveSplitOrCoalescedAndUnknownOnesAreCounted)
{
  RobotSocket robot;
  connectRobot(robot);
  const std::vector<uint8_t> success = bigEndian({ 0 });
  const std::vector<uint8_t> canceled = bigEndian({ 1 });
  ASSERT_TRUE(robot.writeAll(success.data(), 2));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().server.bytes_received >= 2; }));
  ASSERT_TRUE(robot.writeAll(success.data() + 2, 2));
  ASSERT_TRUE(results_->waitForCount(1));

  std::vector<uint8_t> three;
  for (const auto& part : { canceled, bigEndian({ 7 }), success })
  {
    three.insert(three.end(), part.begin(), part.end());
  }
  ASSERT_TRUE(robot.writeAll(three.data(), three.size()));
  ASSERT_TRUE(results_->waitForCount(3));
  EXPECT_EQ(results_->events(),
            (std::vector<ToolContactResult>{ ToolContactResult::SUCCESS, ToolContactResult::CANCELED,
                                             ToolContactResult::SUCCESS }));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().unknown_results == 1; }));
  EXPECT_TRUE(log_.contains("ignoring unknown tool contact result 7")) << log_.all();
  EXPECT_EQ(interface_->statistics().tool_contact_results, 3u);

  // Half a result and then the robot goes: its bytes are discarded with the reason.
  ASSERT_TRUE(robot.writeAll(canceled.data(), 3));
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().server.bytes_received >= 19; }));
  robot.close();
  ASSERT_TRUE(waitUntil([&] { return interface_->statistics().malformed_result_bytes == 3; }));
  EXPECT_TRUE(log_.contains("3 bytes of an incomplete tool contact result: the connection ended")) << log_.all();
  EXPECT_EQ(results_->events().size(), 3u);
}

TEST(ToolContactResultReader, DiscardsAFragmentOlderThanTheWindow)
{
  ToolContactResultReader reader(100ms);
  std::vector<ToolContactResult> results;
  std::vector<int32_t> unknown;
  std::size_t discarded = 0;
  ToolContactResultReader::Events events;
  events.on_result = [&](ToolContactResult result) { results.push_back(result); };
  events.on_unknown = [&](int32_t value) { unknown.push_back(value); };
  events.on_discarded = [&](std::size_t bytes) { discarded += bytes; };
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<uint8_t> canceled = bigEndian({ 1 });
  reader.feed(canceled.data(), 3, t0, events);
  EXPECT_EQ(reader.pendingBytes(), 3u);
  reader.feed(canceled.data(), 4, t0 + 150ms, events);  // too late for the first three: a new message
  EXPECT_EQ(discarded, 3u);
  EXPECT_EQ(results, std::vector<ToolContactResult>{ ToolContactResult::CANCELED });
  const std::vector<uint8_t> failure = bigEndian({ 2 });  // a trajectory result value, no tool contact result
  reader.feed(failure.data(), 4, t0 + 200ms, events);
  EXPECT_EQ(unknown, std::vector<int32_t>{ 2 });
}

TEST(SoftwareVersion, ReadsTwoToFourNumbersAndComparesWithoutTheBuild)
{
  SoftwareVersion parsed;
  ASSERT_TRUE(SoftwareVersion::parse("5.11.4.108123", parsed).ok());
  EXPECT_TRUE(parsed.isESeries());
  EXPECT_TRUE(parsed.atLeast(5, 11, 4));
  EXPECT_FALSE(parsed.atLeast(5, 11, 5));
  EXPECT_EQ(parsed.toString(), "5.11.4.108123");
  ASSERT_TRUE(SoftwareVersion::parse("3.15", parsed).ok());
  EXPECT_TRUE(parsed.isCb3());
  EXPECT_EQ(parsed.toString(), "3.15.0");
  for (const std::string bad : { "", "5", "5.", ".5", "5..1", "5.1.2.3.4", "5.a", "-5.1", "5.1 ", "5.99999999999" })
  {
    const Status status = SoftwareVersion::parse(bad, parsed);
    EXPECT_FALSE(status.ok()) << "'" << bad << "'";
    EXPECT_NE(status.reason().find("is not a PolyScope version"), std::string::npos) << status.reason();
  }
  EXPECT_EQ(parsed.toString(), "3.15.0") << "a failed parse leaves the version as it was";
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
