#include "ur_reverse_interface/core/driver/tool_contact.h"

#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr const char* IN_CONTACT_REASON =
    "the tool is in contact: the robot holds and ignores motion until tool contact is ended (end_tool_contact)";
}  // namespace

const char* toString(ToolContactState state)
{
  switch (state)
  {
    case ToolContactState::OFF:
      return "OFF";
    case ToolContactState::WATCHING:
      return "WATCHING";
    case ToolContactState::ENDING:
      return "ENDING";
    case ToolContactState::IN_CONTACT:
      return "IN_CONTACT";
  }
  return "unknown";
}

ToolContact::ToolContact(std::chrono::milliseconds step_time, std::chrono::milliseconds confirmation_timeout,
                         LogHandler log_handler, Callbacks callbacks)
  : step_time_(step_time),
    log_handler_(std::move(log_handler)),
    callbacks_(std::move(callbacks)),
    end_watch_(confirmation_timeout)
{
}

Status ToolContact::refuse(const std::string& reason)
{
  ++counters_.refused_requests;
  return Status::failure(reason);
}

void ToolContact::setState(ToolContactState state)
{
  state_ = state;
  state_view_ = state;
}

Status ToolContact::start(ToolContactRobot* robot, const std::string& no_robot_reason)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (!robot)
  {
    return refuse(no_robot_reason);
  }
  if (state_ == ToolContactState::IN_CONTACT)
  {
    return refuse("tool contact detection not started: the tool is still in contact from the last one; end it first");
  }
  if (state_ != ToolContactState::OFF)
  {
    return refuse(std::string("tool contact detection not started: it is already on (") + toString(state_) + ")");
  }
  if (step_time_ >= CB3_STEP_TIME)
  {
    return refuse("tool contact detection needs an e-Series robot (tool_contact); this driver runs a CB3 (step time " +
                  std::to_string(step_time_.count()) + " ms)");
  }
  const Status sent = robot->sendToolContactStart();
  if (!sent.ok())
  {
    ++counters_.refused_requests;
    return sent;
  }
  setState(ToolContactState::WATCHING);
  return sent;
}

Status ToolContact::end(ToolContactRobot* robot, const std::string& no_robot_reason, bool also_in_contact,
                        Clock::time_point now)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (!robot)
  {
    return refuse(no_robot_reason);
  }
  switch (state_)
  {
    case ToolContactState::OFF:
      return refuse("no tool contact detection to end: it is off");
    case ToolContactState::ENDING:
      return refuse("tool contact detection is already ending; the robot's answer is due");
    case ToolContactState::IN_CONTACT:
      if (!also_in_contact)
      {
        return refuse("the robot reported a contact: the tool is in contact until end_tool_contact");
      }
      break;
    case ToolContactState::WATCHING:
      break;
  }
  const Status sent = robot->sendToolContactEnd();
  if (!sent.ok())
  {
    ++counters_.refused_requests;
    return sent;
  }
  if (state_ == ToolContactState::WATCHING)
  {
    setState(ToolContactState::ENDING);
    end_watch_.requested(now);
    if (callbacks_.on_answer_due && end_watch_.due())
    {
      callbacks_.on_answer_due(*end_watch_.due());
    }
    return sent;
  }
  setState(ToolContactState::OFF);
  robot->releaseToolContactHold();
  logTo(log_handler_, LogLevel::INFO, "tool contact ended: motion commands are taken again");
  return sent;
}

void ToolContact::onResult(ToolContactResult result, ToolContactRobot& robot)
{
  // The callback runs under the lock: a result reaches the owner before the next detection can start.
  std::lock_guard<std::mutex> lock(mutex_);
  if (answers_abandoned_ > 0)
  {
    // Answers come in order: this is the one to an END no longer waited for, not the current detection's.
    --answers_abandoned_;
    logTo(log_handler_, LogLevel::INFO,
          std::string("the robot reported ") + toString(result) +
              " for a tool contact detection the driver had already ended (its end was not answered in time); "
              "ignored");
    return;
  }
  if (state_ != ToolContactState::WATCHING && state_ != ToolContactState::ENDING)
  {
    ++counters_.unexpected_results;
    unexpected_result_throttle_.log(log_handler_, LogLevel::WARN, [&] {
      return std::string("the robot reported a tool contact result (") + toString(result) +
             ") while no detection was on; ignored";
    });
    return;
  }
  end_watch_.clear();
  if (result == ToolContactResult::SUCCESS)
  {
    // The robot stopped and ignores motion frames; the command that ran must not resume, and no new one is taken until
    // the contact is ended. Also when the contact came just before an end (ENDING): the robot then left the contact
    // itself, but the command that pressed the tool on must still not go on.
    ++counters_.contacts;
    robot.holdForToolContact(IN_CONTACT_REASON);
    setState(ToolContactState::IN_CONTACT);
    logTo(log_handler_, LogLevel::INFO,
          "tool contact: the robot stopped and went back to where the contact began; motion is held until tool "
          "contact is ended");
  }
  else
  {
    setState(ToolContactState::OFF);
    logTo(log_handler_, LogLevel::INFO, "tool contact detection ended without a contact");
  }
  if (callbacks_.on_result)
  {
    callbacks_.on_result(result, "");
  }
}

void ToolContact::lost(const std::string& reason, ToolContactRobot* robot)
{
  std::lock_guard<std::mutex> lock(mutex_);
  answers_abandoned_ = 0;  // the connection went: no late answer can come
  endLocked(reason, robot);
}

void ToolContact::checkAnswer(Clock::time_point now, ToolContactRobot* robot)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const std::optional<ConfirmationWatch::Overdue> overdue = end_watch_.takeOverdue(now);
  if (!overdue || state_ != ToolContactState::ENDING)
  {
    return;
  }
  ++counters_.ends_unconfirmed;
  // Its answer, should it still come, is taken for this detection, not for the next one.
  ++answers_abandoned_;
  endLocked("the robot did not answer the end of tool contact detection within " +
                std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(overdue->timeout).count()) +
                " ms (confirmation_timeout): the driver ended it; a result the robot still sends for it is ignored",
            robot);
}

void ToolContact::endLocked(const std::string& reason, ToolContactRobot* robot)
{
  const ToolContactState before = state_;
  if (before == ToolContactState::OFF)
  {
    return;
  }
  end_watch_.clear();
  logTo(log_handler_, LogLevel::WARN, std::string("tool contact detection (") + toString(before) + ") ends: " + reason);
  setState(ToolContactState::OFF);
  if (robot)
  {
    robot->releaseToolContactHold();
  }
  if (before == ToolContactState::IN_CONTACT)
  {
    return;  // its result was delivered
  }
  ++counters_.lost;
  if (callbacks_.on_result)
  {
    callbacks_.on_result(ToolContactResult::CANCELED, reason);
  }
}

std::optional<ToolContact::Clock::time_point> ToolContact::answerDue() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return end_watch_.due();
}

void ToolContact::setConfirmationTimeout(std::chrono::milliseconds timeout)
{
  std::lock_guard<std::mutex> lock(mutex_);
  end_watch_.setTimeout(timeout);
}

ToolContactState ToolContact::state() const
{
  return state_view_;
}

ToolContactCounters ToolContact::counters() const
{
  return counters_;
}

}  // namespace core
}  // namespace ur_reverse_interface
