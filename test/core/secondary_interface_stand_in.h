// Test-only: a stand-in for the robot's secondary interface (port 30002) that greets a client as a robot's does, or
// not at all, and records what it is sent.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/robot_server.h"

namespace ur_reverse_interface
{
namespace core
{
/// How a stand-in for the robot's secondary interface greets a client.
enum class Greeting
{
  ROBOT_STATE,   ///< as a robot does: its state (a robot state message's size of bytes)
  NOTHING,       ///< never sends
  CLOSE_AT_ONCE  ///< accepts and closes
};

/// A stand-in for the robot's secondary interface: records what a client sends.
class SecondaryInterface
{
public:
  explicit SecondaryInterface(uint16_t port = 0, Greeting greeting = Greeting::ROBOT_STATE)
  {
    RobotServerConfig config;
    config.bind_address = "127.0.0.1";
    config.port = port;
    config.log_handler = [](LogLevel, const std::string&) {};
    RobotServer::Callbacks callbacks;
    callbacks.on_connect = [this, greeting](const ConnectionInfo& connection) {
      // A client may connect while the server is still being made (a driver retrying on this port): it gets
      // nothing, as from an interface that is not up yet, and tries again.
      RobotServer* const server = server_ptr_.load();
      if (server == nullptr)
      {
        return;
      }
      if (greeting == Greeting::ROBOT_STATE)
      {
        const std::vector<uint8_t> state(303, 0);  // what a robot state message with two sub-packages takes
        (void)server->send(state.data(), state.size(), nullptr, connection.id);
      }
      else if (greeting == Greeting::CLOSE_AT_ONCE)
      {
        server->drop(connection.id, "a peer that closes at once");
      }
    };
    callbacks.on_data = [this](const ConnectionInfo&, const uint8_t* data, std::size_t size) {
      std::lock_guard<std::mutex> lock(mutex_);
      received_.append(reinterpret_cast<const char*>(data), size);
    };
    callbacks.on_disconnect = [this](const ConnectionInfo&, const std::string&) { closed_.record(true); };
    server_ = std::make_unique<RobotServer>(config, callbacks);
    server_ptr_ = server_.get();
  }
  ~SecondaryInterface()
  {
    server_ptr_ = nullptr;
  }
  uint16_t port() const
  {
    return server_->port();
  }
  /// Everything clients sent, in order.
  std::string received()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  /// One event per connection that ended.
  testing_helpers::EventRecorder<bool>& closed()
  {
    return closed_;
  }

private:
  std::mutex mutex_;
  std::string received_;
  testing_helpers::EventRecorder<bool> closed_;
  std::atomic<RobotServer*> server_ptr_{ nullptr };
  std::unique_ptr<RobotServer> server_;
};

}  // namespace core
}  // namespace ur_reverse_interface
