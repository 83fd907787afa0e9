#include "ur_reverse_interface/core/driver/headless_program_sender.h"

#include <utility>

namespace ur_reverse_interface
{
namespace core
{
/// Touched on the I/O thread only, except the counters and the config.
struct HeadlessProgramSender::State
{
  State(IoThread& thread, HeadlessProgramSenderConfig settings)
    : io_thread(thread), config(std::move(settings)), retry(thread, [this] { start(); })
  {
  }

  /// Starts a send of the program asked for last, unless it was forgotten; a failure arms the retry.
  void start()
  {
    if (closed || !wanted)
    {
      return;
    }
    // One send at a time: one for servers that are gone must not reach the robot after this one.
    in_flight.cancel("superseded by a send for newer servers");
    const uint64_t this_attempt = ++attempt;
    in_flight = startProgramSendToSecondaryInterface(
        io_thread, robot_ip, config.program_template, program, config.secondary_interface_port,
        config.secondary_interface_timeout, [this, this_attempt](const Status& sent) {
          // Superseded, forgotten or closed: nothing waits for its outcome.
          if (closed || !wanted || this_attempt != attempt)
          {
            return;
          }
          count(sent, robot_ip);
          if (sent.ok())
          {
            return;
          }
          failure_throttle.log(config.log_handler, LogLevel::WARN, [&] {
            return "headless mode: cannot send the robot program: " + sent.reason() + "; retrying every " +
                   std::to_string(config.retry_interval.count()) + " ms";
          });
          retry.armAt(IoTimer::Clock::now() + config.retry_interval);
        });
  }

  void stopSending(const std::string& why)
  {
    wanted = false;
    ++attempt;
    retry.cancel();
    in_flight.cancel(why);
  }

  /// Any thread.
  void count(const Status& sent, const std::string& address)
  {
    if (sent.ok())
    {
      ++counters.sent;
      logTo(config.log_handler, LogLevel::INFO,
            "sent the robot program to the secondary interface at " + address + ":" +
                std::to_string(config.secondary_interface_port));
    }
    else
    {
      ++counters.failed;
    }
  }

  IoThread& io_thread;
  const HeadlessProgramSenderConfig config;
  IoTimer retry;
  ProgramSendCounters counters;
  LogThrottle failure_throttle{ std::chrono::seconds(10) };
  RobotProgramSettings program;
  std::string robot_ip;
  ProgramSend in_flight;
  /// Numbers the sends started: a completion of an earlier one does nothing.
  uint64_t attempt = 0;
  bool wanted = false;
  bool closed = false;
};

HeadlessProgramSender::HeadlessProgramSender(IoThread& io_thread, HeadlessProgramSenderConfig config)
  : state_(std::make_shared<State>(io_thread, std::move(config)))
{
}

HeadlessProgramSender::~HeadlessProgramSender()
{
  close();
}

void HeadlessProgramSender::send(const RobotProgramSettings& program, const std::string& robot_ip)
{
  state_->io_thread.post([state = state_, program, robot_ip] {
    if (state->closed)
    {
      return;
    }
    state->program = program;
    state->robot_ip = robot_ip;
    state->wanted = true;
    state->retry.cancel();
    state->start();
  });
}

void HeadlessProgramSender::forget()
{
  state_->io_thread.post([state = state_] {
    if (!state->closed)
    {
      state->stopSending("the servers it was for are gone");
    }
  });
}

Status HeadlessProgramSender::sendNow(const RobotProgramSettings& program, const std::string& robot_ip)
{
  const HeadlessProgramSenderConfig& config = state_->config;
  const Status sent = sendProgramToSecondaryInterface(
      robot_ip, config.program_template, program, config.secondary_interface_port, config.secondary_interface_timeout);
  state_->count(sent, robot_ip);
  return sent;
}

void HeadlessProgramSender::close()
{
  state_->io_thread.runAndWait([state = state_] {
    state->stopSending("the driver is shutting down");
    state->closed = true;
  });
}

ProgramSendCounters HeadlessProgramSender::counters() const
{
  return state_->counters;
}

}  // namespace core
}  // namespace ur_reverse_interface
