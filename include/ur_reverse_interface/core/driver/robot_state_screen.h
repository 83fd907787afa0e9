/**
 * @file robot_state_screen.h
 * @brief Which of the robot's RTDE states the driver acts on, and when its safety stop begins and ends.
 */
#pragma once

#include <cstdint>
#include <optional>

#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

namespace ur_reverse_interface
{
namespace core
{
/// Why a state is not acted on.
enum class StateRefusal
{
  NONE,
  NON_FINITE,          ///< a value it holds is NaN or infinite
  NOT_AFTER_THE_LAST,  ///< its timestamp is not after the last usable state's of the same stream
};

/// "NON_FINITE", ...
const char* toString(StateRefusal refusal);

/// A change of the driver's safety stop that a state brought.
enum class SafetyChange
{
  NONE,
  STOPPED,   ///< the robot's safety system stopped it: the driver holds motion from now on
  RELEASED,  ///< it allows motion again, state after state: the driver takes motion commands again
};

/// What the driver does with one state.
struct ScreenedState
{
  /// Publish it, follow trajectories by it, pace the streaming loop by it: only when no refusal.
  StateRefusal refusal = StateRefusal::NONE;
  SafetyChange safety = SafetyChange::NONE;
  /// For a usable state with a timestamp: the robot's time since the usable state before it in this stream, s;
  /// nothing for the stream's first.
  std::optional<double> since_last;
  bool usable() const
  {
    return refusal == StateRefusal::NONE;
  }
};

/**
 * @brief Screens the robot's states one by one, in the order they came (no clock inside: the states' own timestamps).
 *
 * A state with a NaN or infinite value, or a timestamp not after the last usable one of its stream, is not acted on
 * (the caller counts and logs it): it would be published as the arm's state and followed by the trajectory action.
 * A safety stop begins with the first state that says so, usable or not (stopping is never the wrong way); it ends
 * only after @p release_after usable states in a row allow motion. A real recovery (a protective stop unlocked on the
 * pendant, a safeguard reset) holds for good, so the wait costs it nothing noticeable, while a safety mode that flips
 * back within a few states (a broken or hostile peer, 500 flips a second seen) no longer toggles the driver's hold,
 * its log lines and its status with every state.
 */
class RobotStateScreen
{
public:
  /// @p stopped: whether a safety stop holds already (one seen on an earlier stream).
  explicit RobotStateScreen(uint32_t release_after, bool stopped = false)
    : release_after_(release_after == 0 ? 1 : release_after), stopped_(stopped)
  {
  }
  /// A new stream began: its timestamps start again (a restarted controller counts from zero).
  void onNewStream()
  {
    last_timestamp_.reset();
  }
  /// Judges @p state, the next one that came.
  ScreenedState onState(const rtde::RobotState& state);
  /// Whether the safety stop holds (as of the last state).
  bool safetyStopped() const
  {
    return stopped_;
  }
  /// The number of consecutive usable states without a stop a stop waits for.
  uint32_t releaseAfter() const
  {
    return release_after_;
  }

private:
  uint32_t release_after_;
  std::optional<double> last_timestamp_;
  bool stopped_;
  uint32_t clear_states_ = 0;
};

/// Whether every floating-point value @p state holds is finite.
bool allFinite(const rtde::RobotState& state);

}  // namespace core
}  // namespace ur_reverse_interface
