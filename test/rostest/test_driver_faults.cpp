// rostest checker for faults at ROS level: a robot that stops reading while the driver streams; SIGINT to a manager
// while it streams (the checker starts that manager itself with rosrun to read its exit status)
// (driver_faults.test).

#include "driver_under_test.h"

namespace ur_reverse_interface
{
namespace
{
using namespace driver_test;

TEST(DriverFaults, ARobotThatStopsReadingIsDroppedAndReportedWhileTheCallbacksStayResponsive)
{
  LineRecorder<rosgraph_msgs::Log> rosout("/rosout", [](const rosgraph_msgs::Log& message, Lines& lines) {
    lines.push_back(message.name + ": " + message.msg);
  });
  DriverUnderTest driver(privateParam("driver", "/driver"));
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot(4096));
  StreamingPublisher streaming(driver.joint_publisher_);
  ASSERT_TRUE(driver.readMode(ControlMode::SERVOJ));

  // From here on the robot reads nothing: its buffer and the driver's fill at 500 frames/s. Meanwhile every call
  // into the driver's callback queue must come back promptly.
  double slowest_call = 0;
  int calls = 0;
  ros::WallTime next_call = ros::WallTime::now();
  const bool dropped = waitFor(
      [&] {
        if (ros::WallTime::now() >= next_call)
        {
          next_call += ros::WallDuration(0.1);
          const ros::WallTime before = ros::WallTime::now();
          std_srvs::Trigger trigger;  // refused (no trajectory runs) but answered: that is all this needs
          EXPECT_TRUE(ros::service::call(driver.ns_ + "/cancel_trajectory", trigger));
          slowest_call = std::max(slowest_call, (ros::WallTime::now() - before).toSec());
          ++calls;
        }
        return !driver.running_.load();
      },
      ros::WallDuration(60.0));
  ASSERT_TRUE(dropped) << "the driver kept a robot that read nothing for 60 s";
  EXPECT_GT(calls, 5);
  EXPECT_LT(slowest_call, 1.0) << "a service call took " << slowest_call << " s while the robot was stalled";
  EXPECT_TRUE(waitFor([&] { return rosout.contains("did not read its socket"); })) << "the drop must be logged";

  // The robot's socket holds what was queued, then ends: the driver closed it.
  uint8_t buffer[4096];
  std::size_t received = 0;
  ReadResult result = ReadResult::OK;
  while (result == ReadResult::OK)
  {
    result = driver.reverse_.readSome(buffer, sizeof(buffer), received, FRAME_WAIT);
  }
  EXPECT_EQ(result, ReadResult::CLOSED);
  const uint64_t published = streaming.published();
  EXPECT_TRUE(waitFor([&] { return streaming.published() > published + 20; })) << "the publisher must not block";

  // A robot that reads again is served again.
  driver.trajectory_.close();
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  EXPECT_TRUE(driver.readMode(ControlMode::SERVOJ)) << "streaming must resume after the reconnect";
}

/// Starts a program with @p arguments (searched on PATH); its pid, or -1.
pid_t spawn(const std::vector<std::string>& arguments)
{
  std::vector<char*> argv;
  for (const std::string& argument : arguments)
  {
    argv.push_back(const_cast<char*>(argument.c_str()));
  }
  argv.push_back(nullptr);
  pid_t pid = -1;
  return posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) == 0 ? pid : -1;
}

/// Waits up to @p timeout for @p pid to end; true with its wait status when it did.
bool waitForExit(pid_t pid, ros::WallDuration timeout, int& status)
{
  return waitFor([&] { return waitpid(pid, &status, WNOHANG) == pid; }, timeout);
}

TEST(DriverFaults, SigintToTheManagerWhileStreamingEndsTheProcessCleanly)
{
  // The test starts the manager itself so that it can signal it and read its exit status.
  const std::string manager = "/sigint_manager";
  const std::string name = "/sigint_driver";
  ros::NodeHandle driver_nh(name);
  rostest_helpers::setLoopbackServers(driver_nh);
  const pid_t pid = spawn({ "rosrun", "nodelet", "nodelet", "manager", "__name:=sigint_manager" });
  ASSERT_GT(pid, 0) << "cannot start a nodelet manager";
  struct KillOnFailure
  {
    pid_t pid;
    ~KillOnFailure()
    {
      if (::kill(pid, 0) == 0)
      {
        ::kill(pid, SIGKILL);
        int status = 0;
        ::waitpid(pid, &status, 0);
      }
    }
  } cleanup{ pid };
  ASSERT_TRUE(ros::service::waitForService(manager + "/load_nodelet", ros::Duration(20.0)));
  ASSERT_NO_FATAL_FAILURE(loadDriver(manager, name));

  DriverUnderTest driver(name);
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  StreamingPublisher streaming(driver.joint_publisher_);
  ASSERT_TRUE(driver.readMode(ControlMode::SERVOJ));
  // About 150 frames in 0.3 s at 500 Hz; fewer read where a loaded machine delays this reader.
  ASSERT_GT(driver.readFor(ros::WallDuration(0.3)).size(), 30u);

  ASSERT_EQ(::kill(pid, SIGINT), 0);
  const ros::WallTime signalled = ros::WallTime::now();
  uint8_t buffer[4096];
  std::size_t received = 0;
  ReadResult result = ReadResult::OK;
  while (result == ReadResult::OK)
  {
    result = driver.reverse_.readSome(buffer, sizeof(buffer), received, FRAME_WAIT);
  }
  EXPECT_EQ(result, ReadResult::CLOSED) << "the robot's connection must end, not go silent";
  EXPECT_LT((ros::WallTime::now() - signalled).toSec(), 5.0);
  int status = 0;
  ASSERT_TRUE(waitForExit(pid, ros::WallDuration(15.0), status)) << "the manager did not exit within 15 s of SIGINT";
  EXPECT_TRUE(WIFEXITED(status)) << "the manager died of signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 0) << "exit status of the manager";
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_driver_faults");
}
