// Server settings for tests and benchmarks: a free port on the loopback address. Without gtest, so that the
// benchmarks can use it too.
#pragma once

#include <utility>

#include "ur_reverse_interface/core/logging.h"

namespace ur_reverse_interface
{
namespace loopback
{
/// @p config of a server (ReverseInterfaceConfig, TrajectoryPointInterfaceConfig, ScriptCommandInterfaceConfig,
/// ScriptSenderConfig) on a free port, on loopback unless it names another bind address, logging to @p log.
template <typename ServerConfig>
ServerConfig onFreeLoopbackPort(ServerConfig config, core::LogHandler log)
{
  config.port = 0;
  if (config.bind_address.empty())
  {
    config.bind_address = "127.0.0.1";
  }
  config.log_handler = std::move(log);
  return config;
}

}  // namespace loopback
}  // namespace ur_reverse_interface
