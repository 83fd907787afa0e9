// The latency probe as a nodelet: loaded into the driver's manager, its JointState messages reach the driver without
// serialization. Parameters: see LatencyProbeOptions.

#include <nodelet/nodelet.h>

#include <pluginlib/class_list_macros.hpp>

#include "latency_probe.h"
#include "worker_thread.h"

namespace ur_reverse_interface
{
namespace bench
{
class LatencyProbeNodelet : public nodelet::Nodelet
{
private:
  void onInit() override
  {
    const LatencyProbeOptions options = readLatencyProbeOptions(getPrivateNodeHandle());
    // The probe blocks for its whole run; the manager's threads must stay free for the driver.
    worker_.start([this, options] {
      LatencySummary summary;
      LatencySummary floor;
      std::string error;
      if (!runLatencyProbe(getNodeHandle(), options, worker_.stopping(), summary, floor, error))
      {
        NODELET_ERROR_STREAM("latency probe failed: " << error);
        return;
      }
      NODELET_INFO("latency probe (same manager): %d measured, %d missing; p50 %.1f us, p99 %.1f us, p99.9 %.1f us, "
                   "max %.1f us; floor in the same run: p50 %.1f us, p99 %.1f us",
                   summary.measured, summary.missing, summary.p50, summary.p99, summary.p999, summary.max, floor.p50,
                   floor.p99);
    });
  }

  WorkerThread worker_;
};

}  // namespace bench
}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::bench::LatencyProbeNodelet, nodelet::Nodelet)
