#include "ur_reverse_interface/core/driver/tool_contact_link.h"

#include <exception>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
constexpr const char* LOST_ON_DISCONNECT =
    "the robot program left the script command socket while tool contact detection was on; the robot did not report";
constexpr const char* LOST_ON_STOP = "the driver stopped its servers while tool contact detection was on";
constexpr const char* LOST_ON_RESTART = "the driver restarted its servers while tool contact detection was on";
}  // namespace

ToolContactLink::ToolContactLink(std::shared_ptr<IoThread> io_thread, const ServerSupervisor& servers,
                                 std::chrono::milliseconds step_time, LogHandler log_handler,
                                 std::function<void(ToolContactResult result, const std::string& reason)> on_result)
  : io_thread_(std::move(io_thread)), servers_(servers), answer_timer_(*io_thread_, [this] { onAnswerDue(); })
{
  ToolContact::Callbacks callbacks;
  callbacks.on_result = std::move(on_result);
  callbacks.on_answer_due = [this](ToolContact::Clock::time_point due) {
    if (!closed_)
    {
      answer_timer_.armAt(due);
    }
  };
  contact_ = std::make_unique<ToolContact>(step_time, DEFAULT_CONFIRMATION_TIMEOUT, std::move(log_handler), callbacks);
}

ToolContactLink::~ToolContactLink()
{
  close();
}

void ToolContactLink::close()
{
  io_thread_->runAndWait([this] {
    closed_ = true;
    answer_timer_.cancel();
  });
}

Status ToolContactLink::start()
{
  return request(true, false);
}

Status ToolContactLink::end(bool also_in_contact)
{
  return request(false, also_in_contact);
}

Status ToolContactLink::request(bool start, bool also_in_contact)
{
  Status result = Status::success();
  uint64_t generation = 0;
  uint64_t connection = 0;
  io_thread_->runAndWait([&] {
    result = start ? contact_->beginStart() : contact_->beginEnd(also_in_contact);
    servers_.withServers([&](const RunningServers& running) {
      generation = running.servers ? running.servers->serial() : 0;
      connection = running.servers ? running.servers->scriptCommands().robotConnection().id : 0;
    });
  });
  if (!result.ok())
  {
    return result;
  }
  try
  {
    result = servers_.withServers([&](const RunningServers& running) {
      if (!running.servers)
      {
        return running.down();
      }
      if (running.servers->serial() != generation || connection == 0)
      {
        return Status::failure(std::string("cannot send ") + (start ? "START_TOOL_CONTACT" : "END_TOOL_CONTACT") +
                               (connection == 0 ? ": no robot program is connected to the script command socket"
                                                : ": the servers restarted meanwhile"));
      }
      return start ? running.servers->sendToolContactStart(connection)
                   : running.servers->sendToolContactEnd(connection);
    });
  }
  catch (const std::exception& error)
  {
    result = Status::failure(std::string("tool contact: ") + error.what());  // the request must still be finished
  }
  io_thread_->runAndWait([&] {
    if (start)
    {
      contact_->finishStart(result);
      return;
    }
    servers_.withServers([&](const RunningServers& running) {
      const bool same = running.servers && running.servers->serial() == generation;
      contact_->setConfirmationTimeout(running.settings.confirmation_timeout);  // the newest accepted one
      contact_->finishEnd(result, same ? running.servers : nullptr, ToolContact::Clock::now());
    });
  });
  return result;
}

void ToolContactLink::onResult(ToolContactResult result, ServerGeneration& servers)
{
  contact_->onResult(result, servers);
}

void ToolContactLink::onSocketClosed(ServerGeneration& servers)
{
  contact_->lost(LOST_ON_DISCONNECT, &servers);
}

void ToolContactLink::onServersClosed(bool stopped)
{
  io_thread_->runAndWait([&] { contact_->lost(stopped ? LOST_ON_STOP : LOST_ON_RESTART, nullptr); });
}

void ToolContactLink::onAnswerDue()
{
  if (closed_)
  {
    return;
  }
  servers_.withServers(
      [&](const RunningServers& running) { contact_->checkAnswer(ToolContact::Clock::now(), running.servers); });
  answer_timer_.armAtOrCancel(contact_->answerDue());
}

ToolContactState ToolContactLink::state() const
{
  return contact_->state();
}

ToolContactCounters ToolContactLink::counters() const
{
  return contact_->counters();
}

}  // namespace core
}  // namespace ur_reverse_interface
