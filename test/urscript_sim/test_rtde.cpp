// The driver's RTDE client against the simulated controller's RTDE interface: what the robot streams, at which rate,
// and what happens when it stops, goes silent or disappears.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "sim_test_helpers.h"
#include "ur_reverse_interface/core/transport/rtde_client.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

using namespace ur_reverse_interface;
using core::RtdeClient;
using core::RtdeClientConfig;
using core::rtde::OutputVariable;
using core::rtde::RobotState;
using urscript_sim::Controller;
using urscript_sim::ControllerConfig;
using urscript_sim::RobotSnapshot;
using urscript_sim::RtdeServer;
using urscript_sim::RtdeServerConfig;
using urscript_sim::testing_helpers::eventually;

namespace
{
constexpr auto TIMEOUT = urscript_sim::testing_helpers::CELL_TIMEOUT;

/// A simulated robot: a controller whose clock runs in real time and whose RTDE interface it feeds.
class SimulatedRobot
{
public:
  explicit SimulatedRobot(bool cb3 = false, uint32_t minor = 0, uint16_t port = 0)
  {
    ControllerConfig config;
    config.step_time = cb3 ? urscript_sim::CB3_STEP_TIME : urscript_sim::E_SERIES_STEP_TIME;
    RtdeServerConfig server_config;
    server_config.port = port;
    server_config.step_time = config.step_time;
    server_config.version_major = cb3 ? 3 : 5;
    server_config.version_minor = minor > 0 ? minor : (cb3 ? 15 : 23);
    server_ = std::make_unique<RtdeServer>(server_config);
    urscript_sim::ControllerCallbacks callbacks;
    callbacks.on_robot_state = [this](const RobotSnapshot& snapshot) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        positions_by_step_[snapshot.step] = snapshot.arm.positions;
      }
      server_->publish(snapshot);
    };
    controller_ = std::make_unique<Controller>(config, callbacks);
    controller_->runClock();
  }
  ~SimulatedRobot()
  {
    controller_->stop();
  }

  Controller& controller()
  {
    return *controller_;
  }
  RtdeServer& server()
  {
    return *server_;
  }
  /// The joint positions the controller had after step @p step; false when it was not recorded.
  bool positionsAt(uint64_t step, urscript_sim::JointVector& positions)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto found = positions_by_step_.find(step);
    if (found == positions_by_step_.end())
    {
      return false;
    }
    positions = found->second;
    return true;
  }

private:
  std::mutex mutex_;
  std::map<uint64_t, urscript_sim::JointVector> positions_by_step_;
  std::unique_ptr<RtdeServer> server_;
  std::unique_ptr<Controller> controller_;
};

/// What an RtdeClient reports, with waits on it.
class Recorder
{
public:
  RtdeClient::Callbacks callbacks()
  {
    RtdeClient::Callbacks callbacks;
    callbacks.on_state = [this](const RobotState& state) {
      std::lock_guard<std::mutex> lock(mutex_);
      states_.push_back(state);
      changed_.notify_all();
    };
    callbacks.on_text_message = [this](const core::rtde::TextMessage& message) {
      std::lock_guard<std::mutex> lock(mutex_);
      messages_.push_back(message.message);
      changed_.notify_all();
    };
    callbacks.on_streaming = [this](bool streaming, const std::string& reason) {
      std::lock_guard<std::mutex> lock(mutex_);
      events_.push_back(streaming ? "started" : "lost: " + reason);
      changed_.notify_all();
    };
    return callbacks;
  }

  /// Waits until @p done holds over the recorded states, events and messages.
  bool waitFor(const std::function<bool(const std::vector<RobotState>&, const std::vector<std::string>&,
                                        const std::vector<std::string>&)>& done)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, TIMEOUT, [&] { return done(states_, events_, messages_); });
  }
  bool waitForStates(std::size_t count)
  {
    return waitFor([count](const auto& states, const auto&, const auto&) { return states.size() >= count; });
  }
  bool waitForEvents(std::size_t count)
  {
    return waitFor([count](const auto&, const auto& events, const auto&) { return events.size() >= count; });
  }
  std::vector<RobotState> states()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return states_;
  }
  std::vector<std::string> events()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return events_;
  }
  std::vector<std::string> messages()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }
  void clearStates()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    states_.clear();
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<RobotState> states_;
  std::vector<std::string> events_;
  std::vector<std::string> messages_;
};

/// Loads @p program on @p robot's controller and starts it.
void startProgram(SimulatedRobot& robot, const std::string& program)
{
  std::vector<urscript_sim::Diagnostic> diagnostics;
  ASSERT_TRUE(robot.controller().load(program, "test.script", diagnostics));
  ASSERT_TRUE(robot.controller().start());
}

RtdeClientConfig clientConfig(uint16_t port)
{
  RtdeClientConfig config;
  config.robot_ip = "127.0.0.1";
  config.port = port;
  config.reconnect_interval = std::chrono::milliseconds(50);
  config.log_handler = [](core::LogLevel, const std::string&) {};
  return config;
}

/// The steps between consecutive packages, from their timestamps.
std::vector<long> stepsBetween(const std::vector<RobotState>& states, double step_time)
{
  std::vector<long> steps;
  for (std::size_t i = 1; i < states.size(); ++i)
  {
    steps.push_back(std::lround((states[i].timestamp - states[i - 1].timestamp) / step_time));
  }
  return steps;
}
}  // namespace

TEST(RtdeStream, AnESeriesRobotStreamsEveryStepAt500Hz)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(200));
  const auto states = recorder.states();
  for (long steps : stepsBetween(states, urscript_sim::E_SERIES_STEP_TIME))
  {
    ASSERT_EQ(steps, 1) << "a package for every control step, none skipped";
  }
  const RobotState& state = states.back();
  urscript_sim::JointVector positions{};
  ASSERT_TRUE(robot.positionsAt(std::lround(state.timestamp / urscript_sim::E_SERIES_STEP_TIME), positions));
  for (int j = 0; j < 6; ++j)
  {
    EXPECT_EQ(state.actual_q[j], positions[j]) << j;
    EXPECT_EQ(state.target_q[j], positions[j]) << j;
  }
  EXPECT_EQ(state.robot_mode, 7) << "RUNNING";
  EXPECT_EQ(state.safety_mode, 1) << "NORMAL";
  EXPECT_EQ(state.safety_status, 1);
  EXPECT_EQ(state.runtime_state, 1u) << "STOPPED: no program runs";
  EXPECT_EQ(state.speed_scaling, 1.0);
  EXPECT_EQ(state.target_speed_fraction, 1.0);
  EXPECT_EQ(state.robot_status_bits, 1u) << "power on, no program";
  EXPECT_EQ(state.safety_status_bits, 1u) << "normal mode";
  const auto tcp = robot.controller().armState().tcp_pose;
  for (int j = 0; j < 6; ++j)
  {
    EXPECT_NEAR(state.actual_tcp_pose[j], tcp[j], 1e-12) << "the arm stands: its TCP pose does not change";
  }
  const auto statistics = client.statistics();
  EXPECT_EQ(statistics.frequency, 500.0);
  EXPECT_EQ(statistics.controller_version, "5.23.0.0");
  EXPECT_TRUE(statistics.streaming);
  EXPECT_EQ(statistics.streams_started, 1u);
  EXPECT_EQ(statistics.malformed_packages, 0u);
  EXPECT_EQ(statistics.unexpected_packages, 0u);
  EXPECT_EQ(statistics.timestamp_gaps, 0u);
  EXPECT_EQ(recorder.events(), (std::vector<std::string>{ "started" }));
}

TEST(RtdeStream, ACb3RobotStreamsAt125HzAndALowerFrequencyEveryNthStep)
{
  SimulatedRobot cb3(true);
  Recorder recorder;
  RtdeClient client(clientConfig(cb3.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(30));
  EXPECT_EQ(client.statistics().frequency, 125.0);
  for (long steps : stepsBetween(recorder.states(), urscript_sim::CB3_STEP_TIME))
  {
    ASSERT_EQ(steps, 1);
  }

  SimulatedRobot e_series;
  Recorder slower;
  RtdeClientConfig config = clientConfig(e_series.server().port());
  config.frequency = 125.0;
  RtdeClient client_at_125(config, slower.callbacks());
  ASSERT_TRUE(slower.waitForStates(30));
  for (long steps : stepsBetween(slower.states(), urscript_sim::E_SERIES_STEP_TIME))
  {
    ASSERT_EQ(steps, 4) << "floor(500 / 125): every fourth step";
  }
}

TEST(RtdeStream, EachPackageCarriesTheArmOfItsStepWhileAProgramMovesIt)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(1));
  ASSERT_NO_FATAL_FAILURE(startProgram(robot, "movej([0.4, -1.4, 1.4, -1.5, -1.5, 0.2], a=2.0, v=1.0)\n"));
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return !states.empty() && states.back().runtime_state == 2u && states.back().actual_qd[0] > 0.5;
  })) << "the stream shows the program playing and the arm moving";
  ASSERT_TRUE(robot.controller().waitForEnd(TIMEOUT));
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return !states.empty() && states.back().runtime_state == 1u;
  }));
  std::size_t moving = 0;
  for (const RobotState& state : recorder.states())
  {
    urscript_sim::JointVector positions{};
    ASSERT_TRUE(robot.positionsAt(std::lround(state.timestamp / urscript_sim::E_SERIES_STEP_TIME), positions));
    for (int j = 0; j < 6; ++j)
    {
      ASSERT_EQ(state.actual_q[j], positions[j]) << "joint " << j << " at t = " << state.timestamp;
    }
    moving += state.actual_qd[0] != 0.0 ? 1 : 0;
  }
  EXPECT_GT(moving, 100u);
  const RobotState last = recorder.states().back();
  EXPECT_NEAR(last.actual_q[0], 0.4, 1e-6);
  EXPECT_NEAR(last.actual_q[5], 0.2, 1e-6);
}

TEST(RtdeStream, SpeedSliderAndProtectiveStopShow)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(1));
  ASSERT_TRUE(robot.controller().setSpeedSlider(0.5));
  EXPECT_FALSE(robot.controller().setSpeedSlider(1.5));
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return states.back().speed_scaling == 1.0 && states.back().target_speed_fraction == 0.5;
  }));
  robot.controller().protectiveStop("a test pressed it");
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return states.back().safety_mode == 3 && states.back().safety_status == 3;
  }));
  RobotState stopped = recorder.states().back();
  EXPECT_EQ(stopped.speed_scaling, 0.0);
  EXPECT_EQ(stopped.safety_status_bits, (1u << 2) | (1u << 10)) << "protective stopped, stopped due to safety";
  EXPECT_FALSE(core::rtde::safetyModeAllowsMotion(stopped.safety_mode));
  std::vector<urscript_sim::Diagnostic> diagnostics;
  ASSERT_TRUE(robot.controller().load("sleep(1)\n", "test.script", diagnostics));
  EXPECT_FALSE(robot.controller().start()) << "no program starts while a protective stop holds";
  ASSERT_TRUE(robot.controller().unlockProtectiveStop());
  ASSERT_TRUE(
      recorder.waitFor([](const auto& states, const auto&, const auto&) { return states.back().safety_mode == 1; }));
  EXPECT_EQ(recorder.states().back().speed_scaling, 1.0);
  EXPECT_EQ(recorder.states().back().target_speed_fraction, 0.5);
}

TEST(RtdeStream, APausedProgramShowsInTheRuntimeStateNotInTheSpeedScaling)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_NO_FATAL_FAILURE(startProgram(robot, "sleep(30)\n"));
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return !states.empty() && states.back().runtime_state == 2 && states.back().speed_scaling == 1.0;
  })) << "PLAYING";
  robot.controller().pause();
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return states.back().runtime_state == 4;
  })) << "PAUSED";
  EXPECT_EQ(recorder.states().back().speed_scaling, 1.0) << "the limiter's value, as a controller reports it";
  EXPECT_EQ(core::rtde::speedScalingFactor(recorder.states().back()), 0.0) << "no progress while paused";
  robot.controller().resume();
  EXPECT_TRUE(
      recorder.waitFor([](const auto& states, const auto&, const auto&) { return states.back().runtime_state == 2; }));
  EXPECT_EQ(core::rtde::speedScalingFactor(recorder.states().back()), 1.0);
}

TEST(RtdeStream, AProtectiveStopPausesTheRunningProgramUntilUnlockedAndResumed)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_NO_FATAL_FAILURE(startProgram(robot, "while True:\n  sync()\nend\n"));
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return !states.empty() && states.back().runtime_state == 2u && (states.back().robot_status_bits & 2u) != 0;
  }));
  robot.controller().protectiveStop("a test pressed it");
  const auto status = robot.controller().status();
  EXPECT_EQ(status.state, urscript_sim::ProgramState::PAUSED);
  EXPECT_EQ(status.reason, "protective stop: a test pressed it");
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return states.back().safety_mode == 3 && states.back().runtime_state == 4u;
  })) << "PROTECTIVE_STOP, and the program PAUSED";
  robot.controller().resume();
  EXPECT_EQ(robot.controller().status().state, urscript_sim::ProgramState::PAUSED) << "no resume before the unlock";
  ASSERT_TRUE(robot.controller().unlockProtectiveStop());
  EXPECT_EQ(robot.controller().status().state, urscript_sim::ProgramState::PAUSED) << "the unlock does not resume";
  robot.controller().resume();
  EXPECT_EQ(robot.controller().status().state, urscript_sim::ProgramState::RUNNING);
  ASSERT_TRUE(recorder.waitFor([](const auto& states, const auto&, const auto&) {
    return states.back().safety_mode == 1 && states.back().runtime_state == 2u;
  }));
}

TEST(RtdeReconnect, ARobotThatDisappearsAndComesBackResumesTheStream)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(10));
  robot.server().dropClients();
  ASSERT_TRUE(recorder.waitForEvents(3));
  const auto events = recorder.events();
  EXPECT_EQ(events[0], "started");
  EXPECT_NE(events[1].find("lost: the controller closed the connection"), std::string::npos) << events[1];
  EXPECT_EQ(events[2], "started");
  recorder.clearStates();
  ASSERT_TRUE(recorder.waitForStates(10)) << "data streams again";
  const auto statistics = client.statistics();
  EXPECT_EQ(statistics.streams_started, 2u);
  EXPECT_EQ(statistics.streams_lost, 1u);
  EXPECT_NE(statistics.last_error.find("closed"), std::string::npos);
}

TEST(RtdeReconnect, ASilentRobotIsTakenAsGoneAndFoundAgain)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClientConfig config = clientConfig(robot.server().port());
  config.data_timeout = std::chrono::milliseconds(100);
  RtdeClient client(config, recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(10));
  robot.server().setSilent(true);
  ASSERT_TRUE(recorder.waitForEvents(2));
  EXPECT_NE(recorder.events()[1].find("no data package for 100 ms"), std::string::npos) << recorder.events()[1];
  EXPECT_FALSE(client.latestState()) << "no state is offered once the stream is lost";
  robot.server().setSilent(false);
  ASSERT_TRUE(recorder.waitForEvents(3));
  EXPECT_EQ(recorder.events()[2], "started");
  ASSERT_TRUE(eventually([&] { return client.latestState().has_value(); }));
}

TEST(RtdeReconnect, NoRobotAtFirstThenARobotOnThePort)
{
  uint16_t port = 0;
  {
    RtdeServer probe(RtdeServerConfig{ 0 });
    port = probe.port();
  }
  Recorder recorder;
  RtdeClient client(clientConfig(port), recorder.callbacks());
  ASSERT_TRUE(eventually([&] { return client.statistics().failed_setups >= 3; }));
  EXPECT_FALSE(client.isStreaming());
  EXPECT_NE(client.statistics().last_error.find("cannot connect"), std::string::npos) << client.statistics().last_error;
  SimulatedRobot robot(false, 0, port);
  ASSERT_TRUE(recorder.waitForStates(5));
  EXPECT_TRUE(client.isStreaming());
}

TEST(RtdeSetup, AnOlderControllerStreamsWithoutTheVariablesItLacks)
{
  SimulatedRobot robot(false, 3);  // 5.3: no safety_status before 5.4
  Recorder recorder;
  RtdeClient client(clientConfig(robot.server().port()), recorder.callbacks());
  ASSERT_TRUE(recorder.waitForStates(5));
  const auto recipe = client.activeRecipe();
  EXPECT_EQ(std::count(recipe.begin(), recipe.end(), OutputVariable::SAFETY_STATUS), 0);
  EXPECT_EQ(recipe.size(), core::rtde::OUTPUT_VARIABLE_COUNT - 1);
  EXPECT_EQ(client.statistics().variables_left_out, 1u);
  const RobotState state = recorder.states().back();
  EXPECT_FALSE(state.has(OutputVariable::SAFETY_STATUS));
  EXPECT_TRUE(state.has(OutputVariable::SAFETY_MODE));
  EXPECT_EQ(state.safety_mode, 1);
}

TEST(RtdeSetup, AFrequencyAboveTheControlRateIsRefusedByTheController)
{
  SimulatedRobot robot;
  Recorder recorder;
  RtdeClientConfig config = clientConfig(robot.server().port());
  config.frequency = 1000.0;
  RtdeClient client(config, recorder.callbacks());
  ASSERT_TRUE(recorder.waitFor([](const auto&, const auto&, const auto& messages) { return !messages.empty(); }));
  EXPECT_NE(recorder.messages()[0].find("outside 1 to 500"), std::string::npos) << recorder.messages()[0];
  ASSERT_TRUE(eventually([&] { return client.statistics().failed_setups >= 1; }));
  EXPECT_NE(client.statistics().last_error.find("id 0"), std::string::npos) << client.statistics().last_error;
  EXPECT_TRUE(recorder.states().empty());
  EXPECT_EQ(client.statistics().streams_started, 0u);
}

TEST(RtdeSetup, ARecipeWithoutARequiredVariableIsRefusedAtOnce)
{
  RtdeClientConfig config = clientConfig(1);
  config.outputs = { OutputVariable::TIMESTAMP };
  EXPECT_THROW(RtdeClient(config, {}), std::invalid_argument);
  config = clientConfig(1);
  config.robot_ip.clear();
  EXPECT_THROW(RtdeClient(config, {}), std::invalid_argument);
  config = clientConfig(1);
  config.frequency = -5.0;
  EXPECT_THROW(RtdeClient(config, {}), std::invalid_argument);
}

namespace
{
/// The big-endian int32 at @p offset of @p bytes.
int32_t int32At(const std::vector<uint8_t>& bytes, std::size_t offset)
{
  uint32_t value = 0;
  for (std::size_t i = 0; i < 4; ++i)
  {
    value = (value << 8) | bytes.at(offset + i);
  }
  return static_cast<int32_t>(value);
}

/// The big-endian double at @p offset of @p bytes.
double doubleAt(const std::vector<uint8_t>& bytes, std::size_t offset)
{
  uint64_t bits = 0;
  for (std::size_t i = 0; i < 8; ++i)
  {
    bits = (bits << 8) | bytes.at(offset + i);
  }
  double value = 0.0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}
}  // namespace

TEST(SecondaryInterfaceMessage, ARobotStateMessageHasItsRobotModeAndJointDataAsTheManualLaysThemOut)
{
  urscript_sim::RobotSnapshot snapshot;
  snapshot.time = 1.5;
  snapshot.program = urscript_sim::ProgramState::RUNNING;
  snapshot.arm.positions = { 0.1, -1.2, 1.3, -1.4, -1.5, 0.6 };
  const std::vector<uint8_t> message = urscript_sim::robotStateMessage(snapshot);
  // Message: size, type 16; robot mode data: size 47, type 0; joint data: size 251 (6 joints of 41 bytes), type 1.
  ASSERT_EQ(message.size(), 5u + 47u + 251u);
  EXPECT_EQ(int32At(message, 0), static_cast<int32_t>(message.size()));
  EXPECT_EQ(message[4], 16);
  EXPECT_EQ(int32At(message, 5), 47);
  EXPECT_EQ(message[9], 0);
  EXPECT_EQ(message[10 + 8 + 5], 1) << "isProgramRunning";
  EXPECT_EQ(int32At(message, 52), 251);
  EXPECT_EQ(message[56], 1);
  for (std::size_t joint = 0; joint < 6; ++joint)
  {
    EXPECT_EQ(doubleAt(message, 57 + 41 * joint), snapshot.arm.positions[joint]) << "q_actual of joint " << joint;
    EXPECT_EQ(message[57 + 41 * joint + 40], 253) << "jointMode RUNNING";
  }
}
