// rostest checker for the driver's lifecycle: ports changed at runtime, unload and reload, a port in use, program
// settings refused until corrected (driver_lifecycle.test).

#include "driver_under_test.h"

namespace ur_reverse_interface
{
namespace
{
using namespace driver_test;

TEST(DriverLifecycle, APortChangedAtRuntimeRebindsAndTheRobotReconnects)
{
  DriverUnderTest driver(privateParam("driver", "/driver"));
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  const int old_port = driver.boundPort("reverse");
  int new_port = 0;
  {
    // A free port: bind port 0 and let it go again.
    core::RobotServerConfig config;
    config.bind_address = "127.0.0.1";
    config.log_handler = [](core::LogLevel, const std::string&) {};
    new_port = core::RobotServer(config, {}).port();
  }
  ASSERT_NE(new_port, old_port);
  // A trajectory in progress when the servers restart gets a result all the same.
  driver.trajectory_publisher_.publish(twoPointTrajectory(true));
  ASSERT_TRUE(driver.readMode(ControlMode::FORWARD));
  ASSERT_TRUE(driver.reconfigure("reverse_port", new_port));
  ASSERT_TRUE(waitFor([&] { return driver.boundPort("reverse") == new_port; }));
  uint8_t byte = 0;
  ReadResult result = ReadResult::OK;
  while (result == ReadResult::OK)
  {
    result = driver.reverse_.readExact(&byte, 1, FRAME_WAIT);
  }
  EXPECT_EQ(result, ReadResult::CLOSED) << "the old connection ends";
  driver.trajectory_.close();
  ASSERT_TRUE(waitFor([&] { return !driver.running_.load(); }));
  ASSERT_TRUE(waitFor([&] { return !driver.results().empty(); }));
  EXPECT_EQ(driver.results(), std::vector<int32_t>{ 2 });
  EXPECT_NE(driver.reasons().at(0).find("restarted its servers"), std::string::npos) << driver.reasons().at(0);
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  // Message order: elbow, pan, lift, wrist 3, wrist 2, wrist 1; the last value is wrist 1, field 4.
  driver.joint_publisher_.publish(jointState({}, { 0, 0, 0, 0, 0, 0.2 }));
  const auto frame = driver.readMode(ControlMode::SPEEDJ);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, (ReverseFrame{ 20, 0, 0, 0, 200000, 0, 0, 2 }));
  driver.disconnectRobot();
}

TEST(DriverLifecycle, UnloadFreesThePortsAndReloadWorksAtOnce)
{
  const std::string manager = privateParam("manager", "/manager");
  const std::string name = privateParam("driver", "/driver");
  DriverUnderTest driver(name);
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  const int reverse_port = driver.boundPort("reverse");
  const int trajectory_port = driver.boundPort("trajectory");
  const int sender_port = driver.boundPort("script_sender");

  // Unload while the driver streams to the robot and a motion source keeps publishing.
  auto streaming = std::make_unique<StreamingPublisher>(driver.joint_publisher_);
  ASSERT_TRUE(driver.readMode(ControlMode::SERVOJ)) << "the driver must be streaming before the unload";
  // About 150 frames in 0.3 s at 500 Hz; fewer read where a loaded machine delays this reader.
  ASSERT_GT(driver.readFor(ros::WallDuration(0.3)).size(), 30u) << "expected about 150 frames in 0.3 s at 500 Hz";
  nodelet::NodeletUnload unload;
  unload.request.name = name;
  ASSERT_TRUE(ros::service::call(manager + "/unload_nodelet", unload));
  ASSERT_TRUE(unload.response.success);
  const ros::WallTime unloaded = ros::WallTime::now();
  uint8_t byte = 0;
  ReadResult result = ReadResult::OK;
  while (result == ReadResult::OK)
  {
    result = driver.reverse_.readExact(&byte, 1, FRAME_WAIT);
  }
  EXPECT_EQ(result, ReadResult::CLOSED);
  // At once on an idle machine; a driver that waited for a timeout of its own would take longer than this.
  EXPECT_LT((ros::WallTime::now() - unloaded).toSec(), 5.0) << "the connection must close within 5 s of unloading";
  const uint64_t published = streaming->published();
  ASSERT_TRUE(waitFor([&] { return streaming->published() > published + 20; })) << "the publisher must not block";
  streaming.reset();

  // Load it again on the same ports; nothing may still hold them.
  ros::NodeHandle nh(name);
  nh.setParam("reverse_port", reverse_port);
  nh.setParam("trajectory_port", trajectory_port);
  nh.setParam("script_sender_port", sender_port);
  EXPECT_FALSE(nh.hasParam("bound_ports")) << "an unloaded driver must not advertise ports it no longer holds";
  ASSERT_NO_FATAL_FAILURE(loadDriver(manager, name));
  DriverUnderTest reloaded(name);
  ASSERT_EQ(reloaded.boundPort("reverse"), reverse_port);
  ASSERT_NO_FATAL_FAILURE(reloaded.connectRobot());
  reloaded.joint_publisher_.publish(jointState({ 1, 2, 3, 4, 5, 6 }));
  const auto frame = reloaded.readMode(ControlMode::SERVOJ);
  ASSERT_TRUE(frame);
  EXPECT_EQ((*frame)[1], wire(2));
  reloaded.disconnectRobot();
}

TEST(DriverLifecycle, APortInUseIsReportedByNumberAndRetried)
{
  LineRecorder<diagnostic_msgs::DiagnosticArray> diagnostics = diagnosticsOf("blocked_driver");
  // Hold a port, then start a driver on it.
  core::RobotServerConfig config;
  config.bind_address = "127.0.0.1";
  config.log_handler = [](core::LogLevel, const std::string&) {};
  auto blocker = std::make_unique<core::RobotServer>(config, core::RobotServer::Callbacks{});
  const int port = blocker->port();
  const std::string name = "/blocked_driver";
  ros::NodeHandle driver_nh(name);
  rostest_helpers::setLoopbackServers(driver_nh);
  driver_nh.setParam("reverse_port", port);
  driver_nh.setParam("bind_retry_interval", 0.2);
  ASSERT_NO_FATAL_FAILURE(loadDriver(privateParam("manager", "/manager"), name));
  EXPECT_TRUE(waitFor([&] {
    return diagnostics.contains("2 servers not running: reverse interface: cannot listen on 127.0.0.1:" +
                                std::to_string(port));
  })) << "diagnostics must report the error (level ERROR) naming the port";
  int bound = 0;
  EXPECT_FALSE(driver_nh.getParam("bound_ports/reverse", bound));

  blocker.reset();  // the port is free again: the next retry binds it
  DriverUnderTest driver(name);
  EXPECT_EQ(driver.boundPort("reverse"), port);
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  driver.joint_publisher_.publish(jointState({ 0, 0, 0, 0, 0, 0 }));
  EXPECT_TRUE(driver.readMode(ControlMode::SERVOJ));
  driver.disconnectRobot();
}

TEST(DriverLifecycle, ARobotSoftwareVersionTooOldForTheProgramIsRefusedUntilCorrected)
{
  LineRecorder<diagnostic_msgs::DiagnosticArray> diagnostics = diagnosticsOf("old_robot_driver");
  const std::string name = "/old_robot_driver";
  ros::NodeHandle driver_nh(name);
  rostest_helpers::setLoopbackServers(driver_nh);
  driver_nh.setParam("bind_retry_interval", 0.2);
  driver_nh.setParam("robot_software_version", "5.3.0");
  ASSERT_NO_FATAL_FAILURE(loadDriver(privateParam("manager", "/manager"), name));
  EXPECT_TRUE(waitFor([&] {
    return diagnostics.contains("2 servers not running: script sender: the robot program is not usable: "
                                "robot_software_version 5.3.0 is too old");
  })) << "diagnostics must report the version (level ERROR)";
  EXPECT_TRUE(diagnostics.contains("supports from 5.9.4 on"));
  int bound = 0;
  EXPECT_FALSE(driver_nh.getParam("bound_ports/script_sender", bound)) << "no program is served to that robot";

  dynamic_reconfigure::Reconfigure service;
  dynamic_reconfigure::StrParameter entry;
  entry.name = "robot_software_version";
  entry.value = "5.11.4";
  service.request.config.strs.push_back(entry);
  ASSERT_TRUE(ros::service::waitForService(name + "/set_parameters", ros::Duration(10.0)));
  ASSERT_TRUE(ros::service::call(name + "/set_parameters", service));
  DriverUnderTest driver(name);
  EXPECT_GT(driver.boundPort("script_sender"), 0) << "a supported version starts the servers";
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  driver.disconnectRobot();
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_driver_lifecycle");
}
