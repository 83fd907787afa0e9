// A neighbour for the driver in a shared manager (bench/neighbour.launch), doing at 1 kHz what a busy perception or
// logging nodelet does: it allocates a message of a few kilobytes, fills it and publishes it, and takes it back on a
// subscription of its own through the manager's callback queue, as any nodelet does. It times publish() -> its
// callback, and the lateness of its own 1 kHz tick, and writes both per message to a file.
//
// Parameters (private): rate (1000 Hz), seconds (20), payload_bytes (4096), output (file: "latency_ns lateness_ns"
// per message, -1 latency for a message that never came back), exit_after_param (once the file is written and this
// parameter is true, or at once when empty, the nodelet shuts its manager down: that ends bench/neighbour.launch).

#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <std_msgs/UInt8MultiArray.h>

#include <boost/make_shared.hpp>
#include <chrono>
#include <cstring>
#include <fstream>
#include <mutex>
#include <pluginlib/class_list_macros.hpp>
#include <thread>
#include <vector>

#include "worker_thread.h"

namespace ur_reverse_interface
{
namespace bench
{
class NeighbourNodelet : public nodelet::Nodelet
{
private:
  using Clock = std::chrono::steady_clock;

  struct Sample
  {
    int64_t latency_ns = -1;
    int64_t lateness_ns = 0;
  };

  void onInit() override
  {
    ros::NodeHandle& private_nh = getPrivateNodeHandle();
    const double rate = private_nh.param("rate", 1000.0);
    const double seconds = private_nh.param("seconds", 20.0);
    const int payload_bytes = std::max(16, private_nh.param("payload_bytes", 4096));
    const std::string output = private_nh.param<std::string>("output", "");
    const std::string exit_after_param = private_nh.param<std::string>("exit_after_param", "");
    if (!(rate > 0.0 && seconds > 0.0) || output.empty())
    {
      NODELET_ERROR("neighbour: needs a positive rate and seconds and an output file");
      return;
    }
    samples_.resize(static_cast<std::size_t>(rate * seconds));
    publisher_ = getNodeHandle().advertise<std_msgs::UInt8MultiArray>("neighbour_data", 10);
    subscriber_ = getNodeHandle().subscribe("neighbour_data", 10, &NeighbourNodelet::onMessage, this);
    worker_.start([this, rate, payload_bytes, output, exit_after_param] {
      while (!worker_.stopping() && publisher_.getNumSubscribers() == 0)
      {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate));
      Clock::time_point deadline = Clock::now() + period;
      for (std::size_t index = 0; index < samples_.size() && !worker_.stopping() && ros::ok(); ++index)
      {
        std::this_thread::sleep_until(deadline);
        const Clock::time_point woke = Clock::now();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          samples_[index].lateness_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(woke - deadline).count();
        }
        deadline += period;
        // A fresh allocation per message, filled, as a nodelet that produces data does.
        auto message = boost::make_shared<std_msgs::UInt8MultiArray>();
        message->data.resize(static_cast<std::size_t>(payload_bytes));
        for (std::size_t byte = 0; byte < message->data.size(); ++byte)
        {
          message->data[byte] = static_cast<uint8_t>(byte * 31 + index);
        }
        const uint64_t index_field = index;
        std::memcpy(message->data.data(), &index_field, sizeof(index_field));
        const int64_t sent_ns = Clock::now().time_since_epoch().count();
        std::memcpy(message->data.data() + sizeof(index_field), &sent_ns, sizeof(sent_ns));
        publisher_.publish(message);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last messages' callbacks
      writeSamples(output);
      const Clock::time_point give_up = Clock::now() + std::chrono::minutes(2);
      bool done = exit_after_param.empty();
      while (!done && !worker_.stopping() && Clock::now() < give_up)
      {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        done = ros::param::param(exit_after_param, false);
      }
      if (!worker_.stopping())
      {
        ros::requestShutdown();
      }
    });
  }

  void onMessage(const std_msgs::UInt8MultiArray::ConstPtr& message)
  {
    const int64_t received_ns = Clock::now().time_since_epoch().count();
    if (message->data.size() < 16)
    {
      return;
    }
    uint64_t index = 0;
    int64_t sent_ns = 0;
    std::memcpy(&index, message->data.data(), sizeof(index));
    std::memcpy(&sent_ns, message->data.data() + sizeof(index), sizeof(sent_ns));
    std::lock_guard<std::mutex> lock(mutex_);
    if (index < samples_.size())
    {
      samples_[index].latency_ns = received_ns - sent_ns;
    }
  }

  void writeSamples(const std::string& output)
  {
    std::ofstream file(output);
    file << "# neighbour: publish -> own callback latency (ns), lateness of the 1 kHz tick (ns)\n";
    std::lock_guard<std::mutex> lock(mutex_);
    for (const Sample& sample : samples_)
    {
      file << sample.latency_ns << " " << sample.lateness_ns << "\n";
    }
    if (!file)
    {
      NODELET_ERROR_STREAM("neighbour: could not write " << output);
      return;
    }
    NODELET_INFO_STREAM("neighbour: " << samples_.size() << " messages written to " << output);
  }

  ros::Publisher publisher_;
  ros::Subscriber subscriber_;
  std::mutex mutex_;
  std::vector<Sample> samples_;
  WorkerThread worker_;
};

}  // namespace bench
}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::bench::NeighbourNodelet, nodelet::Nodelet)
