/**
 * @file inline_callback_queue.h
 * @brief A roscpp callback queue that runs each callback at once, on the thread that delivers the message.
 */
#pragma once

#include <ros/callback_queue_interface.h>

namespace ur_reverse_interface
{
namespace mapping
{
/**
 * @brief Runs a subscription's callback on the thread that adds it instead of queueing it for a spinner: the
 *        publisher's own thread for a publisher in the same process, roscpp's network thread for one in another
 *        process. That saves a thread wake-up between a command and the robot.
 *
 * Meant for short callbacks that never wait on anything unbounded; they run while roscpp holds the subscription's
 * callback lock, so they must not subscribe or unsubscribe. A callback that cannot run now (the same subscription's
 * callback is running on another thread) goes to @p fallback, a queue with a spinner of its own, and is not lost.
 */
class InlineCallbackQueue : public ros::CallbackQueueInterface
{
public:
  explicit InlineCallbackQueue(ros::CallbackQueueInterface& fallback) : fallback_(fallback)
  {
  }

  void addCallback(const ros::CallbackInterfacePtr& callback, uint64_t owner_id) override
  {
    if (callback->call() == ros::CallbackInterface::TryAgain)
    {
      fallback_.addCallback(callback, owner_id);
    }
  }

  void removeByID(uint64_t owner_id) override
  {
    fallback_.removeByID(owner_id);
  }

private:
  ros::CallbackQueueInterface& fallback_;
};

}  // namespace mapping
}  // namespace ur_reverse_interface
