// rostest checker for two drivers for two robots in one manager (two_drivers.test), an e-Series and a CB3, each robot a
// simulated controller running the program its driver serves. Parameters (private): driver, robot (default
// /robot_a/...), second_driver, second_robot (default /robot_b/...).

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include <algorithm>
#include <atomic>
#include <boost/make_shared.hpp>
#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include "rostest_helpers.h"
#include "ur_reverse_interface/URScriptProgramState.h"

namespace ur_reverse_interface
{
namespace
{
using rostest_helpers::jointCommandOf;
using rostest_helpers::RobotUnderTest;
using rostest_helpers::waitFor;

TEST(TwoRobots, DiagnosticsTellTheDriversApartByHardwareId)
{
  ros::NodeHandle private_nh("~");
  const std::vector<std::string> drivers{ private_nh.param<std::string>("driver", "/robot_a/driver"),
                                          private_nh.param<std::string>("second_driver", "/robot_b/driver") };
  struct Seen
  {
    std::mutex mutex;
    std::map<std::string, std::string> hardware_ids;  // by driver
  };
  // A tracked object: ROS keeps it alive while a callback runs and skips the callbacks once it is gone.
  const auto seen = boost::make_shared<Seen>();
  Seen* const raw = seen.get();
  ros::Subscriber subscriber = ros::NodeHandle().subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100,
      [raw, drivers](const diagnostic_msgs::DiagnosticArray::ConstPtr& message) {
        std::lock_guard<std::mutex> lock(raw->mutex);
        for (const auto& status : message->status)
        {
          if (status.message == "Node starting up")
          {
            // diagnostic_updater's placeholder when a task is added, published without the hardware id.
            continue;
          }
          for (const std::string& driver : drivers)
          {
            if (status.name.find(driver.substr(1)) != std::string::npos)
            {
              raw->hardware_ids[driver] = status.hardware_id;
            }
          }
        }
      },
      seen);
  ASSERT_TRUE(rostest_helpers::waitFor([&] {
    std::lock_guard<std::mutex> lock(seen->mutex);
    return seen->hardware_ids.size() == 2;
  })) << "diagnostics from both drivers";
  std::lock_guard<std::mutex> lock(seen->mutex);
  EXPECT_EQ(seen->hardware_ids[drivers[0]], "UR arm of " + drivers[0]);
  EXPECT_EQ(seen->hardware_ids[drivers[1]], "UR arm of " + drivers[1]);
}

TEST(TwoRobots, EachDriverMovesOnlyItsOwnArmInOneManager)
{
  ros::NodeHandle private_nh("~");
  RobotUnderTest first(private_nh.param<std::string>("driver", "/robot_a/driver"),
                       private_nh.param<std::string>("robot", "/robot_a/robot"));
  RobotUnderTest second(private_nh.param<std::string>("second_driver", "/robot_b/driver"),
                        private_nh.param<std::string>("second_robot", "/robot_b/robot"));
  for (RobotUnderTest* robot : { &first, &second })
  {
    ASSERT_TRUE(waitFor(
        [&] {
          return robot->state->running.load() && robot->positions().size() == 6 &&
                 robot->commands.getNumSubscribers() > 0;
        },
        ros::WallDuration(30.0)))
        << robot->driver << ": the robot program did not connect";
  }
  EXPECT_TRUE(waitFor([&] { return first.stepTime() == 0.002 && second.stepTime() == 0.008; }))
      << "an e-Series and a CB3 controller";
  const std::vector<double> first_start = first.positions();
  const std::vector<double> second_start = second.positions();
  ros::WallRate rate(50.0);
  for (int i = 0; i < 15; ++i)
  {
    first.commands.publish(jointCommandOf({}, { 0.1, 0, 0, 0, 0, 0 }));
    second.commands.publish(jointCommandOf({}, { 0, -0.1, 0, 0, 0, 0 }));
    rate.sleep();
  }
  for (RobotUnderTest* robot : { &first, &second })
  {
    ASSERT_TRUE(waitFor([&] {
      const std::vector<double> v = robot->velocities();
      return v.size() == 6 && std::all_of(v.begin(), v.end(), [](double x) { return std::fabs(x) < 1e-6; });
    })) << robot->robot
        << ": the arm did not come to rest";
  }
  const std::vector<double> first_end = first.positions();
  const std::vector<double> second_end = second.positions();
  // 0.3 s of commands plus the 100 ms command timeout at 0.1 rad/s: about 0.04 rad on an idle machine (less where a
  // loaded one makes the controllers drop steps), each on its own joint only: the isolation is the point.
  EXPECT_GT(first_end[0] - first_start[0], 0.005);
  EXPECT_NEAR(first_end[1], first_start[1], 1e-9) << "the second driver's command moved the first arm";
  EXPECT_LT(second_end[1] - second_start[1], -0.005);
  EXPECT_NEAR(second_end[0], second_start[0], 1e-9) << "the first driver's command moved the second arm";
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_two_drivers");
}
