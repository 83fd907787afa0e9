// rostest checker for a stall of the nodelet manager (manager_stall.test): the manager process is stopped for 6 s
// (SIGSTOP, SIGCONT), longer than the bond's heartbeat timeout; the driver must be there afterwards, serving a robot,
// both in a manager of its own and in a shared one.

#include <bond/Status.h>
#include <nodelet/NodeletList.h>
#include <signal.h>

#include <optional>
#include <set>

#include "driver_under_test.h"

namespace ur_reverse_interface
{
namespace
{
using namespace driver_test;

constexpr double STALL_SECONDS = 6.0;

/// Whether @p manager lists @p driver; nothing when it did not answer (a manager just resumed on a loaded machine may
/// not, for a moment: that is no unload).
std::optional<bool> driverListed(const std::string& manager, const std::string& driver)
{
  nodelet::NodeletList list;
  if (!ros::service::call(manager + "/list", list))
  {
    return std::nullopt;
  }
  return std::find(list.response.nodelets.begin(), list.response.nodelets.end(), driver) !=
         list.response.nodelets.end();
}
bool driverLoaded(const std::string& manager, const std::string& driver)
{
  return driverListed(manager, driver) == std::optional<bool>(true);
}
bool driverUnloaded(const std::string& manager, const std::string& driver)
{
  return driverListed(manager, driver) == std::optional<bool>(false);
}

/// The instances that heartbeat on the bond of @p driver with @p manager (the loader and the manager when it is
/// formed).
class BondWatch
{
public:
  BondWatch(const std::string& manager, const std::string& driver) : shared_(boost::make_shared<Shared>())
  {
    Shared* const shared = shared_.get();
    subscriber_ = ros::NodeHandle().subscribe<bond::Status>(
        manager + "/bond", 100,
        [shared, driver](const bond::Status::ConstPtr& status) {
          // nodelet names a loader's bond "<nodelet name>_<random id>".
          if (status->id.rfind(driver + "_", 0) == 0 && status->active)
          {
            std::lock_guard<std::mutex> lock(shared->mutex);
            shared->instances.insert(status->instance_id);
          }
        },
        shared_);
  }
  std::size_t instances() const
  {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    return shared_->instances.size();
  }

private:
  struct Shared
  {
    mutable std::mutex mutex;
    std::set<std::string> instances;
  };
  boost::shared_ptr<Shared> shared_;
  ros::Subscriber subscriber_;
};

/// The robot connects, sends a joint velocity command and reads the SPEEDJ frame that carries it.
void expectADriverThatStreams(const std::string& driver_namespace)
{
  DriverUnderTest driver(driver_namespace);
  ASSERT_NO_FATAL_FAILURE(driver.connectRobot());
  driver.joint_publisher_.publish(jointState({}, { 0, 0, 0, 0, 0, 0.2 }));
  const auto frame = driver.readMode(ControlMode::SPEEDJ);
  ASSERT_TRUE(frame) << driver_namespace << ": no SPEEDJ frame";
  EXPECT_EQ((*frame)[4], wire(0.2));
  driver.disconnectRobot();
}

/// Stops the process of @p manager for STALL_SECONDS; the stall is the stimulus, not a wait for a condition.
void stall(const std::string& manager)
{
  const int pid = rostest_helpers::nodePid(manager);
  ASSERT_GT(pid, 0) << "cannot find the process of " << manager;
  ASSERT_EQ(kill(pid, SIGSTOP), 0) << "cannot stop " << manager;
  ros::WallDuration(STALL_SECONDS).sleep();
  ASSERT_EQ(kill(pid, SIGCONT), 0) << "cannot resume " << manager;
}

/// The driver @p driver in @p manager, loaded by a shipped launch file: no bond, loaded through a stall, and the same
/// instance serves a robot afterwards.
void expectTheDriverSurvivesAStall(const std::string& manager, const std::string& driver)
{
  ASSERT_TRUE(waitFor([&] { return driverLoaded(manager, driver); }));
  const BondWatch bond(manager, driver);
  ASSERT_NO_FATAL_FAILURE(expectADriverThatStreams(driver));
  // A bond heartbeats once a second: three seconds without a heartbeat show there is none.
  EXPECT_FALSE(waitFor([&] { return bond.instances() > 0; }, ros::WallDuration(3.0)))
      << "the driver is bonded to " << manager << ": a stall of the manager would unload it";
  int port_before = 0;
  ASSERT_TRUE(ros::param::get(driver + "/bound_ports/reverse", port_before));
  ASSERT_NO_FATAL_FAILURE(stall(manager));
  // No bond: nothing breaks, the driver is never unloaded. Give a broken bond the time it would need to act.
  EXPECT_FALSE(waitFor([&] { return driverUnloaded(manager, driver); }, ros::WallDuration(3.0)))
      << "the driver was unloaded after the stall";
  ASSERT_TRUE(waitFor([&] { return driverLoaded(manager, driver); })) << "the manager does not list the driver";
  int port_after = 0;
  ASSERT_TRUE(ros::param::get(driver + "/bound_ports/reverse", port_after));
  EXPECT_EQ(port_after, port_before) << "the same driver instance, with the ports it had";
  ASSERT_NO_FATAL_FAILURE(expectADriverThatStreams(driver));
}

TEST(ManagerStall, TheDriverInAManagerOfItsOwnStaysLoaded)
{
  expectTheDriverSurvivesAStall("/own/manager", "/own/ur_reverse_interface");
}

TEST(ManagerStall, TheDriverInASharedManagerStaysLoaded)
{
  expectTheDriverSurvivesAStall("/shared/manager", "/shared/ur_reverse_interface");
}

}  // namespace
}  // namespace ur_reverse_interface

int main(int argc, char** argv)
{
  return ur_reverse_interface::rostest_helpers::runChecker(argc, argv, "test_manager_stall");
}
