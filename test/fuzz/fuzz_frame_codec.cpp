// libFuzzer target: the frame decoders (reverse frame, trajectory point) and the frame validation never crash, and
// decoding then encoding gives back the same bytes.

#include <cstdlib>
#include <cstring>

#include "ur_reverse_interface/core/protocol/frame_codec.h"

using namespace ur_reverse_interface::core;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
  if (size >= REVERSE_FRAME_BYTES)
  {
    ReverseFrameBytes bytes;
    std::memcpy(bytes.data(), data, bytes.size());
    const ReverseFrame frame = decodeReverseFrame(bytes);
    if (encodeReverseFrame(frame) != bytes)
    {
      std::abort();
    }
    (void)validateReverseFrame(frame, E_SERIES_STEP_TIME);
    (void)validateReverseFrame(frame, CB3_STEP_TIME);
  }
  if (size >= TRAJECTORY_POINT_BYTES)
  {
    TrajectoryPointBytes bytes;
    std::memcpy(bytes.data(), data + size - bytes.size(), bytes.size());
    const TrajectoryPointFields fields = decodeTrajectoryPointFields(bytes);
    if (encodeTrajectoryPointFields(fields) != bytes)
    {
      std::abort();
    }
    TrajectoryPoint point;
    if (decodeTrajectoryPoint(fields, point).ok())
    {
      // Whatever decodes and is encodable again must come back as the same fields.
      TrajectoryPointFields again{};
      if (encodeTrajectoryPoint(point, again).ok() && again != fields)
      {
        std::abort();
      }
    }
  }
  return 0;
}
