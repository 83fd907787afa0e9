/**
 * @file tool_contact.h
 * @brief Tool contact detection for one driver: its states, the robot's answers and what the driver does when the
 *        robot can no longer answer. ROS-free; the robot is reached through ToolContactRobot.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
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

/// What tool contact detection needs of the robot's side while it runs: the streaming loop's hold on motion. (The
/// START and END are sent by the caller, between a request's begin and its finish.)
class ToolContactRobot
{
public:
  virtual ~ToolContactRobot() = default;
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
 * @brief Tool contact detection's rules, without a thread, a lock or a clock of its own (the time is passed in).
 *
 * OFF → START → WATCHING → the robot's SUCCESS → IN_CONTACT (motion held) → END → OFF; WATCHING → END → ENDING →
 * the robot's answer (CANCELED: OFF; SUCCESS, a contact first: IN_CONTACT). The robot's answer to an END is owed
 * within the confirmation timeout: checkAnswer() past it ends the detection with CANCELED and takes the answer that
 * still comes as that END's, not as the next detection's. A detection the robot can no longer report on (lost()) ends
 * with CANCELED and the reason, and releases the hold.
 *
 * A START or END is a request in three steps, so that no lock is held across its send: beginStart() or beginEnd()
 * decides, the caller sends, finishStart() or finishEnd() takes what the send did. One request at a
 * time: another is refused until the first is finished. A START makes the detection WATCHING before it is sent, so a
 * result the robot sends at once finds it on; a send that fails undoes that.
 *
 * Threads: one thread calls everything but state() and counters() (the driver's I/O thread, where the robot's results
 * arrive: they come in order, each before the next request is decided); state() and counters() from any thread.
 */
class ToolContact
{
public:
  using Clock = ConfirmationWatch::Clock;

  struct Callbacks
  {
    /// A detection ended. @p reason empty: the robot reported @p result; else CANCELED from the driver. Must not call
    /// back into this object.
    std::function<void(ToolContactResult result, const std::string& reason)> on_result;
    /// The robot's answer to an END is due at @p due: call checkAnswer() then.
    std::function<void(Clock::time_point due)> on_answer_due;
  };

  /// @p step_time: the robot's control period; a CB3's (8 ms) has no tool_contact, so a START is refused there.
  ToolContact(std::chrono::milliseconds step_time, std::chrono::milliseconds confirmation_timeout,
              LogHandler log_handler, Callbacks callbacks);

  ToolContact(const ToolContact&) = delete;
  ToolContact& operator=(const ToolContact&) = delete;

  /// A START may be sent: OFF to WATCHING. Refused while a detection is on, the tool is in contact, another request is
  /// being sent, or on a CB3.
  Status beginStart();
  /// The START begun was sent (@p sent ok), or not (nothing sent: back to OFF). A detection lost while its START was
  /// being sent ends with CANCELED here if the START went, and without a result if it did not (the request failed).
  void finishStart(const Status& sent);
  /**
   * @brief An END may be sent: for a watch (WATCHING), or with @p also_in_contact for a contact (IN_CONTACT). Refused
   *        when off, already ending, in contact without @p also_in_contact, or while another request is being sent.
   */
  Status beginEnd(bool also_in_contact);
  /**
   * @brief The END begun was sent (@p sent ok): a watch still on becomes ENDING (its answer owed from @p now), a
   *        contact ends (OFF, @p robot's hold released); or not sent: nothing changes.
   */
  void finishEnd(const Status& sent, ToolContactRobot* robot, Clock::time_point now);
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

  /// Any thread.
  ToolContactState state() const;
  /// Any thread.
  ToolContactCounters counters() const;

private:
  /// The request between its begin and its finish.
  enum class Request
  {
    NONE,
    START,
    END_WATCH,
    END_CONTACT,
  };

  void setState(ToolContactState state);
  void end(const std::string& reason, ToolContactRobot* robot);
  Status refuse(const std::string& reason);
  /// Takes the request begun (NONE when none was); a send that failed is counted as a refused request.
  Request takeRequest(const Status& sent);

  const std::chrono::milliseconds step_time_;
  const LogHandler log_handler_;
  const Callbacks callbacks_;

  ToolContactState state_ = ToolContactState::OFF;
  Request request_ = Request::NONE;
  /// Why a detection whose START was being sent ended (reported by finishStart() if the START went).
  std::optional<std::string> start_lost_because_;
  /// Answers to ENDs no longer waited for, still to come on this connection (taken first: results come in order).
  int answers_abandoned_ = 0;
  ConfirmationWatch end_watch_;
  std::atomic<ToolContactState> state_view_{ ToolContactState::OFF };
  ToolContactCounters counters_;
  LogThrottle unexpected_result_throttle_;
};

}  // namespace core
}  // namespace ur_reverse_interface
