/**
 * @file tool_contact.h
 * @brief Tool contact detection for one driver: its states, the robot's answers and what the driver does when the
 *        robot can no longer answer. ROS-free; the robot is reached through ToolContactRobot.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <optional>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/confirmation_watch.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// Where tool contact detection stands (Driver::toolContactState()).
enum class ToolContactState
{
  /// Not watching.
  OFF,
  /// START_TOOL_CONTACT was sent: the robot watches for a contact.
  WATCHING,
  /// END_TOOL_CONTACT was sent while watching: the robot's answer (CANCELED, or SUCCESS for a contact first, which
  /// leads to IN_CONTACT as well) is due.
  ENDING,
  /// The robot reported a contact: it stopped, went back to where the contact began and ignores motion frames; motion
  /// commands are refused until the detection is ended.
  IN_CONTACT,
};

const char* toString(ToolContactState state);

/// What tool contact detection needs of the robot: its two script commands, and the streaming loop's hold on motion.
class ToolContactRobot
{
public:
  virtual ~ToolContactRobot() = default;
  /// Sends START_TOOL_CONTACT now; failure with the reason, nothing sent.
  virtual Status sendToolContactStart() = 0;
  /// Sends END_TOOL_CONTACT now; failure with the reason, nothing sent.
  virtual Status sendToolContactEnd() = 0;
  /// Drops the running command and refuses motion with @p reason (a string that lives for ever) until
  /// releaseToolContactHold().
  virtual void holdForToolContact(const char* reason) = 0;
  virtual void releaseToolContactHold() = 0;
};

/// Counters of a ToolContact; all monotonically increasing.
struct ToolContactCounters
{
  /// Starts and ends refused (the state, no robot, or the command could not be sent).
  Counter refused_requests;
  /// Contacts the robot reported.
  Counter contacts;
  /// Detections ended because the robot could not report (disconnect, servers gone, END unanswered).
  Counter lost;
  /// Results that came while no detection was on.
  Counter unexpected_results;
  /// ENDs the robot did not answer within the confirmation timeout (also in lost).
  Counter ends_unconfirmed;
};

/**
 * @brief Tool contact detection's rules, without a thread or a clock of its own (the time is passed in).
 *
 * OFF → start() → WATCHING → the robot's SUCCESS → IN_CONTACT (motion held) → end() → OFF; WATCHING → end() →
 * ENDING → the robot's answer (CANCELED: OFF; SUCCESS, a contact first: IN_CONTACT). The robot's answer to an END is
 * owed within the confirmation timeout: checkAnswer() past it ends the detection with CANCELED and takes the answer
 * that still comes as that END's, not as the next detection's. A detection the robot can no longer report on (lost())
 * ends with CANCELED and the reason, and releases the hold.
 *
 * Thread-safe: one lock, held while a command is sent (so a result cannot overtake the state change it answers) and
 * while on_result runs (so results reach the owner in order, each before the next detection can start).
 */
class ToolContact
{
public:
  using Clock = ConfirmationWatch::Clock;

  struct Callbacks
  {
    /// A detection ended. @p reason empty: the robot reported @p result; else CANCELED from the driver. Called with
    /// the lock held: it must not call back into this object.
    std::function<void(ToolContactResult result, const std::string& reason)> on_result;
    /// The robot's answer to an END is due at @p due: call checkAnswer() then (the lock is held: only arm a timer).
    std::function<void(Clock::time_point due)> on_answer_due;
  };

  /// @p step_time: the robot's control period; a CB3's (8 ms) has no tool_contact, so start() is refused there.
  ToolContact(std::chrono::milliseconds step_time, std::chrono::milliseconds confirmation_timeout,
              LogHandler log_handler, Callbacks callbacks);

  ToolContact(const ToolContact&) = delete;
  ToolContact& operator=(const ToolContact&) = delete;

  /// OFF to WATCHING; refused while a detection is on, the tool is in contact, on a CB3, or with no @p robot (then
  /// with @p no_robot_reason).
  Status start(ToolContactRobot* robot, const std::string& no_robot_reason);
  /**
   * @brief WATCHING to ENDING, and IN_CONTACT to OFF (the hold released) if @p also_in_contact; refused when off,
   *        already ending, or (without @p also_in_contact) in contact.
   */
  Status end(ToolContactRobot* robot, const std::string& no_robot_reason, bool also_in_contact, Clock::time_point now);
  /// The robot's result; @p robot holds motion on a contact.
  void onResult(ToolContactResult result, ToolContactRobot& robot);
  /// The robot can no longer report (its connection or the servers went); @p robot: whose hold to release, if any.
  void lost(const std::string& reason, ToolContactRobot* robot);
  /// Ends the detection if the answer to its END is overdue at @p now; @p robot: whose hold to release, if any.
  void checkAnswer(Clock::time_point now, ToolContactRobot* robot);
  /// When the answer to the END is due; nothing while none is owed.
  std::optional<Clock::time_point> answerDue() const;
  /// From the next END on, the robot has @p timeout to answer.
  void setConfirmationTimeout(std::chrono::milliseconds timeout);

  /// Any thread, without waiting for a send.
  ToolContactState state() const;
  ToolContactCounters counters() const;

private:
  /// The lock held.
  void setState(ToolContactState state);
  void endLocked(const std::string& reason, ToolContactRobot* robot);
  Status refuse(const std::string& reason);

  const std::chrono::milliseconds step_time_;
  const LogHandler log_handler_;
  const Callbacks callbacks_;

  mutable std::mutex mutex_;
  ToolContactState state_ = ToolContactState::OFF;
  /// Answers to ENDs no longer waited for, still to come on this connection (taken first: results come in order).
  int answers_abandoned_ = 0;
  ConfirmationWatch end_watch_;
  std::atomic<ToolContactState> state_view_{ ToolContactState::OFF };
  ToolContactCounters counters_;
  LogThrottle unexpected_result_throttle_;
};

}  // namespace core
}  // namespace ur_reverse_interface
