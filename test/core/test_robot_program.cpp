// Tests of the robot program template: every placeholder is filled, and every protocol constant the script uses
// equals the C++ definition.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <locale>
#include <map>
#include <regex>
#include <sstream>
#include <tuple>
#include <utility>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
RobotProgramSettings exampleSettings()
{
  RobotProgramSettings settings;
  settings.pc_address = "10.0.0.5";
  settings.reverse_port = 50011;
  settings.trajectory_port = 50013;
  settings.script_command_port = 50014;
  settings.servoj_gain = 1000.0;
  settings.servoj_lookahead_time = 0.1;
  settings.step_time = CB3_STEP_TIME;
  return settings;
}

/// Every top-level "NAME = value" line of a program.
std::map<std::string, std::string> assignments(const std::string& program)
{
  std::map<std::string, std::string> values;
  const std::regex assignment(R"(^([A-Z][A-Z0-9_]*) = (.+)$)");
  std::istringstream lines(program);
  std::string line;
  while (std::getline(lines, line))
  {
    std::smatch match;
    if (std::regex_match(line, match, assignment))
    {
      EXPECT_EQ(values.count(match[1]), 0u) << "assigned twice: " << match[1];
      values[match[1]] = match[2];
    }
  }
  return values;
}

TEST(RobotProgram, TheShippedProgramFillsCompletely)
{
  std::string program;
  const Status status = fillRobotProgram(testing_helpers::shippedProgramTemplate(), exampleSettings(), program);
  ASSERT_TRUE(status.ok()) << status.reason();
  EXPECT_EQ(program.find("{{"), std::string::npos);
  EXPECT_EQ(program.find("}}"), std::string::npos);
}

TEST(RobotProgram, EveryPlaceholderIsUsedByTheShippedProgram)
{
  const std::string text = testing_helpers::shippedProgramTemplate();
  for (const auto& placeholder : robotProgramPlaceholders(exampleSettings()))
  {
    EXPECT_NE(text.find("{{" + placeholder.first + "}}"), std::string::npos) << placeholder.first;
  }
}

TEST(RobotProgram, EveryProtocolConstantEqualsTheCppDefinition)
{
  std::string program;
  ASSERT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), exampleSettings(), program).ok());
  const auto values = assignments(program);
  auto expectConstant = [&](const std::string& name, int64_t expected) {
    ASSERT_EQ(values.count(name), 1u) << "the robot program does not define " << name;
    EXPECT_EQ(values.at(name), std::to_string(expected)) << name;
  };

  expectConstant("MULT_JOINTSTATE", 1000000);
  expectConstant("REVERSE_FRAME_FIELDS", 8);
  expectConstant("TRAJECTORY_POINT_FIELDS", 21);
  for (int32_t value = -2; value <= 7; ++value)
  {
    ControlMode mode;
    ASSERT_TRUE(controlModeFromWire(value, mode));
    expectConstant(std::string("MODE_") + toString(mode), value);
  }
  // Each value is the constant named prefix + its name.
  const auto expect_named = [&](const std::string& prefix, auto... values) {
    (expectConstant(prefix + toString(values), static_cast<int32_t>(values)), ...);
  };
  expect_named("TRAJECTORY_", TrajectoryControlMessage::START, TrajectoryControlMessage::CANCEL,
               TrajectoryControlMessage::NOOP);
  expect_named("FREEDRIVE_", FreedriveControlMessage::START, FreedriveControlMessage::STOP,
               FreedriveControlMessage::NOOP);
  expect_named("RESULT_", TrajectoryResult::SUCCESS, TrajectoryResult::CANCELED, TrajectoryResult::FAILURE);
  expect_named("POINT_", TrajectoryPointType::JOINT, TrajectoryPointType::CARTESIAN, TrajectoryPointType::SPLINE);
  expectConstant("SPLINE_CUBIC", static_cast<int32_t>(SplineType::CUBIC));
  expectConstant("SPLINE_QUINTIC", static_cast<int32_t>(SplineType::QUINTIC));
  expectConstant("SCRIPT_COMMAND_FIELDS", 28);
  for (int32_t value = 0; value <= 12; ++value)
  {
    const ScriptCommand command = static_cast<ScriptCommand>(value);
    expectConstant(std::string("COMMAND_") + toString(command), value);
  }
  expectConstant("TOOL_CONTACT_SUCCESS", static_cast<int32_t>(ToolContactResult::SUCCESS));
  expectConstant("TOOL_CONTACT_CANCELED", static_cast<int32_t>(ToolContactResult::CANCELED));
}

TEST(RobotProgram, TheSettingsAreFilledIn)
{
  std::string program;
  ASSERT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), exampleSettings(), program).ok());
  const auto values = assignments(program);
  EXPECT_EQ(values.at("PC_ADDRESS"), "\"10.0.0.5\"");
  EXPECT_EQ(values.at("REVERSE_PORT"), "50011");
  EXPECT_EQ(values.at("TRAJECTORY_PORT"), "50013");
  EXPECT_EQ(values.at("SCRIPT_COMMAND_PORT"), "50014");
  EXPECT_EQ(values.at("SERVOJ_GAIN"), "1000");
  EXPECT_EQ(values.at("SERVOJ_LOOKAHEAD_TIME"), "0.1");
  EXPECT_EQ(values.at("PC_STEP_TIME"), "0.008");
}

TEST(RobotProgram, ThePlaceholderValuesUseShortExactNumbers)
{
  RobotProgramSettings settings = exampleSettings();
  settings.servoj_lookahead_time = 0.03;
  settings.step_time = E_SERIES_STEP_TIME;
  std::string program;
  ASSERT_TRUE(fillRobotProgram("{{SERVOJ_LOOKAHEAD_TIME}} {{STEP_TIME}} {{SERVOJ_GAIN}}", settings, program).ok());
  EXPECT_EQ(program, "0.03 0.002 1000");
}

TEST(RobotProgram, BuiltinsSomeControllersLackAreNamedOnlyWhereTheRobotHasThem)
{
  // A controller refuses a program that names a built-in it does not know, even in a branch that never runs.
  auto program = [](std::chrono::milliseconds step_time, const std::string& version) {
    RobotProgramSettings settings = exampleSettings();
    settings.step_time = step_time;
    settings.robot_software_version = version;
    std::string filled;
    EXPECT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), settings, filled).ok());
    return filled;
  };
  const std::string cb3 = program(CB3_STEP_TIME, "3.15.7");
  EXPECT_EQ(cb3.find("tool_contact("), std::string::npos);
  EXPECT_EQ(cb3.find("force_mode_set_gain_scaling("), std::string::npos);
  EXPECT_EQ(cb3.find("set_target_payload("), std::string::npos);
  EXPECT_NE(cb3.find("toolContactUnavailable(direction="), std::string::npos);

  const std::string e_series_unknown = program(E_SERIES_STEP_TIME, "");
  EXPECT_NE(e_series_unknown.find("tool_contact(direction="), std::string::npos);
  EXPECT_NE(e_series_unknown.find("force_mode_set_gain_scaling("), std::string::npos);
  EXPECT_EQ(e_series_unknown.find("set_target_payload("), std::string::npos) << "5.10 or later only";
  EXPECT_EQ(program(E_SERIES_STEP_TIME, "5.9.4").find("set_target_payload("), std::string::npos);
  EXPECT_NE(program(E_SERIES_STEP_TIME, "5.10.0").find("set_target_payload("), std::string::npos);

  // get_inverse_kin_has_solution from 3.15 / 5.10; a stand-in on older releases and when the release is unknown.
  for (const auto& [step_time, version, has_it] :
       std::vector<std::tuple<std::chrono::milliseconds, std::string, bool>>{ { CB3_STEP_TIME, "3.15.0", true },
                                                                              { E_SERIES_STEP_TIME, "5.10.0", true },
                                                                              { CB3_STEP_TIME, "3.14.3", false },
                                                                              { E_SERIES_STEP_TIME, "5.9.4", false },
                                                                              { E_SERIES_STEP_TIME, "", false },
                                                                              { CB3_STEP_TIME, "", false } })
  {
    const std::string filled = program(step_time, version);
    EXPECT_EQ(filled.find("get_inverse_kin_has_solution(") != std::string::npos, has_it) << "'" << version << "'";
    EXPECT_EQ(filled.find("ikSolutionUnchecked(pose, qnear=") != std::string::npos, !has_it) << "'" << version << "'";
  }
}

TEST(RobotProgram, UnknownAndUnterminatedPlaceholdersAreRefusedWithTheirLine)
{
  std::string program = "untouched";
  Status status = fillRobotProgram("a = 1\nb = {{NO_SUCH_SETTING}}\n", exampleSettings(), program);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("{{NO_SUCH_SETTING}}"), std::string::npos) << status.reason();
  EXPECT_NE(status.reason().find("line 2"), std::string::npos) << status.reason();
  status = fillRobotProgram("x = {{MODE_IDLE}}\ny = {{MODE_SERVOJ\n", exampleSettings(), program);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("unterminated"), std::string::npos) << status.reason();
  EXPECT_EQ(program, "untouched");
}

/// Numbers with a decimal comma and digit grouping, as a locale another driver in the same manager may install.
struct CommaDecimal : std::numpunct<char>
{
  char do_decimal_point() const override
  {
    return ',';
  }
  char do_thousands_sep() const override
  {
    return '.';
  }
  std::string do_grouping() const override
  {
    return "\3";
  }
};

TEST(RobotProgram, NumbersAreFilledInTheirShortestFormWhateverTheLocale)
{
  const std::locale previous = std::locale::global(std::locale(std::locale::classic(), new CommaDecimal));
  const std::string text = "{{SERVOJ_GAIN}} {{SERVOJ_LOOKAHEAD_TIME}} {{SPEEDJ_ACCELERATION}} {{MAX_JOINT_SPEED}}";
  RobotProgramSettings settings = exampleSettings();
  settings.servoj_gain = 2000.0;
  settings.servoj_lookahead_time = 0.1 + 0.2 - 0.2;  // not exactly 0.1: needs all 17 digits
  settings.speedj_acceleration = 0.125;
  settings.max_joint_speed = 3.14159;
  std::string program;
  const Status status = fillRobotProgram(text, settings, program);
  std::locale::global(previous);
  ASSERT_TRUE(status.ok()) << status.reason();
  EXPECT_EQ(program, "2000 0.10000000000000003 0.125 3.14159");
}

TEST(RobotProgram, InvalidSettingsAreRefused)
{
  const std::string text = testing_helpers::shippedProgramTemplate();
  std::string program;
  auto refused = [&](RobotProgramSettings settings, const char* reason_part) {
    const Status status = fillRobotProgram(text, settings, program);
    EXPECT_FALSE(status.ok()) << reason_part;
    EXPECT_NE(status.reason().find(reason_part), std::string::npos) << status.reason();
  };
  // The example settings with the field set to each of the values in turn: each refused, naming the field.
  auto each_refused = [&](double RobotProgramSettings::*field, std::initializer_list<double> values,
                          const char* field_name) {
    for (const double value : values)
    {
      RobotProgramSettings settings = exampleSettings();
      settings.*field = value;
      refused(settings, field_name);
    }
  };
  RobotProgramSettings settings = exampleSettings();
  settings.pc_address.clear();
  refused(settings, "PC address");
  each_refused(&RobotProgramSettings::servoj_gain, { 99.0, 2001.0, std::nan("") }, "servoj_gain");
  each_refused(&RobotProgramSettings::servoj_lookahead_time, { 0.029, 0.201, std::nan("") }, "servoj_lookahead_time");
  settings = exampleSettings();
  settings.reverse_port = 0;
  refused(settings, "ports actually bound");
  settings = exampleSettings();
  settings.script_command_port = 0;
  refused(settings, "script command port 0");
  settings = exampleSettings();
  settings.step_time = std::chrono::milliseconds(0);
  refused(settings, "step_time");

  each_refused(&RobotProgramSettings::speedj_acceleration, { 0.09, 40.1, std::nan("") }, "speedj_acceleration");
  each_refused(&RobotProgramSettings::speedl_acceleration, { 0.04, 10.1, std::nan("") }, "speedl_acceleration");
  each_refused(&RobotProgramSettings::max_joint_speed, { 0.09, 6.31, std::nan("") }, "max_joint_speed");

  settings = exampleSettings();
  settings.servoj_gain = 100.0;
  settings.servoj_lookahead_time = 0.2;
  settings.speedj_acceleration = 40.0;
  settings.speedl_acceleration = 0.05;
  settings.max_joint_speed = 6.3;
  EXPECT_TRUE(fillRobotProgram(text, settings, program).ok()) << "the range ends are allowed";
}

TEST(RobotProgram, VelocityModeAccelerationsAndTheJumpGuardSpeedAreFilledIn)
{
  RobotProgramSettings settings = exampleSettings();
  settings.speedj_acceleration = 2.5;
  settings.speedl_acceleration = 0.75;
  settings.max_joint_speed = 2.09;
  std::string program;
  ASSERT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), settings, program).ok());
  EXPECT_NE(program.find("SPEEDJ_ACCELERATION = 2.5\n"), std::string::npos);
  EXPECT_NE(program.find("SPEEDL_ACCELERATION = 0.75\n"), std::string::npos);
  EXPECT_NE(program.find("MAX_JOINT_SPEED = 2.09\n"), std::string::npos);
  EXPECT_NE(program.find("speedj(cmd_speedj, SPEEDJ_ACCELERATION, steptime)"), std::string::npos);
  EXPECT_NE(program.find("speedl(cmd_twist, SPEEDL_ACCELERATION, steptime)"), std::string::npos);
}

TEST(RobotSoftwareVersion, VersionsTheProgramRunsOnAreAccepted)
{
  for (const char* version : { "3.14.3", "3.15.8", "3.15", "5.9.4", "5.9.4.10323", "5.10", "5.25.1" })
  {
    EXPECT_TRUE(checkRobotSoftwareVersion(version).ok())
        << version << ": " << checkRobotSoftwareVersion(version).reason();
  }
}

TEST(RobotSoftwareVersion, OlderVersionsAreRefusedWithTheMinimum)
{
  const std::vector<std::pair<const char*, const char*>> too_old = {
    { "3.14.2", "3.14.3" }, { "3.7", "3.14.3" }, { "5.9.3", "5.9.4" }, { "5.8.2.10297", "5.9.4" }, { "5.1", "5.9.4" }
  };
  for (const auto& [version, minimum] : too_old)
  {
    const Status status = checkRobotSoftwareVersion(version);
    EXPECT_FALSE(status.ok()) << version;
    EXPECT_NE(status.reason().find("too old"), std::string::npos) << status.reason();
    EXPECT_NE(status.reason().find(minimum), std::string::npos) << status.reason();
  }
}

TEST(RobotSoftwareVersion, OtherGenerationsAndMalformedTextAreRefused)
{
  for (const char* version : { "1.8.0", "4.0.0", "10.7.0" })
  {
    const Status status = checkRobotSoftwareVersion(version);
    EXPECT_FALSE(status.ok()) << version;
    EXPECT_NE(status.reason().find("neither a CB3"), std::string::npos) << status.reason();
  }
  for (const char* version : { "5", "5.x.1", "5..1", "v5.11", "5.11.4.1.2", "5.11 ", "-3.14.3", "" })
  {
    const Status status = checkRobotSoftwareVersion(version);
    EXPECT_FALSE(status.ok()) << "'" << version << "'";
    EXPECT_NE(status.reason().find("not a PolyScope version"), std::string::npos) << status.reason();
  }
}

TEST(RobotSoftwareVersion, AConfiguredVersionIsCheckedWhenTheProgramIsFilled)
{
  RobotProgramSettings settings = exampleSettings();
  std::string program;
  settings.robot_software_version = "5.4.0";
  const Status status = fillRobotProgram(testing_helpers::shippedProgramTemplate(), settings, program);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("5.9.4"), std::string::npos) << status.reason();
  settings.robot_software_version = "5.11.4";
  EXPECT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), settings, program).ok());
  settings.robot_software_version.clear();
  EXPECT_TRUE(fillRobotProgram(testing_helpers::shippedProgramTemplate(), settings, program).ok()) << "not checked";
}

TEST(RobotProgram, AnUnreadableOrEmptyFileIsAClearError)
{
  std::string text = "untouched";
  Status status = loadRobotProgramTemplate("/nonexistent/external_control.urscript", text);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("/nonexistent/external_control.urscript"), std::string::npos) << status.reason();

  char path[] = "/tmp/empty_programXXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  status = loadRobotProgramTemplate(path, text);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("empty"), std::string::npos) << status.reason();
  EXPECT_EQ(text, "untouched");
  std::remove(path);
}

TEST(RobotProgram, WrapsABodyAsAProgram)
{
  EXPECT_EQ(wrapAsProgram("a = 1\n\nb = 2\n"), "def external_control():\n  a = 1\n\n  b = 2\nend\n");
  EXPECT_EQ(wrapAsProgram("x", "prog"), "def prog():\n  x\nend\n");
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
