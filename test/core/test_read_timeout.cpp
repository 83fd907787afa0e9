// Unit tests of the read-timeout policy for every control mode at the e-Series and CB3 step times.

#include <gtest/gtest.h>

#include <chrono>
#include <limits>

#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using std::chrono::milliseconds;

constexpr ControlMode REALTIME_MODES[] = { ControlMode::SERVOJ, ControlMode::SPEEDJ, ControlMode::SPEEDL,
                                           ControlMode::POSE };
constexpr ControlMode NON_REALTIME_MODES[] = { ControlMode::IDLE, ControlMode::FORWARD, ControlMode::FREEDRIVE };
constexpr milliseconds STEP_TIMES[] = { E_SERIES_STEP_TIME, CB3_STEP_TIME };

int32_t resolved(ControlMode mode, milliseconds requested, milliseconds step)
{
  int32_t timeout_ms = -12345;
  const Status status = resolveReadTimeout(mode, requested, step, timeout_ms);
  EXPECT_TRUE(status.ok()) << toString(mode) << " " << requested.count() << " ms: " << status.reason();
  return timeout_ms;
}

TEST(ReadTimeout, RealtimeModesAreClampedToStepTimeAnd200Milliseconds)
{
  for (const milliseconds step : STEP_TIMES)
  {
    for (const ControlMode mode : REALTIME_MODES)
    {
      SCOPED_TRACE(std::string(toString(mode)) + " at step " + std::to_string(step.count()) + " ms");
      EXPECT_EQ(resolved(mode, milliseconds(0), step), step.count()) << "0 is no blocking read in realtime modes";
      EXPECT_EQ(resolved(mode, milliseconds(1), step), step.count());
      EXPECT_EQ(resolved(mode, step - milliseconds(1), step), step.count());
      EXPECT_EQ(resolved(mode, step, step), step.count());
      EXPECT_EQ(resolved(mode, step + milliseconds(1), step), step.count() + 1);
      EXPECT_EQ(resolved(mode, milliseconds(20), step), 20);
      EXPECT_EQ(resolved(mode, milliseconds(200), step), 200);
      EXPECT_EQ(resolved(mode, milliseconds(201), step), 200);
      EXPECT_EQ(resolved(mode, milliseconds(100000), step), 200);
    }
  }
}

TEST(ReadTimeout, NonRealtimeModesKeepBlockingAndRaiseShortTimeoutsToTheStepTime)
{
  for (const milliseconds step : STEP_TIMES)
  {
    for (const ControlMode mode : NON_REALTIME_MODES)
    {
      SCOPED_TRACE(std::string(toString(mode)) + " at step " + std::to_string(step.count()) + " ms");
      EXPECT_EQ(resolved(mode, BLOCKING_READ, step), 0);
      EXPECT_EQ(resolved(mode, milliseconds(1), step), step.count());
      EXPECT_EQ(resolved(mode, step - milliseconds(1), step), step.count());
      EXPECT_EQ(resolved(mode, step, step), step.count());
      EXPECT_EQ(resolved(mode, milliseconds(20), step), 20);
      EXPECT_EQ(resolved(mode, milliseconds(200), step), 200);
      EXPECT_EQ(resolved(mode, milliseconds(5000), step), 5000) << "non-realtime modes have no upper clamp";
    }
  }
}

TEST(ReadTimeout, StoppedAlwaysSends100Milliseconds)
{
  for (const milliseconds step : STEP_TIMES)
  {
    for (const milliseconds requested : { milliseconds(0), milliseconds(1), milliseconds(20), milliseconds(5000) })
    {
      EXPECT_EQ(resolved(ControlMode::STOPPED, requested, step), 100);
    }
  }
}

TEST(ReadTimeout, DefaultsMatchTheProtocol)
{
  EXPECT_EQ(DEFAULT_REALTIME_READ_TIMEOUT, milliseconds(20));
  EXPECT_EQ(DEFAULT_NON_REALTIME_READ_TIMEOUT, milliseconds(200));
  for (const milliseconds step : STEP_TIMES)
  {
    for (const ControlMode mode : REALTIME_MODES)
    {
      EXPECT_EQ(resolved(mode, DEFAULT_REALTIME_READ_TIMEOUT, step), 20);
    }
    EXPECT_EQ(resolved(ControlMode::FORWARD, DEFAULT_NON_REALTIME_READ_TIMEOUT, step), 200);
    EXPECT_EQ(resolved(ControlMode::FREEDRIVE, DEFAULT_NON_REALTIME_READ_TIMEOUT, step), 200);
  }
}

TEST(ReadTimeout, RefusesStatusOnlyAndUnknownModes)
{
  for (const ControlMode mode : { ControlMode::UNINITIALIZED, ControlMode::TOOL_IN_CONTACT, static_cast<ControlMode>(8),
                                  static_cast<ControlMode>(-3) })
  {
    int32_t timeout_ms = 77;
    const Status status = resolveReadTimeout(mode, milliseconds(20), E_SERIES_STEP_TIME, timeout_ms);
    EXPECT_FALSE(status.ok()) << static_cast<int32_t>(mode);
    EXPECT_NE(status.reason().find("never sent"), std::string::npos) << status.reason();
    EXPECT_EQ(timeout_ms, 77);
  }
}

TEST(ReadTimeout, RefusesNegativeAndOversizedTimeoutsAndBadStepTimes)
{
  int32_t timeout_ms = 77;
  EXPECT_FALSE(resolveReadTimeout(ControlMode::SERVOJ, milliseconds(-1), E_SERIES_STEP_TIME, timeout_ms).ok());
  EXPECT_FALSE(resolveReadTimeout(ControlMode::IDLE, milliseconds(-1), E_SERIES_STEP_TIME, timeout_ms).ok());
  EXPECT_FALSE(resolveReadTimeout(ControlMode::IDLE,
                                  milliseconds(static_cast<int64_t>(std::numeric_limits<int32_t>::max()) + 1),
                                  E_SERIES_STEP_TIME, timeout_ms)
                   .ok());
  EXPECT_FALSE(resolveReadTimeout(ControlMode::SERVOJ, milliseconds(20), milliseconds(0), timeout_ms).ok());
  EXPECT_FALSE(resolveReadTimeout(ControlMode::STOPPED, milliseconds(20), milliseconds(-2), timeout_ms).ok());
  EXPECT_EQ(timeout_ms, 77);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
