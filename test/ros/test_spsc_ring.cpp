// Tests of the single-producer single-consumer ring the nodelet records the sent frames in.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "ur_reverse_interface/ros/spsc_ring.h"

namespace ur_reverse_interface
{
namespace mapping
{
namespace
{
TEST(SpscRing, GivesTheValuesBackOldestFirstAndRefusesOneMoreThanItHolds)
{
  SpscRing<int, 4> ring;
  int value = -1;
  EXPECT_FALSE(ring.pop(value));
  for (int i = 0; i < 4; ++i)
  {
    EXPECT_TRUE(ring.push(i)) << i;
  }
  EXPECT_FALSE(ring.push(4)) << "full: refused, and nothing queued is lost";
  for (int i = 0; i < 4; ++i)
  {
    ASSERT_TRUE(ring.pop(value));
    EXPECT_EQ(value, i);
  }
  EXPECT_FALSE(ring.pop(value));
  EXPECT_EQ(value, 3) << "an empty ring leaves the value alone";
}

TEST(SpscRing, KeepsItsOrderWhenItWrapsAroundManyTimes)
{
  SpscRing<int, 8> ring;
  int next_in = 0;
  int next_out = 0;
  for (int round = 0; round < 1000; ++round)
  {
    const int pushes = 1 + round % 8;
    for (int i = 0; i < pushes && ring.push(next_in); ++i)
    {
      ++next_in;
    }
    int value = 0;
    for (int i = 0; i < 1 + (round * 7) % 8 && ring.pop(value); ++i)
    {
      EXPECT_EQ(value, next_out);
      ++next_out;
    }
  }
  int value = 0;
  while (ring.pop(value))
  {
    EXPECT_EQ(value, next_out++);
  }
  EXPECT_EQ(next_out, next_in);
  EXPECT_GT(next_in, 1000);
}

TEST(SpscRing, AProducerAndAConsumerThreadPassEveryValueOnceInOrder)
{
  SpscRing<uint64_t, 64> ring;
  constexpr uint64_t COUNT = 200000;
  std::atomic<bool> producer_done{ false };
  std::thread producer([&] {
    for (uint64_t i = 0; i < COUNT; ++i)
    {
      while (!ring.push(i))
      {
        std::this_thread::yield();
      }
    }
    producer_done = true;
  });
  std::vector<uint64_t> received;
  received.reserve(COUNT);
  uint64_t value = 0;
  // Until the producer is done and the ring empty: a ring that lost a value ends the loop short instead of hanging.
  while (true)
  {
    const bool done = producer_done;
    if (ring.pop(value))
    {
      received.push_back(value);
    }
    else if (done)
    {
      break;
    }
    else
    {
      std::this_thread::yield();
    }
  }
  producer.join();
  ASSERT_EQ(received.size(), COUNT);
  for (uint64_t i = 0; i < COUNT; ++i)
  {
    ASSERT_EQ(received[i], i);
  }
}

}  // namespace
}  // namespace mapping
}  // namespace ur_reverse_interface
