/**
 * @file tool_contact_link.h
 * @brief Tool contact detection for one driver, run on its I/O thread: the requests, the robot's results and
 *        disconnects, and the answer an END is owed. ROS-free.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "ur_reverse_interface/core/driver/server_supervisor.h"
#include "ur_reverse_interface/core/driver/tool_contact.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Runs a ToolContact (the rules) on the robot's I/O thread, against the servers a ServerSupervisor runs.
 *
 * A START or END is decided on the I/O thread for the script command connection there is then, sent on the caller's
 * thread to that connection only (under the servers' shared lock, like every script command, and with no lock held
 * that the I/O thread waits for), and its outcome taken back on the I/O thread: a START decided for a connection that
 * went meanwhile reaches no other. The robot's results, a closed socket, servers that went and an END left unanswered
 * past the confirmation timeout (a timer on the I/O thread) are handled there too, one at a time, so that results
 * reach on_result in order, each before the next request is decided. An END's answer is owed within the
 * confirmation_timeout of the settings the servers run with when it is sent.
 *
 * Threads: start(), end() and cancel() wait for the I/O thread (not to be called with a lock held that a handler there
 * takes, nor on it); the server events on the I/O thread; state() and counters() from any thread.
 */
class ToolContactLink
{
public:
  /// @p on_result: ToolContact::Callbacks::on_result, on the I/O thread.
  ToolContactLink(std::shared_ptr<IoThread> io_thread, const ServerSupervisor& servers,
                  std::chrono::milliseconds step_time, LogHandler log_handler,
                  std::function<void(ToolContactResult result, const std::string& reason)> on_result);
  /// close().
  ~ToolContactLink();

  ToolContactLink(const ToolContactLink&) = delete;
  ToolContactLink& operator=(const ToolContactLink&) = delete;

  /// OFF to WATCHING; refused while a detection is on, the tool is in contact, another request is being sent, or on a
  /// CB3.
  Status start();
  /// Ends a watch (WATCHING to ENDING) or, with @p also_in_contact, a contact (IN_CONTACT to OFF).
  Status end(bool also_in_contact);
  /// Stops the answer timer; waits for the I/O thread.
  void close();

  /// @name On the I/O thread: what the servers tell.
  /// @{
  void onResult(ToolContactResult result, ServerGeneration& servers);
  void onSocketClosed(ServerGeneration& servers);
  /// @}
  /// Servers that ran are closed (@p stopped: by stopServers(), else replaced); runs on the I/O thread and waits.
  void onServersClosed(bool stopped);

  ToolContactState state() const;
  ToolContactCounters counters() const;

private:
  Status request(bool start, bool also_in_contact);
  /// On the I/O thread.
  void onAnswerDue();

  const std::shared_ptr<IoThread> io_thread_;
  const ServerSupervisor& servers_;
  /// The I/O thread's, like answer_timer_ and closed_ (state() and counters() read atomics).
  std::unique_ptr<ToolContact> contact_;
  IoTimer answer_timer_;
  bool closed_ = false;
};

}  // namespace core
}  // namespace ur_reverse_interface
