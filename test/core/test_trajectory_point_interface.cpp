// Tests of the TrajectoryPointInterface: byte-exact points for each point type, and result decoding.

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <thread>

#include "result_socket_test.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace testing_helpers;

/// The protocol promises a result reaches the callback quickly; this is the bound the tests hold it to.
constexpr std::chrono::milliseconds RESULT_DEADLINE{ 1000 };

std::vector<uint8_t> readPoint(RobotSocket& robot)
{
  std::vector<uint8_t> bytes(TRAJECTORY_POINT_BYTES);
  const ReadResult result = robot.readExact(bytes.data(), bytes.size(), EVENT_TIMEOUT);
  EXPECT_EQ(result, ReadResult::OK) << toString(result);
  return bytes;
}

bool sendBytes(RobotSocket& robot, std::initializer_list<uint8_t> bytes)
{
  const std::vector<uint8_t> data(bytes);
  return robot.writeAll(data.data(), data.size());
}

/// Connects to @p port from @p local_address and, if the connection is made at all, expects it to be closed.
void expectClosedFrom(uint16_t port, const std::string& local_address)
{
  RobotSocket other;
  std::string error;
  if (other.connect("127.0.0.1", port, 2s, &error, local_address))
  {
    uint8_t byte = 0;
    EXPECT_EQ(other.readExact(&byte, 1, EVENT_TIMEOUT), ReadResult::CLOSED);
  }
}

class TrajectoryPointInterfaceTest
  : public ResultSocketTest<TrajectoryPointInterface, TrajectoryPointInterfaceConfig, TrajectoryResult>
{
protected:
  void SetUp() override
  {
    start(TrajectoryPointInterfaceConfig{});
  }

  void waitForReceivedBytes(uint64_t count)
  {
    ASSERT_TRUE(waitUntil([&] { return interface_->statistics().server.bytes_received >= count; }));
  }
};

TEST_F(TrajectoryPointInterfaceTest, SendsEachPointTypeByteExact)
{
  RobotSocket robot;
  connectRobot(robot);

  ASSERT_TRUE(interface_->writeTrajectoryPoint(
      TrajectoryPoint::joint({ 0.1, -0.2, 0.3, -0.4, 0.5, -0.6 }, 2.5, 0.05, 1.05, 1.4)));
  EXPECT_EQ(readPoint(robot), bigEndian({ 100000, -200000, 300000,  -400000, 500000, -600000, 0, 0,       0,     0, 0,
                                          0,      1050000, 1400000, 0,       0,      0,       0, 2500000, 50000, 0 }));

  ASSERT_TRUE(interface_->writeTrajectoryPoint(
      TrajectoryPoint::cartesian({ 0.4, -0.1, 0.3, 3.1415926, 0.0, 0.0 }, 1.0, 0.001, 0.25, 1.2)));
  EXPECT_EQ(readPoint(robot), bigEndian({ 400000, -100000, 300000,  3141593, 0, 0, 0, 0,       0,    0, 0,
                                          0,      250000,  1200000, 0,       0, 0, 0, 1000000, 1000, 1 }));

  ASSERT_TRUE(interface_->writeTrajectoryPoint(
      TrajectoryPoint::cubicSpline({ 1, 2, 3, 4, 5, 6 }, { -0.5e-6, 0.5e-6, 0, 0, 0, 1 }, 0.002)));
  EXPECT_EQ(readPoint(robot), bigEndian({ 1000000, 2000000, 3000000, 4000000, 5000000, 6000000, -1, 1,    0, 0, 0,
                                          1000000, 0,       0,       0,       0,       0,       0,  2000, 1, 51 }));

  ASSERT_TRUE(interface_->writeTrajectoryPoint(TrajectoryPoint::quinticSpline(
      { 0, 0, 0, 0, 0, 0 }, { 1, 1, 1, 1, 1, 1 }, { -2, 2, -2, 2, -2, 2 }, 2147.483647)));
  EXPECT_EQ(readPoint(robot), bigEndian({ 0,        0,       0,        0,       0,          0,        1000000,
                                          1000000,  1000000, 1000000,  1000000, 1000000,    -2000000, 2000000,
                                          -2000000, 2000000, -2000000, 2000000, 2147483647, 2,        51 }));
  EXPECT_EQ(interface_->statistics().points_sent, 4u);
}

TEST_F(TrajectoryPointInterfaceTest, SendsAWholeTrajectoryOrNothing)
{
  RobotSocket robot;
  connectRobot(robot);
  std::vector<TrajectoryPoint> trajectory = { TrajectoryPoint::joint({ 1, 1, 1, 1, 1, 1 }, 1.0),
                                              TrajectoryPoint::joint({ 2, 2, 2, 2, 2, 2 }, 2.0),
                                              TrajectoryPoint::joint({ 3, 3, 3, 3, 3, 3 }, 3.0) };
  std::vector<TrajectoryPoint> broken = trajectory;
  broken[1].duration = 3000.0;  // beyond int32 microseconds
  EXPECT_FALSE(interface_->writeTrajectoryPoints(broken));
  EXPECT_TRUE(log_.contains("because of point 1")) << log_.all();
  EXPECT_TRUE(log_.contains("trajectory point duration")) << log_.all();
  EXPECT_FALSE(interface_->writeTrajectoryPoints({}));
  EXPECT_TRUE(log_.contains("empty trajectory")) << log_.all();
  EXPECT_EQ(interface_->statistics().rejected_writes, 2u);

  ASSERT_TRUE(interface_->writeTrajectoryPoints(trajectory));
  for (int i = 1; i <= 3; ++i)
  {
    const std::vector<uint8_t> point = readPoint(robot);
    const int64_t position = i * 1000000;
    EXPECT_EQ(point, bigEndian({ position, position, position, position, position, position, 0, 0,           0, 0, 0,
                                 0,        0,        0,        0,        0,        0,        0, i * 1000000, 0, 0 }))
        << "point " << i << "; the refused trajectory must not be on the wire";
  }
  EXPECT_EQ(interface_->statistics().points_sent, 3u);
}

TEST_F(TrajectoryPointInterfaceTest, SendSaysWhyAndSendsOnlyToTheConnectionItWasGiven)
{
  const std::vector<TrajectoryPoint> trajectory = { TrajectoryPoint::joint({ 1, 1, 1, 1, 1, 1 }, 1.0),
                                                    TrajectoryPoint::joint({ 2, 2, 2, 2, 2, 2 }, 2.0) };
  const Status no_robot = interface_->sendTrajectoryPoints(trajectory);
  ASSERT_FALSE(no_robot.ok());
  EXPECT_NE(no_robot.reason().find("no robot is connected"), std::string::npos) << no_robot.reason();

  RobotSocket robot;
  connectRobot(robot);
  std::vector<TrajectoryPoint> broken = trajectory;
  broken[1].positions[2] = std::numeric_limits<double>::infinity();
  const Status invalid = interface_->sendTrajectoryPoints(broken);
  ASSERT_FALSE(invalid.ok());
  EXPECT_NE(invalid.reason().find("a trajectory of 2 points because of point 1"), std::string::npos)
      << invalid.reason();
  const Status empty = interface_->sendTrajectoryPoints({});
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.reason().find("empty trajectory"), std::string::npos) << empty.reason();

  const uint64_t connection = interface_->robotConnection().id;
  const Status elsewhere = interface_->sendTrajectoryPoints(trajectory, connection + 1);
  ASSERT_FALSE(elsewhere.ok());
  EXPECT_NE(elsewhere.reason().find("reconnected since"), std::string::npos) << elsewhere.reason();
  ASSERT_TRUE(interface_->sendTrajectoryPoints(trajectory, connection).ok());
  for (int64_t i = 1; i <= 2; ++i)
  {
    const int64_t position = i * 1000000;
    EXPECT_EQ(readPoint(robot),
              bigEndian({ position, position, position, position, position, position, 0, 0,           0, 0, 0,
                          0,        0,        0,        0,        0,        0,        0, i * 1000000, 0, 0 }))
        << "point " << i << "; the refused trajectories must not be on the wire";
  }
  EXPECT_EQ(interface_->statistics().points_sent, 2u) << "only the last call reached the robot";
  EXPECT_EQ(interface_->statistics().rejected_writes, 2u);
}

TEST_F(TrajectoryPointInterfaceTest, DropsOneAfterAnotherAreLoggedAtMostOncePerSecond)
{
  const auto start = std::chrono::steady_clock::now();
  constexpr int DROPS = 5;
  for (int i = 0; i < DROPS; ++i)
  {
    RobotSocket robot;
    std::string error;
    ASSERT_TRUE(robot.connect("127.0.0.1", interface_->port(), 2s, &error)) << error;
    ASSERT_TRUE(waitUntil([&] { return interface_->robotConnection().id != 0; }));
    EXPECT_TRUE(interface_->dropConnection(interface_->robotConnection().id, "test drop " + std::to_string(i)));
    ASSERT_TRUE(waitUntil([&] { return !interface_->isRobotConnected(); }));
  }
  // At most one line per second of the run (the run takes tens of milliseconds on loopback: one line).
  const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(std::chrono::steady_clock::now() - start);
  EXPECT_LE(log_.count("dropping the robot connection"), 1u + static_cast<std::size_t>(seconds.count())) << log_.all();
  EXPECT_TRUE(log_.contains("test drop 0")) << "the first drop is logged with its reason: " << log_.all();
}

TEST_F(TrajectoryPointInterfaceTest, RefusesInvalidPointsAndWritesWithoutARobot)
{
  EXPECT_FALSE(interface_->writeTrajectoryPoint(TrajectoryPoint::joint({}, 1.0)));
  EXPECT_TRUE(log_.contains("no robot is connected")) << log_.all();
  EXPECT_EQ(interface_->statistics().failed_writes, 1u);

  RobotSocket robot;
  connectRobot(robot);
  TrajectoryPoint nan_point = TrajectoryPoint::cubicSpline({}, {}, 1.0);
  nan_point.velocities[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(interface_->writeTrajectoryPoint(nan_point));
  EXPECT_FALSE(interface_->writeTrajectoryPoint(TrajectoryPoint::joint({}, -1.0)));
  EXPECT_EQ(interface_->statistics().rejected_writes, 2u);
  ASSERT_TRUE(interface_->writeTrajectoryPoint(TrajectoryPoint::joint({}, 0.5)));
  EXPECT_EQ(readPoint(robot), bigEndian({ 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 500000, 0, 0 }));
}

TEST_F(TrajectoryPointInterfaceTest, EveryResultReachesTheCallbackQuickly)
{
  RobotSocket robot;
  connectRobot(robot);
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 0 }));
  ASSERT_TRUE(results_->waitForCount(1, RESULT_DEADLINE));
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 1 }));
  ASSERT_TRUE(results_->waitForCount(2, RESULT_DEADLINE));
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 2 }));
  ASSERT_TRUE(results_->waitForCount(3, RESULT_DEADLINE));
  EXPECT_EQ(results_->events(), (std::vector<TrajectoryResult>{ TrajectoryResult::SUCCESS, TrajectoryResult::CANCELED,
                                                                TrajectoryResult::FAILURE }));
  EXPECT_EQ(interface_->statistics().results_received, 3u);
}

TEST_F(TrajectoryPointInterfaceTest, AFloodOfResultsIsDeliveredAndCountedButLoggedOncePerSecond)
{
  RobotSocket robot;
  connectRobot(robot);
  const auto start = std::chrono::steady_clock::now();
  const std::size_t flood = 5000;
  std::vector<uint8_t> bytes;
  for (std::size_t i = 0; i < flood; ++i)
  {
    bytes.insert(bytes.end(), { 0, 0, 0, 1 });
  }
  ASSERT_TRUE(robot.writeAll(bytes.data(), bytes.size()));
  ASSERT_TRUE(results_->waitForCount(flood, 10s));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(interface_->statistics().results_received, flood);
  EXPECT_GE(log_.count("reports trajectory result"), 1u);
  EXPECT_LE(log_.count("reports trajectory result"), static_cast<std::size_t>(seconds) + 2) << log_.all();
}

TEST_F(TrajectoryPointInterfaceTest, AResultSplitOverTwoSegmentsStillDecodes)
{
  TrajectoryPointInterfaceConfig config;
  config.result_reassembly_window = 10s;
  start(config);
  RobotSocket robot;
  connectRobot(robot);
  ASSERT_TRUE(sendBytes(robot, { 0, 0 }));
  waitForReceivedBytes(2);  // the first half has been received on its own
  EXPECT_EQ(results_->events().size(), 0u);
  ASSERT_TRUE(sendBytes(robot, { 0, 1 }));
  ASSERT_TRUE(results_->waitForCount(1, RESULT_DEADLINE));
  EXPECT_EQ(results_->events(), std::vector<TrajectoryResult>{ TrajectoryResult::CANCELED });
}

TEST_F(TrajectoryPointInterfaceTest, TwoResultsInOneSegmentBothDecode)
{
  RobotSocket robot;
  connectRobot(robot);
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 2, 0, 0, 0, 0 }));
  ASSERT_TRUE(results_->waitForCount(2, RESULT_DEADLINE));
  EXPECT_EQ(results_->events(),
            (std::vector<TrajectoryResult>{ TrajectoryResult::FAILURE, TrajectoryResult::SUCCESS }));
}

TEST_F(TrajectoryPointInterfaceTest, MalformedResultsNeverReachTheCallback)
{
  TrajectoryPointInterfaceConfig config;
  config.result_reassembly_window = 20ms;
  start(config);
  RobotSocket robot;
  connectRobot(robot);

  // Unknown values.
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 3 }));
  ASSERT_TRUE(sendBytes(robot, { 0xff, 0xff, 0xff, 0xff }));
  waitForReceivedBytes(8);
  ASSERT_TRUE(log_.waitFor("unknown trajectory result 3")) << log_.all();

  // Three bytes whose fourth never comes: discarded once the window has passed and new bytes arrive.
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 1 }));
  waitForReceivedBytes(11);
  std::this_thread::sleep_for(config.result_reassembly_window * 3);  // lets the window pass
  ASSERT_TRUE(sendBytes(robot, { 0, 0, 0, 0 }));
  ASSERT_TRUE(results_->waitForCount(1, RESULT_DEADLINE));
  EXPECT_TRUE(log_.contains("ignoring 3 bytes of an incomplete trajectory result")) << log_.all();

  // Two bytes and then the connection ends.
  ASSERT_TRUE(sendBytes(robot, { 0, 0 }));
  waitForReceivedBytes(17);
  robot.close();
  ASSERT_TRUE(connections_->waitForCount(2));

  EXPECT_EQ(results_->events(), std::vector<TrajectoryResult>{ TrajectoryResult::SUCCESS })
      << "only the one well-formed result may reach the callback";
  const TrajectoryPointInterfaceStatistics statistics = interface_->statistics();
  EXPECT_EQ(statistics.unknown_results, 2u);
  EXPECT_EQ(statistics.malformed_result_bytes, 5u);
  EXPECT_EQ(statistics.results_received, 1u);
}

TEST_F(TrajectoryPointInterfaceTest, WithRobotIpSetNoOtherAddressMayConnect)
{
  TrajectoryPointInterfaceConfig config;
  config.robot_ip = "127.0.0.2";
  start(config);
  expectClosedFrom(interface_->port(), "127.0.0.1");
  EXPECT_TRUE(log_.waitFor("only robot_ip 127.0.0.2 may connect")) << log_.all();
  RobotSocket robot;
  std::string error;
  ASSERT_TRUE(robot.connect("127.0.0.1", interface_->port(), 2s, &error, "127.0.0.2")) << error;
  ASSERT_TRUE(connections_->waitForCount(1));
  ASSERT_TRUE(interface_->writeTrajectoryPoint(TrajectoryPoint::joint({}, 1.0)));
  readPoint(robot);
}

TEST_F(TrajectoryPointInterfaceTest, ReportsConnectionsAndRefusesASecondRobot)
{
  RobotSocket robot;
  connectRobot(robot);
  expectClosedFrom(interface_->port(), "127.0.0.2");
  EXPECT_TRUE(log_.waitFor("refused connection from 127.0.0.2")) << log_.all();
  ASSERT_TRUE(interface_->writeTrajectoryPoint(TrajectoryPoint::joint({}, 1.0)));
  readPoint(robot);
  robot.close();
  ASSERT_TRUE(connections_->waitForCount(2));
  EXPECT_EQ(connections_->events(), (std::vector<bool>{ true, false }));
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
