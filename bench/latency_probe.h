/**
 * @file latency_probe.h
 * @brief Benchmark probe for the ROS path: publishes JointState commands to a driver and, connected to the driver
 *        as the robot, timestamps the frame that carries each one. Used by the latency probe nodelet (a publisher in
 *        the driver's manager) and the latency probe node (a publisher in a separate process).
 */
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace ur_reverse_interface
{
namespace bench
{
/// What a probe does; read from its private parameters by readLatencyProbeOptions().
struct LatencyProbeOptions
{
  /// Namespace of the driver (its joint_command topic and bound_ports parameter).
  std::string driver = "/ur_reverse_interface";
  /// Commands to publish and time.
  int samples = 10000;
  /// Commands per second; below the driver's control rate, so that every command gets a frame of its own.
  double rate = 250.0;
  /// File the latencies go to, one line per command: its latency and the floor sample after it, in nanoseconds
  /// (-1: never read).
  std::string output;
  /// Parameter to wait for (true) before starting, so that two probes take turns as the one robot; empty: none.
  std::string wait_for_param;
  /// Parameter set to true when done.
  std::string done_param;
};

/// Reads the options from the private parameters driver, samples, rate, output, wait_for_param, done_param.
LatencyProbeOptions readLatencyProbeOptions(const ros::NodeHandle& private_nh);

/// Latency figures of one probe run, in microseconds.
struct LatencySummary
{
  double p50 = 0, p99 = 0, p999 = 0, max = 0;
  int measured = 0;
  int missing = 0;
};

/**
 * @brief Runs one probe: connects to the driver as the robot program does, publishes @p options.samples commands,
 *        each with a unique joint 1 position, and measures publish() -> the robot having read the frame with it.
 *        Half-way between two commands it measures the floor: 32 bytes over a bare blocking loopback socket.
 * @param stop checked between commands; set it to end the run early.
 * @param[out] floor the floor's figures, from the same run.
 * @return false with @p error when the driver cannot be reached or the output cannot be written.
 */
bool runLatencyProbe(ros::NodeHandle& nh, const LatencyProbeOptions& options, const std::atomic<bool>& stop,
                     LatencySummary& summary, LatencySummary& floor, std::string& error);

}  // namespace bench
}  // namespace ur_reverse_interface
