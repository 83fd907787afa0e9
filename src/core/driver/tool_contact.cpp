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

ToolContact::Request ToolContact::takeRequest(const Status& sent)
{
  const Request request = request_;
  request_ = Request::NONE;
  if (request != Request::NONE && !sent.ok())
  {
    ++counters_.refused_requests;
  }
  return request;
}

Status ToolContact::beginStart()
{
  if (request_ != Request::NONE)
  {
    return refuse("tool contact detection not started: a tool contact start or end is being sent");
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
  request_ = Request::START;
  setState(ToolContactState::WATCHING);
  return Status::success();
}

void ToolContact::finishStart(const Status& sent)
{
  const Request request = takeRequest(sent);
  const std::optional<std::string> lost_because = std::move(start_lost_because_);
  start_lost_because_.reset();
  if (request != Request::START)
  {
    return;
  }
  if (!sent.ok())
  {
    if (state_ == ToolContactState::WATCHING)
    {
      setState(ToolContactState::OFF);  // nothing was sent, so nothing can have answered: as if it had not begun
    }
    return;
  }
  if (lost_because)
  {
    ++counters_.lost;
    if (callbacks_.on_result)
    {
      callbacks_.on_result(ToolContactResult::CANCELED, *lost_because);
    }
  }
}

Status ToolContact::beginEnd(bool also_in_contact)
{
  if (request_ != Request::NONE)
  {
    return refuse("tool contact detection not ended: a tool contact start or end is being sent");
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
      request_ = Request::END_CONTACT;
      return Status::success();
    case ToolContactState::WATCHING:
      request_ = Request::END_WATCH;
      return Status::success();
  }
  return refuse("tool contact detection is in an unknown state");
}

void ToolContact::finishEnd(const Status& sent, ToolContactRobot* robot, Clock::time_point now)
{
  const Request request = takeRequest(sent);
  if (!sent.ok())
  {
    return;
  }
  // A result that came while the END was being sent has moved the state on already: it is left as that result made it.
  if (request == Request::END_WATCH && state_ == ToolContactState::WATCHING)
  {
    setState(ToolContactState::ENDING);
    end_watch_.requested(now);
    if (callbacks_.on_answer_due && end_watch_.due())
    {
      callbacks_.on_answer_due(*end_watch_.due());
    }
  }
  else if (request == Request::END_CONTACT && state_ == ToolContactState::IN_CONTACT)
  {
    setState(ToolContactState::OFF);
    if (robot)
    {
      robot->releaseToolContactHold();
    }
    logTo(log_handler_, LogLevel::INFO, "tool contact ended: motion commands are taken again");
  }
}

void ToolContact::onResult(ToolContactResult result, ToolContactRobot& robot)
{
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
  answers_abandoned_ = 0;  // the connection went: no late answer can come
  end(reason, robot);
}

void ToolContact::checkAnswer(Clock::time_point now, ToolContactRobot* robot)
{
  const std::optional<ConfirmationWatch::Overdue> overdue = end_watch_.takeOverdue(now);
  if (!overdue || state_ != ToolContactState::ENDING)
  {
    return;
  }
  ++counters_.ends_unconfirmed;
  // Its answer, should it still come, is taken for this detection, not for the next one.
  ++answers_abandoned_;
  end("the robot did not answer the end of tool contact detection within " +
          std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(overdue->timeout).count()) +
          " ms (confirmation_timeout): the driver ended it; a result the robot still sends for it is ignored",
      robot);
}

void ToolContact::end(const std::string& reason, ToolContactRobot* robot)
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
  if (request_ == Request::START)
  {
    // Whether the START got out is not known yet: finishStart() reports the loss only if it did, so that a request
    // ends either refused or with one result.
    start_lost_because_ = reason;
    return;
  }
  ++counters_.lost;
  if (callbacks_.on_result)
  {
    callbacks_.on_result(ToolContactResult::CANCELED, reason);
  }
}

std::optional<ToolContact::Clock::time_point> ToolContact::answerDue() const
{
  return end_watch_.due();
}

void ToolContact::setConfirmationTimeout(std::chrono::milliseconds timeout)
{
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
