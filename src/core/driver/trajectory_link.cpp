#include "ur_reverse_interface/core/driver/trajectory_link.h"

#include <limits>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr const char* LOST_ON_RESTART =
    "the driver restarted its servers for new settings while the trajectory ran; the robot program must reconnect";
constexpr const char* LOST_ON_STOP = "the driver stopped its servers while the trajectory ran";
}  // namespace

TrajectoryLink::TrajectoryLink(std::shared_ptr<IoThread> io_thread, const ServerSupervisor& servers,
                               const RobotStateLink& robot_state, LogHandler log_handler,
                               TrajectoryRunner::Callbacks callbacks)
  : io_thread_(std::move(io_thread)),
    servers_(servers),
    robot_state_(robot_state),
    runner_(std::move(log_handler), std::move(callbacks)),
    cancel_answers_(*io_thread_, [this] { onCancelAnswersDue(); })
{
}

TrajectoryLink::~TrajectoryLink()
{
  close();
}

void TrajectoryLink::close()
{
  io_thread_->runAndWait([this] {
    closed_ = true;
    cancel_answers_.cancel();
  });
}

Status TrajectoryLink::execute(const std::vector<TrajectoryPoint>& points, uint64_t owner)
{
  if (points.empty() || points.size() > static_cast<std::size_t>(std::numeric_limits<int32_t>::max()))
  {
    runner_.refused();
    return Status::failure("a trajectory needs between 1 and 2^31-1 points, not " + std::to_string(points.size()));
  }
  std::lock_guard<std::mutex> one_trajectory_at_a_time(trajectory_mutex_);
  // Asked before the servers' lock is taken: it waits for the I/O thread, whose handlers take that lock.
  const std::optional<rtde::RobotState> state = robot_state_.state();
  std::optional<Vector6d> arm_target;
  if (state && state->has(rtde::OutputVariable::TARGET_Q) && rtde::jointTargetsAtRest(*state).value_or(false))
  {
    arm_target = state->target_q;
  }
  return servers_.withServers([&](const RunningServers& running) {
    if (!running.servers)
    {
      runner_.refused();
      return running.down();
    }
    return runner_.start(*running.servers, points, owner, arm_target, running.settings.program.max_joint_speed);
  });
}

Status TrajectoryLink::cancel()
{
  return servers_.withServers([this](const RunningServers& running) {
    return running.servers ? cancelOn(running.servers->loop()) : running.down();
  });
}

Status TrajectoryLink::cancelOf(uint64_t owner)
{
  std::lock_guard<std::mutex> no_start_meanwhile(trajectory_mutex_);
  return servers_.withServers([&](const RunningServers& running) {
    if (!running.servers || running.servers->loop().newestOutstandingTrajectory() != owner)
    {
      return Status::success();  // nothing of the owner's is left to cancel
    }
    return cancelOn(running.servers->loop());
  });
}

Status TrajectoryLink::cancelOn(StreamingLoop& loop)
{
  const Status sent = loop.cancelTrajectory();
  if (sent.ok())
  {
    io_thread_->post([this] { armCancelAnswers(); });
  }
  return sent;
}

void TrajectoryLink::armCancelAnswers()
{
  if (closed_)
  {
    return;
  }
  // The timer is left as it is when an answer comes: due early, it finds nothing overdue and is armed again for what
  // is still owed.
  cancel_answers_.armAtOrCancel(servers_.withServers([](const RunningServers& running) {
    return running.servers ? running.servers->loop().cancelAnswerDue() : std::nullopt;
  }));
}

void TrajectoryLink::onCancelAnswersDue()
{
  if (closed_)
  {
    return;
  }
  servers_.withServers([&](const RunningServers& running) {
    if (running.servers)
    {
      runner_.endUnansweredCancels(*running.servers, IoTimer::Clock::now());
    }
  });
  armCancelAnswers();
}

void TrajectoryLink::onResult(ServerGeneration& servers, TrajectoryResult result)
{
  runner_.onResult(servers, result);
}

void TrajectoryLink::lost(const std::vector<uint64_t>& owners, const std::string& reason)
{
  runner_.lost(owners, reason);
}

void TrajectoryLink::endedBySafetyStop(const std::vector<uint64_t>& owners, int32_t mode)
{
  runner_.endedBySafetyStop(owners, rtde::safetyModeName(mode));
}

void TrajectoryLink::onServersClosed(const std::vector<uint64_t>& owners, bool stopped)
{
  if (!owners.empty())
  {
    // On the I/O thread, where every other result is delivered: the owner gets them one at a time, in order.
    io_thread_->runAndWait([&] { runner_.lost(owners, stopped ? LOST_ON_STOP : LOST_ON_RESTART); });
  }
}

TrajectoryCounters TrajectoryLink::counters() const
{
  return runner_.counters();
}

}  // namespace core
}  // namespace ur_reverse_interface
