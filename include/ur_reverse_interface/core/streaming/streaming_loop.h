/**
 * @file streaming_loop.h
 * @brief The fixed-rate sender: streams the latest realtime setpoint every control cycle, keeps the robot program
 *        alive in the other modes, and stops the arm when the commands stop coming (deadman).
 */
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"
#include "ur_reverse_interface/core/streaming/frame_chooser.h"
#include "ur_reverse_interface/core/streaming/priority_inheritance_mutex.h"
#include "ur_reverse_interface/core/streaming/realtime_thread.h"
#include "ur_reverse_interface/core/streaming/send_schedule.h"
#include "ur_reverse_interface/core/streaming/streaming_config.h"
#include "ur_reverse_interface/core/streaming/trajectory_ledger.h"

namespace ur_reverse_interface
{
namespace core
{
/// Counters of the streaming loop; all monotonically increasing except the "last"/"max" figures.
struct StreamingStatistics
{
  Counter cycles;
  Counter frames_sent;
  /// Frames not written: the write failed, or the frame failed the protocol check (FrameChoice::refused).
  Counter write_failures;
  /// Cycles that started more than one period after their deadline.
  Counter late_cycles;
  /// Worst lateness of a cycle against its deadline, in microseconds.
  int64_t max_lateness_us = 0;
  Counter deadman_trips;
  /// Commands refused (bad value, no robot, full action queue).
  Counter rejected_commands;
  /// Cycles skipped because the robot program had too many frames unread (see setRobotReadiness()).
  Counter held_back_cycles;
  /// Robot steps that moved the regular cycles onto the robot's clock (onRobotStep()).
  Counter robot_steps;
  /// Realtime commands, trajectory starts and freedrive starts refused while motion was held (holdMotion()); also
  /// counted in rejected_commands.
  Counter refused_while_held;
};

/// Robot pacing: the regular cycles run half a period (1 ms on e-Series, 4 ms on CB3) before the robot's next step, in
/// the middle of the robot's step: the frame has arrived when the next step reads it, however late (within half a
/// period) the robot's state reached the PC. Every bit of the lead adds to a command's mean age at the robot
/// (bench/command_age_bench, paced row); a 1 ms lead on CB3 saved 3 ms of it but let 2 % of the robot's steps go
/// without a new frame (bench/robot_pacing_bench --step-ms 8, bench/RESULTS.md).
constexpr std::chrono::nanoseconds robotPacingLead(std::chrono::nanoseconds period)
{
  return period / 2;
}

/// Why the loop holds motion (StreamingLoop::holdMotion()); each cause is held and released on its own.
enum class MotionHold
{
  TOOL_CONTACT = 0,  ///< the robot reported a tool contact
  SAFETY_STOP = 1,   ///< the robot's safety system stopped it (RTDE safety mode)
};

/**
 * @brief The thread that streams to the robot: takes the inputs, runs a control cycle at each tick (and early for new
 *        input), and writes the frame FrameChooser picks.
 *
 * Three parts, each testable alone: the inputs (this class, under a mutex), what to send (FrameChooser, pure), and when
 * (SendSchedule, pure). Inputs come from any thread: the latest realtime setpoint (each new one supersedes the
 * previous: that is what streaming means), and one-shot actions (trajectory START / CANCEL, freedrive START / STOP,
 * IDLE, STOPPED) that are queued and sent in order, none dropped. Whichever came last decides the mode. Commands are
 * refused while no robot program is connected; a connection change clears everything, so a reconnected robot never gets
 * a stale command.
 *
 * cycle() does the work of one cycle at a given time, so the loop is testable with an injected clock; start() runs it
 * on an own thread at control_rate with absolute deadlines; only that thread sends. New input wakes it and gets a
 * cycle at once where SendSchedule allows it. Every cycle reads the inputs as they are at its start. Input threads hold
 * the inputs' mutex only to copy (no allocation, no call out), and it has priority inheritance, so a normally scheduled
 * input thread holds up a cycle for a copy at most.
 */
class StreamingLoop
{
public:
  using Clock = std::chrono::steady_clock;
  /// Sends one frame to the robot connection @p connection_id (as given to setRobotConnected()); returns false when
  /// it could not, or when that connection is no longer the current one. Called on the loop thread (or by the caller of
  /// cycle() while the loop thread does not run), one cycle at a time.
  using FrameWriter = std::function<bool(const CheckedFrame& frame, uint64_t connection_id)>;

  /**
   * @param step_time the robot's control period, for the read-timeout policy.
   * @throws std::invalid_argument for an invalid @p config or step time, or an empty @p writer.
   */
  StreamingLoop(StreamingConfig config, std::chrono::milliseconds step_time, FrameWriter writer,
                LogHandler log_handler = {});

  /// Stops the thread if it runs.
  ~StreamingLoop();

  StreamingLoop(const StreamingLoop&) = delete;
  StreamingLoop& operator=(const StreamingLoop&) = delete;

  /// Called on the loop thread after each wake-up with the cycle's deadline (for a cycle run early for new input: the
  /// time the input arrived, or the earliest time it was allowed out) and the actual wake-up time.
  using CycleObserver = std::function<void(Clock::time_point deadline, Clock::time_point woke)>;

  /// Whether the robot can take a frame now; asked at the start of every cycle, on the loop thread.
  using RobotReadiness = std::function<bool()>;

  /// Starts the loop thread (no-op when running). Any thread but the loop's.
  void start();
  /**
   * @brief Sets the check that lets a cycle run. Only while the loop is stopped.
   *
   * While @p readiness says no, cycles are skipped whole: queued actions wait (none is taken and lost) and the
   * setpoint's age goes on counting for the deadman. A queued STOPPED still goes out.
   */
  void setRobotReadiness(RobotReadiness readiness);
  /// Sets an observer of every cycle's timing (for benchmarks); only while the loop is stopped.
  void setCycleObserver(CycleObserver observer);
  /// What the loop thread got of SCHED_FIFO, timer slack and locked memory (set when the thread starts).
  RealtimeStatus realtimeStatus() const;
  /// Stops and joins the loop thread within about one period (no-op when stopped). Any thread but the loop's.
  void stop();

  /// Replaces the settings from the next cycle on. @return failure, keeping the old settings, for invalid ones.
  Status setConfig(const StreamingConfig& config);
  StreamingConfig config() const;

  /// Tells the loop whether a robot program is connected, and which connection (ConnectionInfo::id). Any change
  /// clears the setpoint and the queued actions, so nothing meant for one connection reaches the next.
  /// @return the owners of the trajectories that were outstanding on the connection that ended (they will get no result
  ///         from the robot), the oldest first; none when nothing changed.
  std::vector<uint64_t> setRobotConnected(bool connected, uint64_t connection_id = 0);
  bool robotConnected() const;

  /**
   * @brief Sets the realtime setpoint (SERVOJ, SPEEDJ, SPEEDL or POSE) the loop streams from the next cycle.
   * @param received when the command arrived; the deadman counts from here.
   * @return failure for another mode, an unrepresentable value or no connected robot. Any thread; no allocation on
   *         success; never writes to the robot itself: the loop thread sends it as soon as the schedule allows.
   */
  Status setRealtimeCommand(ControlMode mode, const Vector6d& values, Clock::time_point received = Clock::now());

  /// Queues FORWARD START with the number of points the caller then sends on the trajectory socket, for @p owner (a
  /// tag passed back with its result, onTrajectoryResult()).
  Status startTrajectory(int32_t point_count, uint64_t owner = 0);
  /// Reserves a place in the action queue for one START, so that once the caller has sent a trajectory's points its
  /// START cannot be refused for a full queue (points without their START would wait in the robot's socket for the
  /// next trajectory). Fails when no robot is connected or the queue is full. A connection change voids it.
  /// @param connection_id set to the robot connection (setRobotConnected()) the place is reserved on.
  Status reserveTrajectoryStart(uint64_t& connection_id);
  /// Whether a place reserved on @p connection_id still holds (the robot has not reconnected since).
  bool trajectoryStartReserved(uint64_t connection_id) const;
  /// Queues START for @p owner in a place reserved on @p connection_id; fails (and gives the place back) when the
  /// connection changed since, or for an invalid @p point_count. @p replaced, when given, is set to the owner of the
  /// trajectory this one replaces on the robot (TrajectoryLedger::start()).
  Status startReservedTrajectory(int32_t point_count, uint64_t connection_id, uint64_t owner = 0,
                                 std::optional<uint64_t>* replaced = nullptr);
  /// Gives back a place reserved on @p connection_id that will not be used (nothing when the connection changed).
  void releaseTrajectoryStart(uint64_t connection_id);
  /// Queues FORWARD CANCEL; every trajectory outstanding then owes the robot's answer within the confirmation
  /// timeout (cancelAnswerDue()).
  Status cancelTrajectory();
  /// Reports a result from the trajectory socket at @p now: whose it is (the ledger's oldest entry); the loop leaves
  /// FORWARD when no trajectory is outstanding.
  ResultClaim onTrajectoryResult(TrajectoryResult result, Clock::time_point now = Clock::now());
  /**
   * @brief Ends every outstanding trajectory on the driver's side (the robot stopped for safety, or its trajectory
   *        socket closed): they no longer count as outstanding, a CANCEL is queued for the robot (it ends them there,
   *        whenever it reads it), and their late results are taken as ABANDONED while @p results_can_still_come
   *        (false: none can come, so none is waited for, earlier abandoned ones neither).
   * @return the owners of the trajectories ended, the oldest first.
   */
  std::vector<uint64_t> abandonTrajectories(bool results_can_still_come = true);
  /// The time the robot is given for each answer to a CANCEL (DriverSettings::confirmation_timeout), from the next wait
  /// on.
  void setConfirmationTimeout(std::chrono::milliseconds timeout);
  /// When the robot's next answer to a CANCEL is due; nothing while none is owed.
  std::optional<Clock::time_point> cancelAnswerDue() const;
  /**
   * @brief At @p now, whether the robot's answer to a CANCEL is overdue: if so, the trajectories that still owe it
   *        are abandoned as abandonTrajectories() does (a trajectory started after the CANCEL runs on), and their
   *        owners are appended to @p abandoned. Told once.
   * @return the time the robot had for the answer; nothing when none is overdue.
   */
  std::optional<std::chrono::milliseconds> abandonOverdueCancels(Clock::time_point now,
                                                                 std::vector<uint64_t>& abandoned);
  /// The owner of the newest trajectory still outstanding; nothing when none is.
  std::optional<uint64_t> newestOutstandingTrajectory() const;
  /// Queues FREEDRIVE START (true) or STOP (false); NOOP keepalives follow while active.
  Status setFreedrive(bool active);
  /// Queues IDLE: no motion.
  Status stopMotion();
  /// Queues STOPPED: the robot program leaves its loop and exits.
  Status stopProgram();

  /**
   * @brief Holds the robot still (tool contact): drops the running realtime command, so the next cycles keep the robot
   *        IDLE, and until releaseMotion() refuses realtime commands, trajectory starts and freedrive starts, giving
   *        @p reason (it must outlive the hold: a literal). The check and the drop share one lock with those inputs, so
   *        no command slips in between. Stops, cancels, freedrive stop and STOPPED go on. A connection change ends a
   *        tool contact hold; a safety stop hold is the robot's state and lasts until released.
   */
  void holdMotion(const char* reason, MotionHold cause = MotionHold::TOOL_CONTACT);
  /// Ends the hold of @p cause; motion goes on once no cause holds it.
  void releaseMotion(MotionHold cause = MotionHold::TOOL_CONTACT);
  bool motionHeld() const;

  /**
   * @brief Robot pacing: the robot's state for a control step arrived at @p at (the driver's I/O thread). The loop's
   *        regular cycles follow the robot's steps (SendSchedule::alignTo()) instead of the PC's clock alone, which
   *        keeps the cadence between steps and takes over when they stop. Only meaningful when one state comes per
   *        control step and the loop runs at the robot's control rate. Any thread; never blocks on the loop.
   * @return false, and nothing done, while no robot program is connected: the loop sleeps then, and a step would
   *         only wake it for nothing.
   */
  bool onRobotStep(Clock::time_point at);

  /// Runs one control cycle at @p now: sends queued actions, the setpoint, a deadman frame or a keepalive as due.
  /// For tests with an injected clock: only while the loop thread is not running.
  void cycle(Clock::time_point now);

  /// The mode the loop currently streams or keeps alive (UNINITIALIZED before anything was sent).
  ControlMode activeMode() const;
  /// Number of trajectories started and not yet reported back.
  int outstandingTrajectories() const;
  bool isRunning() const;
  StreamingStatistics statistics() const;

private:
  static constexpr std::size_t ACTION_QUEUE_CAPACITY = 32;

  /// What a queued action does to the trajectory ledger.
  struct LedgerEntry
  {
    enum class Kind
    {
      START,   ///< records @p owner's trajectory (what it replaced goes to @p replaced)
      CANCEL,  ///< the running trajectories owe their answer
    } kind;
    uint64_t owner = 0;
    std::optional<uint64_t> replaced;
  };
  /// @param reserved_on when set, the action takes a place reserved on that connection.
  /// @param starts_motion refused while motion is held (holdMotion()).
  /// @param ledger_entry recorded in the ledger with the action, under the same lock.
  Status queueAction(const ReverseFrame& frame, ControlMode resulting_mode, const char* what,
                     std::optional<uint64_t> reserved_on = std::nullopt, bool starts_motion = false,
                     LedgerEntry* ledger_entry = nullptr);
  enum class Refusal
  {
    NONE,
    NOT_CONNECTED,
    RESERVATION_VOID,
    QUEUE_FULL,
    HELD,
    LEDGER_FULL,
  };
  /// What queueActionLocked() did: the action's sequence number, or why it was refused.
  struct QueueOutcome
  {
    Refusal refusal = Refusal::NONE;
    uint64_t sequence = 0;
    const char* held = nullptr;
  };
  /// queueAction()'s decision and queue insert; input_mutex_ held.
  QueueOutcome queueActionLocked(const ReverseFrame& frame, ControlMode resulting_mode,
                                 std::optional<uint64_t> reserved_on, bool starts_motion, LedgerEntry* ledger_entry);
  /// After input_mutex_ is released: wakes the loop for a queued action, or words and counts the refusal as @p what.
  Status finishQueue(const QueueOutcome& outcome, const char* what);
  /// Runs @p abandon (a ledger change that appends the owners it abandoned to @p abandoned) and, when it abandoned
  /// any, queues the CANCEL that ends them on the robot, in one input_mutex_ section.
  template <typename Abandon>
  void abandonAndCancel(std::vector<uint64_t>& abandoned, Abandon&& abandon);
  /// A trajectory CANCEL with the read timeout for the current settings.
  Status buildCancelFrame(ReverseFrame& frame) const;
  /// Counts and words a refusal for a held motion.
  Status refuseHeld(const char* what, const char* reason);
  /// The first cause's reason that holds motion (holdMotion()); nullptr while none does. input_mutex_ held.
  const char* heldBy() const;
  Status queueTrajectoryStart(int32_t point_count, std::optional<uint64_t> reserved_on, LedgerEntry& start);
  Status reject(const std::string& reason);
  enum class InputsRead
  {
    READ,       ///< cycle_inputs_ hold this cycle's inputs
    NO_ROBOT,   ///< read, but no robot program is connected: nothing to send
    HELD_BACK,  ///< the robot cannot take a frame and STOPPED is not next: nothing read, nothing taken
  };
  /// Reads the inputs into cycle_inputs_, in one lock with the check whether STOPPED is next (STOPPED goes out even to
  /// a robot that cannot take a frame).
  InputsRead readInputs(bool robot_can_take_frame);
  void send(const FrameChoice& choice);
  void run();

  const std::chrono::milliseconds step_time_;
  const FrameWriter writer_;
  const LogHandler log_handler_;

  /// Guards config_, setpoint_, the action queue, connected_, sequence_ and connection_epoch_. Every holder only
  /// copies; priority inheritance keeps a preempted, normally scheduled holder from holding up the realtime loop.
  mutable PriorityInheritanceMutex input_mutex_;
  StreamingConfig config_;
  StreamingSetpoint setpoint_;
  std::array<StreamingAction, ACTION_QUEUE_CAPACITY> actions_{};
  std::size_t action_head_ = 0;
  std::size_t action_count_ = 0;
  /// Places in the action queue held for a trajectory START (reserveTrajectoryStart()).
  std::size_t reserved_starts_ = 0;
  bool connected_ = false;
  /// connected_ as the loop thread's wait and onRobotStep() read it, without input_mutex_ (written with connected_).
  std::atomic<bool> connected_for_wake_{ false };
  uint64_t connection_id_ = 0;
  uint64_t sequence_ = 0;
  /// Bumped on every connection change.
  uint64_t connection_epoch_ = 0;
  /// Why motion is held, per cause (holdMotion()); nullptr where it is not.
  std::array<const char*, 2> holds_{};
  /// The trajectories started on this connection until their results, and the answers owed to a CANCEL.
  TrajectoryLedger ledger_{ DEFAULT_CONFIRMATION_TIMEOUT };

  // Loop-side state: only the thread running cycle() touches these.
  /// The inputs as of the last cycle that could read them.
  CycleInputs cycle_inputs_;
  FrameChooser chooser_;
  uint64_t loop_epoch_ = 0;
  bool loop_connected_ = false;
  uint64_t loop_connection_id_ = 0;
  /// The input sequence number as of the last cycle that read the inputs: anything up to it has been taken into a
  /// cycle (a setpoint), or waits its turn in the action queue, one per cycle; new input above it needs a cycle.
  uint64_t loop_seen_sequence_ = 0;
  std::atomic<int32_t> active_mode_{ static_cast<int32_t>(ControlMode::UNINITIALIZED) };
  /// ledger_.running() as the loop thread reads it without input_mutex_ (written with the ledger).
  std::atomic<int> outstanding_trajectories_{ 0 };

  LogThrottle write_failure_throttle_;
  LogThrottle rejection_throttle_;

  /// The counters; statistics() adds max_lateness_us_.
  StreamingStatistics counters_;
  std::atomic<int64_t> max_lateness_us_{ 0 };

  /// Asks for the loop thread's realtime settings (applyRealtimeSettings()) and records what it got.
  void applyRealtimeSettings(const StreamingConfig& config);
  enum class Wake
  {
    DEADLINE,            ///< the deadline passed (the schedule may have moved meanwhile)
    NEW_INPUT,           ///< input is waiting for a cycle
    ROBOT_STEP,          ///< the robot's state for a control step arrived (onRobotStep())
    CONNECTION_CHANGED,  ///< a robot connected or left (setRobotConnected())
    STOPPING,
  };
  /// After new input number @p sequence (any thread, input_mutex_ released): wakes the loop thread.
  void onNewInput(uint64_t sequence);
  /// Wakes the loop thread for input number @p sequence, which waits for a cycle.
  void notifyLoop(uint64_t sequence);
  /// Sleeps until @p deadline or new input (then its arrival and the newest input number waiting).
  /// @p deadline empty: no deadline (no robot is connected: nothing to send until one is).
  Wake waitForDeadlineOrInput(std::optional<Clock::time_point> deadline, Clock::time_point& input_arrived,
                              uint64_t& input_sequence);

  /// The loop thread's alone, like the loop-side state above.
  SendSchedule schedule_{ Clock::time_point{} };

  /// Wake-up of the loop thread; guards new_input_, new_input_at_, new_input_sequence_, the robot step and the
  /// connection change (set by setRobotConnected(), after input_mutex_ is released).
  std::mutex wake_mutex_;
  bool robot_step_pending_ = false;
  bool connection_changed_ = false;
  Clock::time_point robot_step_at_;
  std::condition_variable wake_;
  bool new_input_ = false;
  Clock::time_point new_input_at_;
  uint64_t new_input_sequence_ = 0;

  CycleObserver cycle_observer_;
  RobotReadiness robot_readiness_;
  mutable std::mutex realtime_mutex_;
  RealtimeStatus realtime_status_;

  std::atomic<bool> running_{ false };
  std::thread thread_;
};

}  // namespace core
}  // namespace ur_reverse_interface
