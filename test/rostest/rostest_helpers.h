// Helpers shared by the rostest checkers.
#pragma once

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <nodelet/NodeletLoad.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <xmlrpcpp/XmlRpc.h>

#include <algorithm>
#include <atomic>
#include <boost/make_shared.hpp>
#include <boost/shared_ptr.hpp>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "node_pid.h"
#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/URScriptProgramState.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace rostest_helpers
{
/// Polls @p condition every 5 ms until it holds, @p timeout passes or ROS shuts down.
inline bool waitFor(const std::function<bool()>& condition, ros::WallDuration timeout = ros::WallDuration(10.0))
{
  const ros::WallTime deadline = ros::WallTime::now() + timeout;
  while (!condition())
  {
    if (ros::WallTime::now() > deadline || !ros::ok())
    {
      return false;
    }
    ros::WallDuration(0.005).sleep();
  }
  return true;
}

/**
 * @brief Subscribes @p nh to @p topic, handing each message to @p store with @p shared, under @p shared's mutex.
 *
 * @p shared is the callback's tracked object: ROS keeps it alive while the callback runs and skips the callback once
 * it is gone, so the callback can reach no finished test's state.
 */
template <typename Message, typename Shared, typename Store>
ros::Subscriber subscribeLocked(ros::NodeHandle nh, const std::string& topic, uint32_t queue_size,
                                const boost::shared_ptr<Shared>& shared, Store store)
{
  Shared* const raw = shared.get();
  return nh.subscribe<Message>(
      topic, queue_size,
      [raw, store](const typename Message::ConstPtr& message) {
        std::lock_guard<std::mutex> lock(raw->mutex);
        store(*raw, *message);
      },
      shared);
}

/// A joint command in the driver's default joint order.
inline sensor_msgs::JointState jointCommandOf(const std::vector<double>& positions,
                                              const std::vector<double>& velocities)
{
  sensor_msgs::JointState message;
  message.name = mapping::defaultJointNames();
  message.position = positions;
  message.velocity = velocities;
  return message;
}

/**
 * @brief What a topic brought since the recorder was made: @p keep turns each message into items (none, one or
 *        several), kept while the test runs.
 *
 * ROS keeps the items alive while a callback runs and skips the callbacks once they are gone (a tracked object), so
 * a recorder may go out of scope while messages still arrive.
 */
template <typename Message, typename Item>
class TopicRecorder
{
public:
  using Keep = std::function<void(const Message&, std::vector<Item>&)>;

  TopicRecorder(const std::string& topic, Keep keep)
  {
    subscriber_ =
        subscribeLocked<Message>(ros::NodeHandle(), topic, 1000, shared_,
                                 [keep](Shared& shared, const Message& message) { keep(message, shared.items); });
  }
  std::vector<Item> items() const
  {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    return shared_->items;
  }
  std::size_t count() const
  {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    return shared_->items.size();
  }
  /// The newest item, or a default one before any came.
  Item latest() const
  {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    return shared_->items.empty() ? Item() : shared_->items.back();
  }
  bool connected() const
  {
    return subscriber_.getNumPublishers() > 0;
  }

private:
  struct Shared
  {
    std::mutex mutex;
    std::vector<Item> items;
  };
  boost::shared_ptr<Shared> shared_ = boost::make_shared<Shared>();
  ros::Subscriber subscriber_;
};

/// Every message of a topic.
template <typename Message>
class MessageRecorder : public TopicRecorder<Message, Message>
{
public:
  explicit MessageRecorder(const std::string& topic)
    : TopicRecorder<Message, Message>(
          topic, [](const Message& message, std::vector<Message>& kept) { kept.push_back(message); })
  {
  }
  std::vector<Message> messages() const
  {
    return this->items();
  }
};

/// Lines a LineRecorder keeps.
using Lines = std::vector<std::string>;

/// Lines taken from every message of a topic.
template <typename Message>
class LineRecorder : public TopicRecorder<Message, std::string>
{
public:
  /// @p extract appends the lines of one message.
  LineRecorder(const std::string& topic, std::function<void(const Message&, Lines&)> extract)
    : TopicRecorder<Message, std::string>(topic, std::move(extract))
  {
  }
  /// True when a line so far contains @p text.
  bool contains(const std::string& text) const
  {
    const Lines lines = this->items();
    return std::any_of(lines.begin(), lines.end(),
                       [&](const std::string& line) { return line.find(text) != std::string::npos; });
  }
};

/// "LEVEL message" of every /diagnostics status whose name contains @p status_name_part.
inline LineRecorder<diagnostic_msgs::DiagnosticArray> diagnosticsOf(const std::string& status_name_part)
{
  return LineRecorder<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", [status_name_part](const diagnostic_msgs::DiagnosticArray& message, Lines& lines) {
        for (const auto& status : message.status)
        {
          if (status.name.find(status_name_part) != std::string::npos)
          {
            lines.push_back(std::to_string(status.level) + " " + status.message);
          }
        }
      });
}

/// Parameters of a driver under test whose servers listen on free loopback ports.
inline void setLoopbackServers(ros::NodeHandle& driver_nh)
{
  driver_nh.setParam("reverse_port", 0);
  driver_nh.setParam("trajectory_port", 0);
  driver_nh.setParam("script_sender_port", 0);
  driver_nh.setParam("script_command_port", 0);
  driver_nh.setParam("bind_address", "127.0.0.1");
}

/// Loads a driver nodelet named @p name into @p manager through its load_nodelet service.
inline void loadDriver(const std::string& manager, const std::string& name)
{
  nodelet::NodeletLoad load;
  load.request.name = name;
  load.request.type = "ur_reverse_interface/ReverseInterfaceNodelet";
  ASSERT_TRUE(ros::service::call(manager + "/load_nodelet", load)) << manager << " did not answer";
  ASSERT_TRUE(load.response.success) << manager << " could not load " << name;
}

/// The wire integer of a value, computed independently of the codec: round(value * 1e6).
inline int32_t wire(double value)
{
  return static_cast<int32_t>(std::lround(value * core::MULT_JOINTSTATE));
}

/// Waits for the service @p ns/@p name, calls it with @p request and returns the response; a failure is a test failure.
template <typename Service>
typename Service::Response callService(const std::string& ns, const std::string& name,
                                       const typename Service::Request& request = {})
{
  Service service;
  service.request = request;
  EXPECT_TRUE(ros::service::waitForService(ns + "/" + name, ros::Duration(10.0))) << name;
  EXPECT_TRUE(ros::service::call(ns + "/" + name, service)) << name;
  return service.response;
}

/// A test of a driver and its simulated robot: their namespaces come from the checker's private parameters driver
/// (default /driver) and robot (default /robot).
class CellTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    ros::NodeHandle private_nh("~");
    driver_ = private_nh.param<std::string>("driver", "/driver");
    robot_ = private_nh.param<std::string>("robot", "/robot");
  }

  static inline std::string driver_;
  static inline std::string robot_;
};

/// One driver and its simulated robot, seen from outside: commands in, joint_states and program_state out.
struct RobotUnderTest
{
  RobotUnderTest(const std::string& driver_namespace, const std::string& robot_namespace)
    : driver(driver_namespace), robot(robot_namespace), state(boost::make_shared<State>())
  {
    State* const shared = state.get();
    running_subscriber = nh.subscribe<std_msgs::Bool>(
        driver + "/robot_program_running", 10,
        [shared](const std_msgs::Bool::ConstPtr& m) { shared->running = m->data; }, state);
    joints_subscriber = subscribeLocked<sensor_msgs::JointState>(
        nh, robot + "/joint_states", 10, state,
        [](State& locked, const sensor_msgs::JointState& m) { locked.joints = m; });
    state_subscriber = subscribeLocked<URScriptProgramState>(
        nh, robot + "/program_state", 10, state,
        [](State& locked, const URScriptProgramState& m) { locked.step_time = m.step_time; });
    commands = nh.advertise<sensor_msgs::JointState>(driver + "/joint_command", 10);
  }

  std::vector<double> positions()
  {
    std::lock_guard<std::mutex> lock(state->mutex);
    return state->joints.position;
  }
  std::vector<double> velocities()
  {
    std::lock_guard<std::mutex> lock(state->mutex);
    return state->joints.velocity;
  }
  double stepTime()
  {
    std::lock_guard<std::mutex> lock(state->mutex);
    return state->step_time;
  }

  struct State
  {
    std::atomic<bool> running{ false };
    std::mutex mutex;
    sensor_msgs::JointState joints;
    double step_time = 0.0;
  };
  std::string driver;
  std::string robot;
  ros::NodeHandle nh;
  boost::shared_ptr<State> state;
  ros::Subscriber running_subscriber;
  ros::Subscriber joints_subscriber;
  ros::Subscriber state_subscriber;
  ros::Publisher commands;
};

/**
 * @brief A driver reading its simulated robot's state: each test starts with the program connected and the RTDE stream
 *        up.
 *
 * The simulated controller's RTDE interface listens on a free port (rtde_port 0), so suites that run at once on one
 * machine never meet; once it is known (the robot's bound_ports/rtde), the checker loads the driver itself into the
 * manager its private parameter manager names, with the parameters the launch file put in the driver's namespace.
 */
class RobotStateCellTest : public CellTest
{
protected:
  static void SetUpTestSuite()
  {
    CellTest::SetUpTestSuite();
    static bool loaded = false;  // once per checker: its suites share the driver
    if (loaded)
    {
      return;
    }
    int rtde_port = 0;
    ASSERT_TRUE(waitFor([&] { return ros::param::get(robot_ + "/bound_ports/rtde", rtde_port) && rtde_port > 0; },
                        ros::WallDuration(30.0)))
        << robot_ << " never bound its RTDE interface";
    ros::param::set(driver_ + "/rtde_port", rtde_port);
    ros::NodeHandle private_nh("~");
    const std::string manager = private_nh.param<std::string>("manager", "/driver_manager");
    const std::string name = driver_.substr(driver_.rfind('/') + 1);
    // The manager's threads before the driver: it answers load_nodelet once it is up.
    ASSERT_TRUE(ros::service::waitForService(manager + "/load_nodelet", ros::Duration(30.0))) << manager;
    manager_pid_ = nodePid(manager);
    manager_threads_before_driver_ = threadsOf(manager_pid_);
    ASSERT_NO_FATAL_FAILURE(loadDriver(manager, name));
    loaded = true;
  }

  void SetUp() override
  {
    robot_under_test = std::make_unique<RobotUnderTest>(driver_, robot_);
    ASSERT_TRUE(waitFor([&] { return robot_under_test->state->running.load(); }, ros::WallDuration(30.0)))
        << "the robot program never connected";
    ASSERT_TRUE(waitFor([&] { return status.count() > 0 && status.latest().streaming; }))
        << "no robot_status with a streaming RTDE";
  }
  std::unique_ptr<RobotUnderTest> robot_under_test;
  MessageRecorder<RobotStatus> status{ "/driver/robot_status" };
  /// The manager's process and its threads before it loaded the driver.
  static inline int manager_pid_ = -1;
  static inline std::map<int, std::string> manager_threads_before_driver_;
};

/// The main() of a rostest checker: gtest and ROS set up, callbacks on two background threads, every test run.
inline int runChecker(int argc, char** argv, const char* node_name)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, node_name);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  spinner.stop();
  ros::shutdown();
  return result;
}

}  // namespace rostest_helpers
}  // namespace ur_reverse_interface
