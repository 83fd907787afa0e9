// The latency probe as a node of its own: its JointState messages reach the driver serialized over TCPROS.
// Exits when done (non-zero on failure). Parameters: see LatencyProbeOptions.

#include <atomic>

#include "latency_probe.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "latency_probe");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  using namespace ur_reverse_interface::bench;
  const LatencyProbeOptions options = readLatencyProbeOptions(ros::NodeHandle("~"));
  const std::atomic<bool> stop{ false };
  LatencySummary summary;
  LatencySummary floor;
  std::string error;
  const bool ok = runLatencyProbe(nh, options, stop, summary, floor, error);
  if (!ok)
  {
    ROS_ERROR_STREAM("latency probe failed: " << error);
  }
  else
  {
    ROS_INFO("latency probe (separate node): %d measured, %d missing; p50 %.1f us, p99 %.1f us, p99.9 %.1f us, "
             "max %.1f us; floor in the same run: p50 %.1f us, p99 %.1f us",
             summary.measured, summary.missing, summary.p50, summary.p99, summary.p999, summary.max, floor.p50,
             floor.p99);
  }
  spinner.stop();
  ros::shutdown();
  return ok ? 0 : 1;
}
