// The fixture shared by the tests of the two sockets on which the robot answers with results: the trajectory point
// interface and the script command interface.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "test_helpers.h"

namespace ur_reverse_interface
{
namespace core
{
namespace testing_helpers
{
/// Runs an @p Interface (configured by @p Config) on a free loopback port, recording its @p Result values and its
/// connection events.
template <typename Interface, typename Config, typename Result>
class ResultSocketTest : public ::testing::Test
{
protected:
  /// (Re)creates the interface on a free loopback port with @p config's other settings.
  void start(Config config)
  {
    interface_.reset();
    config = onFreeLoopbackPort(config, log_);
    results_ = std::make_unique<EventRecorder<Result>>();
    connections_ = std::make_unique<EventRecorder<bool>>();
    interface_ = std::make_unique<Interface>(
        config, [this](Result result) { results_->record(result); },
        [this](bool connected) { connections_->record(connected); });
  }

  /// Connects @p robot and waits for the connection event after @p connections_before others.
  void connectRobot(RobotSocket& robot, std::size_t connections_before = 0)
  {
    std::string error;
    ASSERT_TRUE(robot.connect("127.0.0.1", interface_->port(), 2s, &error)) << error;
    ASSERT_TRUE(connections_->waitForCount(connections_before + 1));
    EXPECT_TRUE(interface_->isRobotConnected());
  }

  LogCapture log_;
  std::unique_ptr<EventRecorder<Result>> results_;
  std::unique_ptr<EventRecorder<bool>> connections_;
  std::unique_ptr<Interface> interface_;
};

}  // namespace testing_helpers
}  // namespace core
}  // namespace ur_reverse_interface
