// The driver's link to the robot's state (core::RobotStateLink) alone, against the simulated controller's RTDE
// interface fed with states the test makes: the safety stop and its debounced end, states not acted on, and what
// turning the robot state off does to a safety stop seen last.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "sim_test_helpers.h"
#include "ur_reverse_interface/core/driver/robot_state_link.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

using namespace ur_reverse_interface;
using core::RobotStateLink;
using core::RobotStateSettings;
using urscript_sim::RobotSnapshot;
using urscript_sim::RtdeServer;
using urscript_sim::RtdeServerConfig;
using urscript_sim::testing_helpers::eventually;

namespace
{
/// A link to a simulated controller's RTDE interface, and what it told.
class LinkUnderTest
{
public:
  LinkUnderTest()
  {
    RtdeServerConfig server_config;
    server_config.port = 0;
    server_config.step_time = urscript_sim::E_SERIES_STEP_TIME;
    server_ = std::make_unique<RtdeServer>(server_config);
    RobotStateLink::Callbacks callbacks;
    callbacks.on_safety_change = [this](bool stopped, int32_t mode) {
      record(std::string(stopped ? "stopped " : "released ") + std::to_string(mode));
    };
    callbacks.on_safety_stop_forgotten = [this] { record("forgotten"); };
    callbacks.on_robot_step = [this](RobotStateLink::Clock::time_point) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++robot_steps_;
      return true;
    };
    callbacks.on_state = [this](const core::rtde::RobotState& state, bool safety_stopped) {
      std::lock_guard<std::mutex> lock(mutex_);
      states_.push_back(state.timestamp);
      last_safety_stopped_ = safety_stopped;
    };
    callbacks.on_stream = [this](bool streaming, const std::string&) { record(streaming ? "streaming" : "ended"); };
    link_ = std::make_unique<RobotStateLink>(std::make_shared<core::IoThread>("ur_test_io"),
                                             std::chrono::milliseconds(2), core::LogHandler(), callbacks);
  }

  RobotStateSettings settings(bool enabled) const
  {
    RobotStateSettings settings;
    settings.enabled = enabled;
    settings.port = server_->port();
    settings.data_timeout = std::chrono::seconds(5);
    settings.reconnect_interval = std::chrono::milliseconds(20);
    return settings;
  }

  void enable()
  {
    ASSERT_TRUE(link_->apply(settings(true), "127.0.0.1", true).ok());
    ASSERT_TRUE(eventually([&] { return count("streaming") >= streams_seen_ + 1; }));
    ++streams_seen_;
  }

  /// The next robot step, with the safety mode @p stopped and @p position for every joint.
  void step(bool stopped, double position = 0.1)
  {
    RobotSnapshot snapshot;
    snapshot.step = ++step_;
    snapshot.time = static_cast<double>(step_) * 0.002;
    snapshot.protective_stop = stopped;
    snapshot.arm.positions.fill(position);
    snapshot.arm.measured_positions.fill(position);
    server_->publish(snapshot);
  }
  /// A state whose timestamp is not after the last one's.
  void stepBack()
  {
    RobotSnapshot snapshot;
    snapshot.step = ++step_;
    snapshot.time = 0.0;
    server_->publish(snapshot);
  }
  /// Waits until @p count states were passed on.
  bool statesPassedOn(std::size_t count)
  {
    return eventually([&] {
      std::lock_guard<std::mutex> lock(mutex_);
      return states_.size() >= count;
    });
  }
  std::size_t count(const std::string& event)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<std::size_t>(std::count(events_.begin(), events_.end(), event));
  }
  std::vector<std::string> events()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return events_;
  }
  bool lastSafetyStopped()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_safety_stopped_;
  }
  int robotSteps()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return robot_steps_;
  }
  RobotStateLink& link()
  {
    return *link_;
  }

private:
  void record(const std::string& event)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back(event);
  }

  std::unique_ptr<RtdeServer> server_;
  std::mutex mutex_;
  std::vector<std::string> events_;
  std::vector<double> states_;
  bool last_safety_stopped_ = false;
  int robot_steps_ = 0;
  uint64_t step_ = 0;
  std::size_t streams_seen_ = 0;
  std::unique_ptr<RobotStateLink> link_;  // last: it goes first
};
}  // namespace

TEST(RobotStateLink, ReadsNothingUntilEnabled)
{
  LinkUnderTest test;
  EXPECT_FALSE(test.link().statistics().enabled);
  EXPECT_FALSE(test.link().state());
  test.step(false);
  EXPECT_TRUE(test.events().empty());
}

TEST(RobotStateLink, ASafetyStopIsToldOnceAndItsEndOnlyAfterTwentyMillisecondsOfStatesThatAllowMotion)
{
  LinkUnderTest test;
  ASSERT_NO_FATAL_FAILURE(test.enable());
  test.step(false);
  ASSERT_TRUE(test.statesPassedOn(1));
  EXPECT_FALSE(test.link().safetyStopped());

  for (int i = 0; i < 3; ++i)
  {
    test.step(true);
  }
  ASSERT_TRUE(test.statesPassedOn(4));
  EXPECT_EQ(test.count("stopped 3"), 1u);
  EXPECT_TRUE(test.link().safetyStopped());
  EXPECT_TRUE(test.lastSafetyStopped()) << "a state during the stop says motion is held";

  // Nine states in NORMAL (18 ms at 2 ms) do not end it; the tenth does.
  for (int i = 0; i < 9; ++i)
  {
    test.step(false);
  }
  ASSERT_TRUE(test.statesPassedOn(13));
  EXPECT_EQ(test.count("released 1"), 0u);
  EXPECT_TRUE(test.link().safetyStopped());
  test.step(false);
  ASSERT_TRUE(eventually([&] { return test.count("released 1") == 1; }));
  EXPECT_FALSE(test.link().safetyStopped());
  const std::vector<std::string> events = test.events();
  EXPECT_EQ(events, (std::vector<std::string>{ "streaming", "stopped 3", "released 1" }));
}

TEST(RobotStateLink, StatesWithANonFiniteValueOrOutOfOrderAreCountedAndNotActedOn)
{
  LinkUnderTest test;
  ASSERT_NO_FATAL_FAILURE(test.enable());
  test.step(false);
  ASSERT_TRUE(test.statesPassedOn(1));
  const int steps_before = test.robotSteps();
  test.step(true, std::numeric_limits<double>::quiet_NaN());  // a safety stop in a state that is not usable
  test.stepBack();
  test.step(false);
  ASSERT_TRUE(test.statesPassedOn(2));
  const core::RobotStateLinkStatistics statistics = test.link().statistics();
  EXPECT_EQ(statistics.non_finite.value(), 1u);
  EXPECT_EQ(statistics.out_of_order.value(), 1u);
  ASSERT_TRUE(test.link().state());
  EXPECT_DOUBLE_EQ(test.link().state()->timestamp, 0.008);
  EXPECT_LE(test.robotSteps() - steps_before, 1) << "only the usable state may mark a robot step";
}

TEST(RobotStateLink, TurnedOffASafetyStopSeenLastIsForgottenOrKeptAsAsked)
{
  LinkUnderTest test;
  ASSERT_NO_FATAL_FAILURE(test.enable());
  test.step(true);
  ASSERT_TRUE(eventually([&] { return test.link().safetyStopped(); }));

  // Kept (the servers stop, the state is read again later): the next client starts from it.
  ASSERT_TRUE(test.link().apply(test.settings(false), "127.0.0.1", false).ok());
  EXPECT_TRUE(test.link().safetyStopped());
  EXPECT_FALSE(test.link().statistics().enabled);
  EXPECT_FALSE(test.link().state());
  EXPECT_EQ(test.count("forgotten"), 0u);
  ASSERT_NO_FATAL_FAILURE(test.enable());
  test.step(false);
  ASSERT_TRUE(test.statesPassedOn(2));
  EXPECT_TRUE(test.link().safetyStopped()) << "one state in NORMAL does not end a stop the new client started from";

  // Forgotten (the state is no longer read at all): told once.
  ASSERT_TRUE(test.link().apply(test.settings(false), "127.0.0.1", true).ok());
  EXPECT_FALSE(test.link().safetyStopped());
  EXPECT_EQ(test.count("forgotten"), 1u);
  ASSERT_TRUE(test.link().apply(test.settings(false), "127.0.0.1", true).ok());
  EXPECT_EQ(test.count("forgotten"), 1u);
}

TEST(RobotStateLink, SettingsThatChangeNothingKeepTheClientAndPacingTakesEffectWithoutANewOne)
{
  LinkUnderTest test;
  ASSERT_NO_FATAL_FAILURE(test.enable());
  RobotStateSettings unpaced = test.settings(true);
  unpaced.pace_streaming = false;
  ASSERT_TRUE(test.link().apply(unpaced, "127.0.0.1", true).ok());
  const int steps_before = test.robotSteps();
  for (int i = 0; i < 20; ++i)
  {
    test.step(false);
  }
  ASSERT_TRUE(test.statesPassedOn(20));
  EXPECT_EQ(test.robotSteps(), steps_before) << "pacing off: no state marks a robot step";
  EXPECT_EQ(test.count("streaming"), 1u) << "the client was not restarted";
  EXPECT_EQ(test.link().statistics().client.connection_attempts.value(), 1u);
}
