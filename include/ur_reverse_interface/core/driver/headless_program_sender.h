/**
 * @file headless_program_sender.h
 * @brief Headless mode: the robot program for the running servers, sent to the robot's secondary interface on the
 *        I/O thread and retried until the robot takes it or those servers go.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/core/transport/script_sender.h"

namespace ur_reverse_interface
{
namespace core
{
/// Where and how the program is sent (DriverConfig's secondary interface and retry settings).
struct HeadlessProgramSenderConfig
{
  std::string program_template;
  uint16_t secondary_interface_port = DEFAULT_SECONDARY_INTERFACE_PORT;
  /// Each step of a send (connect, the robot's greeting, the send) within this.
  std::chrono::milliseconds secondary_interface_timeout{ 1000 };
  std::chrono::milliseconds retry_interval{ 1000 };
  LogHandler log_handler;
};

/// Programs the robot took, and sends that failed (each retry counts).
struct ProgramSendCounters
{
  Counter sent;
  Counter failed;
};

/**
 * @brief Sends the program for one set of servers to the robot's secondary interface, one send at a time.
 *
 * send() and forget() may be called from any thread; what they ask for is done on the I/O thread, in the order they
 * were called, so a send for servers that are gone never reaches the robot after the one for the servers that replaced
 * them. sendNow() blocks its caller instead (a resend the user asked for).
 */
class HeadlessProgramSender
{
public:
  HeadlessProgramSender(IoThread& io_thread, HeadlessProgramSenderConfig config);
  /// close().
  ~HeadlessProgramSender();

  HeadlessProgramSender(const HeadlessProgramSender&) = delete;
  HeadlessProgramSender& operator=(const HeadlessProgramSender&) = delete;

  /// Sends @p program to @p robot_ip, retried every retry_interval until it is taken; replaces what was asked before.
  void send(const RobotProgramSettings& program, const std::string& robot_ip);
  /// The servers the program was for are gone: a send on its way is cancelled and nothing is retried.
  void forget();
  /// Sends @p program to @p robot_ip now, on the caller's thread (bounded by about three secondary interface
  /// timeouts); counted like the others.
  Status sendNow(const RobotProgramSettings& program, const std::string& robot_ip);
  /// Cancels everything and sends nothing more; waits for the I/O thread (runs at once once it stopped).
  void close();

  ProgramSendCounters counters() const;

private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace core
}  // namespace ur_reverse_interface
