// libFuzzer target: the RTDE package reader and every answer decoder. However the controller's byte stream is cut
// into receives, every byte is a whole package, pending, or lost with a broken stream; no decoder reads past its
// payload or leaves its output half written.

#include <algorithm>
#include <cstdlib>

#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

using namespace ur_reverse_interface::core::rtde;

namespace
{
void decodeEveryWay(const Package& package)
{
  bool accepted = false;
  (void)decodeAccepted(package.payload, accepted);
  ControllerVersion version;
  (void)decodeControllerVersion(package.payload, version);
  SetupAnswer answer;
  if (decodeSetupAnswer(package.payload, answer).ok())
  {
    (void)checkSetupAnswer(defaultOutputRecipe(), answer);
    (void)checkSetupAnswer(requiredOutputs(), answer);
  }
  TextMessage message;
  if (decodeTextMessage(package.payload, message).ok() &&
      message.message.size() + message.source.size() + 3 != package.payload.size())
  {
    std::abort();  // a text message accounts for each of its bytes
  }
  RobotState state;
  state.timestamp = -1.0;
  const bool decoded = decodeDataPackage(package.payload, 1, defaultOutputRecipe(), state).ok();
  if (!decoded && (state.timestamp != -1.0 || state.present != 0))
  {
    std::abort();  // a refused package changes nothing
  }
  if (decoded && package.payload.size() != dataPackagePayloadBytes(defaultOutputRecipe()))
  {
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
  PackageReader reader;
  std::size_t packaged = 0;
  std::size_t fed = 0;
  std::size_t offset = 0;
  bool broken = false;
  // Each chunk: one control byte (its value is the chunk's length), then the data.
  while (offset < size && !broken)
  {
    const std::size_t wanted = data[offset++];
    const std::size_t length = std::min(wanted, size - offset);
    broken = !reader.feed(data + offset, length, [&](const Package& package) {
      packaged += HEADER_BYTES + package.payload.size();
      decodeEveryWay(package);
    });
    offset += length;
    fed += length;
    if (broken ? (reader.error().empty() || reader.pendingBytes() != 0) : packaged + reader.pendingBytes() != fed)
    {
      std::abort();
    }
  }
  return 0;
}
