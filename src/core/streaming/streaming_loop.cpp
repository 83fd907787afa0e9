#include "ur_reverse_interface/core/streaming/streaming_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
std::chrono::nanoseconds periodOf(double control_rate)
{
  return std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / control_rate)));
}
}  // namespace

StreamingLoop::StreamingLoop(StreamingConfig config, std::chrono::milliseconds step_time, FrameWriter writer,
                             LogHandler log_handler)
  : step_time_(step_time),
    writer_(std::move(writer)),
    log_handler_(std::move(log_handler)),
    config_(config),
    chooser_(step_time)
{
  const Status valid = validateStreamingConfig(config, step_time);
  if (!valid.ok())
  {
    throw std::invalid_argument("streaming loop: " + valid.reason());
  }
  if (step_time.count() <= 0 || !writer_)
  {
    throw std::invalid_argument("streaming loop: needs a positive step time and a frame writer");
  }
  cycle_inputs_.config = config;
}

StreamingLoop::~StreamingLoop()
{
  stop();
}

void StreamingLoop::start()
{
  if (running_.exchange(true))
  {
    return;
  }
  thread_ = std::thread([this] {
    nameThisThread("ur_stream");
    run();
  });
}

void StreamingLoop::stop()
{
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);  // so that the loop cannot miss the change while going to sleep
    if (!running_.exchange(false))
    {
      return;
    }
  }
  wake_.notify_one();
  thread_.join();
}

void StreamingLoop::onNewInput(uint64_t sequence)
{
  if (!running_)
  {
    return;  // cycle() is the caller's (tests with an injected clock); start() sends the latest input anyway
  }
  notifyLoop(sequence);
}

bool StreamingLoop::onRobotStep(Clock::time_point at)
{
  if (!connected_for_wake_.load())
  {
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    robot_step_pending_ = true;
    robot_step_at_ = at;
  }
  wake_.notify_one();
  return true;
}

void StreamingLoop::notifyLoop(uint64_t sequence)
{
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    new_input_ = true;
    new_input_at_ = Clock::now();
    new_input_sequence_ = std::max(new_input_sequence_, sequence);
  }
  wake_.notify_one();
}

StreamingLoop::Wake StreamingLoop::waitForDeadlineOrInput(std::optional<Clock::time_point> deadline,
                                                          Clock::time_point& input_arrived, uint64_t& input_sequence)
{
  std::unique_lock<std::mutex> lock(wake_mutex_);
  const auto woken = [&] { return new_input_ || robot_step_pending_ || connection_changed_ || !running_; };
  if (deadline)
  {
    // steady_clock: libstdc++ waits on CLOCK_MONOTONIC with an absolute timeout, like clock_nanosleep.
    wake_.wait_until(lock, *deadline, woken);
  }
  else
  {
    wake_.wait(lock, woken);
  }
  if (!running_)
  {
    return Wake::STOPPING;
  }
  if (connection_changed_)
  {
    connection_changed_ = false;
    return Wake::CONNECTION_CHANGED;
  }
  if (robot_step_pending_)
  {
    robot_step_pending_ = false;
    input_arrived = robot_step_at_;
    return Wake::ROBOT_STEP;
  }
  if (new_input_)
  {
    new_input_ = false;
    input_arrived = new_input_at_;
    input_sequence = new_input_sequence_;
    return Wake::NEW_INPUT;
  }
  return Wake::DEADLINE;
}

bool StreamingLoop::isRunning() const
{
  return running_;
}

Status StreamingLoop::setConfig(const StreamingConfig& config)
{
  const Status valid = validateStreamingConfig(config, step_time_);
  if (!valid.ok())
  {
    return valid;
  }
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  config_ = config;
  return Status::success();
}

StreamingConfig StreamingLoop::config() const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return config_;
}

std::vector<uint64_t> StreamingLoop::setRobotConnected(bool connected, uint64_t connection_id)
{
  std::vector<uint64_t> outstanding;
  outstanding.reserve(TrajectoryLedger::CAPACITY);
  {
    std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
    if (connected == connected_ && connection_id == connection_id_)
    {
      return outstanding;
    }
    connected_ = connected;
    connected_for_wake_ = connected;
    connection_id_ = connected ? connection_id : 0;
    setpoint_ = StreamingSetpoint{};
    action_count_ = 0;
    reserved_starts_ = 0;
    holds_[static_cast<std::size_t>(MotionHold::TOOL_CONTACT)] = nullptr;
    ++connection_epoch_;
    ledger_.clear(outstanding);
    outstanding_trajectories_ = 0;
  }
  {
    // The loop sleeps while no robot is connected: it wakes for the new one.
    std::lock_guard<std::mutex> lock(wake_mutex_);
    connection_changed_ = true;
  }
  wake_.notify_one();
  return outstanding;
}

bool StreamingLoop::robotConnected() const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return connected_;
}

Status StreamingLoop::reject(const std::string& reason)
{
  ++counters_.rejected_commands;
  rejection_throttle_.log(log_handler_, LogLevel::ERROR,
                          [&] { return "streaming loop: refused a command: " + reason + "; nothing was sent"; });
  return Status::failure(reason);
}

Status StreamingLoop::refuseHeld(const char* what, const char* reason)
{
  ++counters_.refused_while_held;
  return reject(std::string(what) + " refused: " + reason);
}

void StreamingLoop::holdMotion(const char* reason, MotionHold cause)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  holds_[static_cast<std::size_t>(cause)] = reason;
  // The setpoint is dropped: from the next cycle the chooser falls back to its keepalive (IDLE after a realtime mode).
  setpoint_.sequence = 0;
}

void StreamingLoop::releaseMotion(MotionHold cause)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  holds_[static_cast<std::size_t>(cause)] = nullptr;
}

const char* StreamingLoop::heldBy() const
{
  return holds_[0] ? holds_[0] : holds_[1];
}

bool StreamingLoop::motionHeld() const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return heldBy() != nullptr;
}

Status StreamingLoop::setRealtimeCommand(ControlMode mode, const Vector6d& values, Clock::time_point received)
{
  // The only time the values are scaled and checked: the frame is kept, each cycle sends it with its read timeout.
  ReverseFrame frame;
  const Status valid = buildMotionFrame(mode, values, 0, frame);
  if (!valid.ok())
  {
    return reject(valid.reason());
  }
  bool connected = false;
  uint64_t sequence = 0;
  const char* held = nullptr;
  {
    std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
    connected = connected_;
    held = heldBy();
    if (connected && !held)
    {
      setpoint_.mode = mode;
      setpoint_.frame = frame;
      setpoint_.received = received;
      setpoint_.sequence = sequence = ++sequence_;
    }
  }
  if (held)
  {
    return refuseHeld("a realtime command", held);
  }
  if (connected)
  {
    onNewInput(sequence);
    return Status::success();
  }
  return reject("no robot program is connected; the command is not queued");
}

Status StreamingLoop::queueAction(const ReverseFrame& frame, ControlMode resulting_mode, const char* what,
                                  std::optional<uint64_t> reserved_on, bool starts_motion, LedgerEntry* ledger_entry)
{
  QueueOutcome outcome;
  {
    std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
    outcome = queueActionLocked(frame, resulting_mode, reserved_on, starts_motion, ledger_entry);
  }
  return finishQueue(outcome, what);
}

StreamingLoop::QueueOutcome StreamingLoop::queueActionLocked(const ReverseFrame& frame, ControlMode resulting_mode,
                                                             std::optional<uint64_t> reserved_on, bool starts_motion,
                                                             LedgerEntry* ledger_entry)
{
  QueueOutcome outcome;
  if (!connected_)
  {
    outcome.refusal = Refusal::NOT_CONNECTED;
  }
  else if (starts_motion && heldBy())
  {
    outcome.refusal = Refusal::HELD;
    outcome.held = heldBy();
  }
  else if (reserved_on && (reserved_starts_ == 0 || *reserved_on != connection_id_))
  {
    outcome.refusal = Refusal::RESERVATION_VOID;
  }
  else if (!reserved_on && action_count_ + reserved_starts_ >= actions_.size())
  {
    outcome.refusal = Refusal::QUEUE_FULL;
  }
  else if (ledger_entry && ledger_entry->kind == LedgerEntry::Kind::START && ledger_.full())
  {
    outcome.refusal = Refusal::LEDGER_FULL;
  }
  else
  {
    StreamingAction& action = actions_[(action_head_ + action_count_) % actions_.size()];
    action.frame = frame;
    action.resulting_mode = resulting_mode;
    action.sequence = outcome.sequence = ++sequence_;
    ++action_count_;
    if (reserved_on)
    {
      --reserved_starts_;
    }
    if (ledger_entry && ledger_entry->kind == LedgerEntry::Kind::START)
    {
      ledger_entry->replaced = ledger_.start(ledger_entry->owner);
      outstanding_trajectories_ = ledger_.running();
    }
    else if (ledger_entry && ledger_entry->kind == LedgerEntry::Kind::CANCEL)
    {
      ledger_.cancelRequested(Clock::now());
    }
  }
  return outcome;
}

Status StreamingLoop::finishQueue(const QueueOutcome& outcome, const char* what)
{
  // The reasons are put into words after the lock is released: the loop thread may be waiting for it.
  switch (outcome.refusal)
  {
    case Refusal::NONE:
      onNewInput(outcome.sequence);
      return Status::success();
    case Refusal::NOT_CONNECTED:
      return reject(std::string(what) + ": no robot program is connected; nothing is queued");
    case Refusal::RESERVATION_VOID:
      return reject(std::string(what) +
                    ": the robot connection changed since its place was reserved; nothing is queued");
    case Refusal::HELD:
      return refuseHeld(what, outcome.held);
    case Refusal::LEDGER_FULL:
      return reject(std::string(what) + ": " + std::to_string(TrajectoryLedger::CAPACITY) +
                    " trajectories (abandoned ones included) already await their result from the robot");
    case Refusal::QUEUE_FULL:
      break;
  }
  return reject(std::string(what) + ": " + std::to_string(actions_.size()) + " actions are already waiting to be sent");
}

Status StreamingLoop::startTrajectory(int32_t point_count, uint64_t owner)
{
  LedgerEntry start{ LedgerEntry::Kind::START, owner, std::nullopt };
  return queueTrajectoryStart(point_count, std::nullopt, start);
}

Status StreamingLoop::reserveTrajectoryStart(uint64_t& connection_id)
{
  bool connected = false;
  bool reserved = false;
  bool ledger_full = false;
  const char* held = nullptr;
  {
    std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
    connected = connected_;
    held = heldBy();
    ledger_full = ledger_.entries() + reserved_starts_ >= TrajectoryLedger::CAPACITY;
    if (connected && !held && !ledger_full && action_count_ + reserved_starts_ < actions_.size())
    {
      ++reserved_starts_;
      connection_id = connection_id_;
      reserved = true;
    }
  }
  if (reserved)
  {
    return Status::success();
  }
  if (held && connected)
  {
    return refuseHeld("a trajectory", held);
  }
  if (!connected)
  {
    return reject("trajectory start: no robot program is connected");
  }
  if (ledger_full)
  {
    return reject("trajectory start: " + std::to_string(TrajectoryLedger::CAPACITY) +
                  " trajectories already await their result from the robot");
  }
  return reject("trajectory start: " + std::to_string(actions_.size()) + " actions are already waiting to be sent");
}

bool StreamingLoop::trajectoryStartReserved(uint64_t connection_id) const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return connected_ && reserved_starts_ > 0 && connection_id == connection_id_;
}

Status StreamingLoop::startReservedTrajectory(int32_t point_count, uint64_t connection_id, uint64_t owner,
                                              std::optional<uint64_t>* replaced)
{
  LedgerEntry start{ LedgerEntry::Kind::START, owner, std::nullopt };
  const Status queued = queueTrajectoryStart(point_count, connection_id, start);
  if (!queued.ok())
  {
    releaseTrajectoryStart(connection_id);
  }
  if (replaced)
  {
    *replaced = start.replaced;
  }
  return queued;
}

void StreamingLoop::releaseTrajectoryStart(uint64_t connection_id)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  if (reserved_starts_ > 0 && connected_ && connection_id == connection_id_)
  {
    --reserved_starts_;
  }
}

Status StreamingLoop::queueTrajectoryStart(int32_t point_count, std::optional<uint64_t> reserved_on, LedgerEntry& start)
{
  ReverseFrame frame;
  const Status status = buildTrajectoryControlFrame(
      TrajectoryControlMessage::START, point_count,
      validReadTimeout(ControlMode::FORWARD, config().keepalive_timeout, step_time_), frame);
  if (!status.ok())
  {
    return reject(status.reason());
  }
  if (point_count == 0)
  {
    return reject("a trajectory needs at least one point");
  }
  // Refused while motion is held, even in a place reserved before the hold: a trajectory planned before a safety stop
  // or a contact must not wait in the robot's socket to run when it resumes.
  return queueAction(frame, ControlMode::FORWARD, "trajectory start", reserved_on, true, &start);
}

Status StreamingLoop::cancelTrajectory()
{
  if (outstanding_trajectories_ == 0)
  {
    return reject("no trajectory is running");
  }
  ReverseFrame frame;
  const Status status = buildCancelFrame(frame);
  if (!status.ok())
  {
    return reject(status.reason());
  }
  LedgerEntry cancel{ LedgerEntry::Kind::CANCEL, 0, std::nullopt };
  return queueAction(frame, ControlMode::FORWARD, "trajectory cancel", std::nullopt, false, &cancel);
}

ResultClaim StreamingLoop::onTrajectoryResult(TrajectoryResult, Clock::time_point now)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  const ResultClaim claim = ledger_.takeResult(now);
  outstanding_trajectories_ = ledger_.running();
  return claim;
}

std::vector<uint64_t> StreamingLoop::abandonTrajectories(bool results_can_still_come)
{
  std::vector<uint64_t> abandoned;
  abandoned.reserve(TrajectoryLedger::CAPACITY);
  abandonAndCancel(abandoned, [&] { ledger_.abandon(abandoned, results_can_still_come); });
  return abandoned;
}

template <typename Abandon>
void StreamingLoop::abandonAndCancel(std::vector<uint64_t>& abandoned, Abandon&& abandon)
{
  ReverseFrame cancel;
  const bool cancel_built = buildCancelFrame(cancel).ok();
  const std::size_t before = abandoned.size();
  QueueOutcome outcome;
  {
    // One lock for both: no START can come between the ledger's change and the CANCEL that ends what it abandoned
    // (that START would be cancelled on the robot by a CANCEL it does not owe).
    std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
    abandon();
    outstanding_trajectories_ = ledger_.running();
    if (abandoned.size() == before || !cancel_built)
    {
      return;
    }
    outcome = queueActionLocked(cancel, ControlMode::FORWARD, std::nullopt, false, nullptr);
  }
  // A CANCEL that cannot be queued (no robot, a full queue) is logged here; the robot program then ends the
  // trajectory on its own, and its result is still taken as abandoned.
  (void)finishQueue(outcome, "trajectory cancel of abandoned trajectories");
}

Status StreamingLoop::buildCancelFrame(ReverseFrame& frame) const
{
  return buildTrajectoryControlFrame(TrajectoryControlMessage::CANCEL, 0,
                                     validReadTimeout(ControlMode::FORWARD, config().keepalive_timeout, step_time_),
                                     frame);
}

void StreamingLoop::setConfirmationTimeout(std::chrono::milliseconds timeout)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  ledger_.setConfirmationTimeout(timeout);
}

std::optional<StreamingLoop::Clock::time_point> StreamingLoop::cancelAnswerDue() const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return ledger_.cancelAnswerDue();
}

std::optional<std::chrono::milliseconds> StreamingLoop::abandonOverdueCancels(Clock::time_point now,
                                                                              std::vector<uint64_t>& abandoned)
{
  abandoned.reserve(abandoned.size() + TrajectoryLedger::CAPACITY);
  std::optional<TrajectoryLedger::Clock::duration> timeout;
  abandonAndCancel(abandoned, [&] { timeout = ledger_.abandonOverdue(now, abandoned); });
  if (!timeout)
  {
    return std::nullopt;
  }
  return std::chrono::duration_cast<std::chrono::milliseconds>(*timeout);
}

std::optional<uint64_t> StreamingLoop::newestOutstandingTrajectory() const
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  return ledger_.newestRunning();
}

Status StreamingLoop::setFreedrive(bool active)
{
  ReverseFrame frame;
  const Status status =
      buildFreedriveFrame(active ? FreedriveControlMessage::START : FreedriveControlMessage::STOP,
                          validReadTimeout(ControlMode::FREEDRIVE, config().keepalive_timeout, step_time_), frame);
  if (!status.ok())
  {
    return reject(status.reason());
  }
  return queueAction(frame, active ? ControlMode::FREEDRIVE : ControlMode::IDLE,
                     active ? "freedrive start" : "freedrive stop", std::nullopt, active);
}

Status StreamingLoop::stopMotion()
{
  return queueAction(buildIdleFrame(validReadTimeout(ControlMode::IDLE, config().keepalive_timeout, step_time_)),
                     ControlMode::IDLE, "stop");
}

Status StreamingLoop::stopProgram()
{
  return queueAction(buildStoppedFrame(), ControlMode::STOPPED, "stop program");
}

void StreamingLoop::send(const FrameChoice& choice)
{
  active_mode_ = static_cast<int32_t>(choice.mode);
  if (writer_(choice.frame, loop_connection_id_))
  {
    ++counters_.frames_sent;
    return;
  }
  ++counters_.write_failures;
  write_failure_throttle_.log(log_handler_, LogLevel::ERROR, [&] {
    return std::string("streaming loop: could not send a ") + toString(choice.mode) + " frame to the robot";
  });
}

StreamingLoop::InputsRead StreamingLoop::readInputs(bool robot_can_take_frame)
{
  std::lock_guard<PriorityInheritanceMutex> lock(input_mutex_);
  // Counted in the same critical section as the action it may take: a count read before an input was refused for a
  // full queue and unchanged after it proves that no cycle freed a place in between.
  ++counters_.cycles;
  const bool stopped_is_next = action_count_ > 0 && actions_[action_head_].resulting_mode == ControlMode::STOPPED;
  if (!robot_can_take_frame && !stopped_is_next)
  {
    return InputsRead::HELD_BACK;  // nothing taken: a queued action waits for the robot
  }
  cycle_inputs_.config = config_;
  cycle_inputs_.setpoint = setpoint_;
  loop_seen_sequence_ = sequence_;
  loop_connected_ = connected_;
  loop_connection_id_ = connection_id_;
  // One frame per cycle, whoever asks how often: the oldest queued action; the others wait for the next cycles.
  cycle_inputs_.action.reset();
  if (action_count_ > 0)
  {
    cycle_inputs_.action = actions_[action_head_];
    action_head_ = (action_head_ + 1) % actions_.size();
    --action_count_;
  }
  if (connection_epoch_ != loop_epoch_)
  {
    loop_epoch_ = connection_epoch_;
    chooser_.reset();
    active_mode_ = static_cast<int32_t>(ControlMode::UNINITIALIZED);
  }
  return loop_connected_ ? InputsRead::READ : InputsRead::NO_ROBOT;
}

void StreamingLoop::cycle(Clock::time_point now)
{
  const InputsRead read = readInputs(!robot_readiness_ || robot_readiness_());
  if (read == InputsRead::HELD_BACK)
  {
    ++counters_.held_back_cycles;
    return;
  }
  if (read == InputsRead::NO_ROBOT)
  {
    return;
  }
  cycle_inputs_.outstanding_trajectories = outstanding_trajectories_;  // results arrive without the lock
  const FrameChoice choice = chooser_.choose(cycle_inputs_, now);
  if (choice.deadman_tripped)
  {
    ++counters_.deadman_trips;
    logTo(log_handler_, LogLevel::WARN,
          std::string("streaming loop: no new ") + toString(choice.mode) + " command for " +
              std::to_string(cycle_inputs_.config.command_timeout.count()) + " ms: " +
              (isVelocityMode(choice.mode) ? "sending zero velocity" : "holding the last position") + ", then IDLE");
  }
  if (choice.send)
  {
    send(choice);
  }
  else if (!choice.refused.empty())
  {
    ++counters_.write_failures;
    write_failure_throttle_.log(log_handler_, LogLevel::ERROR, [&] {
      return "streaming loop: a frame failed the protocol check and was not sent: " + choice.refused;
    });
  }
}

void StreamingLoop::setCycleObserver(CycleObserver observer)
{
  if (!running_)
  {
    cycle_observer_ = std::move(observer);
  }
}

void StreamingLoop::setRobotReadiness(RobotReadiness readiness)
{
  if (!running_)
  {
    robot_readiness_ = std::move(readiness);
  }
}

RealtimeStatus StreamingLoop::realtimeStatus() const
{
  std::lock_guard<std::mutex> lock(realtime_mutex_);
  return realtime_status_;
}

void StreamingLoop::applyRealtimeSettings(const StreamingConfig& config)
{
  RealtimeStatus status = core::applyRealtimeSettings(config.realtime_priority, true, config.lock_memory);
  if (!config.lock_memory)
  {
    status.summary += ", memory not locked (lock_memory is off)";
  }
  if (!input_mutex_.hasPriorityInheritance())
  {
    status.summary += ", inputs' lock without priority inheritance (the kernel has none)";
  }
  logTo(log_handler_, status.fifo_scheduling ? LogLevel::INFO : LogLevel::WARN,
        "streaming loop: running with " + status.summary);
  std::lock_guard<std::mutex> lock(realtime_mutex_);
  realtime_status_ = status;
}

void StreamingLoop::run()
{
  StreamingConfig config;
  {
    std::lock_guard<PriorityInheritanceMutex> input_lock(input_mutex_);
    cycle_inputs_.config = config_;
    config = config_;
  }
  schedule_ = SendSchedule(Clock::now() + periodOf(config.control_rate));
  applyRealtimeSettings(config);
  {
    // Input given while the loop was stopped is in the setpoint already; the first cycle sends it.
    std::lock_guard<std::mutex> lock(wake_mutex_);
    new_input_ = false;
  }
  // Input that has to wait until the schedule lets it go (the robot had an early frame in this period), and since when.
  bool input_pending = false;
  Clock::time_point input_pending_since;
  // A robot connected or left: one cycle runs (the first frame to the new one; the inputs and the active mode of one
  // that left cleared) before the thread may sleep again.
  bool cycle_after_connection_change = false;
  while (running_)
  {
    const std::chrono::nanoseconds period = periodOf(cycle_inputs_.config.control_rate);
    Clock::time_point deadline =
        std::max(input_pending ? schedule_.earliestForNewInput(period) : schedule_.nextRegular(),
                 schedule_.thirdCycleNotBefore(period));
    Clock::time_point input_arrived;
    uint64_t input_sequence = 0;
    // Without a robot a cycle has nothing to send (no frame, keepalive or deadman): the thread sleeps until one
    // connects instead of waking at the control rate for nothing.
    const bool sleeps = !input_pending && !cycle_after_connection_change && !connected_for_wake_.load();
    const Wake wake = waitForDeadlineOrInput(sleeps ? std::nullopt : std::optional<Clock::time_point>(deadline),
                                             input_arrived, input_sequence);
    if (wake == Wake::STOPPING)
    {
      break;
    }
    if (wake == Wake::CONNECTION_CHANGED)
    {
      if (sleeps)
      {
        // From now on, not from before the sleep: the cycle that runs now is neither late nor one of a burst.
        schedule_ = SendSchedule(Clock::now());
      }
      cycle_after_connection_change = true;
      continue;
    }
    if (wake == Wake::ROBOT_STEP)
    {
      // input_arrived holds the step's time. New input that came with it still waits: the next pass sees it.
      schedule_.alignTo(input_arrived, period, robotPacingLead(period));
      ++counters_.robot_steps;
      continue;
    }
    if (wake == Wake::NEW_INPUT && input_sequence <= loop_seen_sequence_ && !input_pending)
    {
      continue;  // a cycle since has sent it
    }
    if (wake == Wake::NEW_INPUT)
    {
      if (!input_pending)
      {
        input_pending = true;
        input_pending_since = input_arrived;
      }
      deadline = std::max(
          { input_pending_since, schedule_.earliestForNewInput(period), schedule_.thirdCycleNotBefore(period) });
      if (Clock::now() < deadline)
      {
        continue;  // the robot already got an early frame in this period: wait until the next one may go
      }
    }
    else if (input_pending)
    {
      deadline = std::max(input_pending_since, deadline);
    }
    const Clock::time_point now = Clock::now();
    const auto lateness = now - deadline;
    const int64_t lateness_us = std::chrono::duration_cast<std::chrono::microseconds>(lateness).count();
    if (lateness_us > max_lateness_us_)
    {
      max_lateness_us_ = lateness_us;
    }
    if (cycle_observer_)
    {
      cycle_observer_(deadline, now);
    }
    if (lateness > period)
    {
      ++counters_.late_cycles;
    }
    input_pending = false;
    cycle_after_connection_change = false;
    schedule_.ranAt(now, period);
    cycle(now);
  }
}

ControlMode StreamingLoop::activeMode() const
{
  return static_cast<ControlMode>(active_mode_.load());
}

int StreamingLoop::outstandingTrajectories() const
{
  return outstanding_trajectories_;
}

StreamingStatistics StreamingLoop::statistics() const
{
  StreamingStatistics statistics = counters_;
  statistics.max_lateness_us = max_lateness_us_;
  return statistics;
}

}  // namespace core
}  // namespace ur_reverse_interface
