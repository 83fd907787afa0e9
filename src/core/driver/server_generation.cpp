#include "ur_reverse_interface/core/driver/server_generation.h"

#include <atomic>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
namespace
{
/// A server's config on @p port, with what every server of a generation shares.
template <typename Config>
Config serverConfig(uint16_t port, const ServerGenerationSettings& settings)
{
  Config config;
  config.port = port;
  config.bind_address = settings.bind_address;
  config.robot_ip = settings.settings.robot_ip;
  config.log_handler = settings.log_handler;
  config.io_thread = settings.io_thread;
  return config;
}
}  // namespace

namespace
{
std::atomic<uint64_t> last_generation_serial{ 0 };
}  // namespace

ServerGeneration::ServerGeneration(ServerGenerationSettings settings, ServerGenerationEvents& events)
  : settings_(std::move(settings)), events_(events), serial_(++last_generation_serial)
{
}

ServerGeneration::~ServerGeneration()
{
  // The loop writes to the reverse interface, so it stops before anything is torn down.
  if (loop_)
  {
    loop_->stop();
  }
  script_sender_.reset();
  script_commands_.reset();
  trajectory_interface_.reset();
  reverse_interface_.reset();
}

void ServerGeneration::start()
{
  const DriverSettings& settings = settings_.settings;
  loop_ = std::make_unique<StreamingLoop>(
      settings.streaming, settings_.step_time,
      [this](const CheckedFrame& frame, uint64_t connection_id) {
        const bool sent = reverse_interface_->writeFrame(frame, connection_id);
        if (sent)
        {
          events_.onFrameSent(frame);
        }
        return sent;
      },
      settings_.log_handler);
  loop_->setRobotReadiness([this] { return reverse_interface_->robotCanTakeFrame(); });
  loop_->setConfirmationTimeout(settings.confirmation_timeout);
  if (settings_.safety_stop_reason)
  {
    loop_->holdMotion(settings_.safety_stop_reason, MotionHold::SAFETY_STOP);
  }

  auto reverse_config = serverConfig<ReverseInterfaceConfig>(settings.reverse_port, settings_);
  reverse_config.step_time = settings_.step_time;
  reverse_interface_ =
      std::make_unique<ReverseInterface>(reverse_config, [this](bool running, const ConnectionInfo& connection) {
        events_.onRobotProgramConnection(*this, running, connection.id);
      });

  trajectory_interface_ = std::make_unique<TrajectoryPointInterface>(
      serverConfig<TrajectoryPointInterfaceConfig>(settings.trajectory_port, settings_),
      [this](TrajectoryResult result) { events_.onTrajectoryResult(*this, result); },
      [this](bool connected) {
        if (!connected)
        {
          events_.onTrajectorySocketClosed(*this);
        }
      });

  auto command_config = serverConfig<ScriptCommandInterfaceConfig>(settings.script_command_port, settings_);
  command_config.robot_software_version = settings.program.robot_software_version;
  script_commands_ = std::make_unique<ScriptCommandInterface>(
      command_config, [this](ToolContactResult result) { events_.onToolContactResult(*this, result); },
      [this](bool connected) {
        if (!connected)
        {
          events_.onScriptCommandSocketClosed(*this);
        }
      });

  program_ = settings.program;
  program_.reverse_port = reverse_interface_->port();
  program_.trajectory_port = trajectory_interface_->port();
  program_.script_command_port = script_commands_->port();
  program_.step_time = settings_.step_time;
  script_sender_ = std::make_unique<ScriptSender>(
      serverConfig<ScriptSenderConfig>(settings.script_sender_port, settings_), settings_.program_template, program_);
  loop_->start();
}

StreamingLoop& ServerGeneration::loop()
{
  return *loop_;
}

ReverseInterface& ServerGeneration::reverseInterface()
{
  return *reverse_interface_;
}

TrajectoryPointInterface& ServerGeneration::trajectoryInterface()
{
  return *trajectory_interface_;
}

ScriptCommandInterface& ServerGeneration::scriptCommands()
{
  return *script_commands_;
}

ScriptSender& ServerGeneration::scriptSender()
{
  return *script_sender_;
}

bool ServerGeneration::robotConnected() const
{
  return loop_ && loop_->robotConnected();
}

const RobotProgramSettings& ServerGeneration::program() const
{
  return program_;
}

const std::string& ServerGeneration::robotIp() const
{
  return settings_.settings.robot_ip;
}

ServerPorts ServerGeneration::ports() const
{
  ServerPorts ports;
  ports.reverse = reverse_interface_->port();
  ports.trajectory = trajectory_interface_->port();
  ports.script_sender = script_sender_->port();
  ports.script_command = script_commands_->port();
  return ports;
}

void ServerGeneration::reportTo(DriverStatistics& statistics)
{
  statistics.reverse_port = reverse_interface_->port();
  statistics.trajectory_port = trajectory_interface_->port();
  statistics.script_sender_port = script_sender_->port();
  statistics.script_command_port = script_commands_->port();
  statistics.script_command_connected = script_commands_->isRobotConnected();
  statistics.robot_connected = reverse_interface_->isRobotConnected();
  statistics.trajectory_connected = statistics.robot_connected && trajectory_interface_->isRobotConnected();
  statistics.robot_address = reverse_interface_->robotConnection().address;
  statistics.active_mode =
      statistics.tool_contact == ToolContactState::IN_CONTACT ? ControlMode::TOOL_IN_CONTACT : loop_->activeMode();
  statistics.streaming_thread = loop_->realtimeStatus();
  statistics.reverse = reverse_interface_->statistics();
  statistics.trajectory = trajectory_interface_->statistics();
  statistics.script_sender = script_sender_->statistics();
  statistics.script_commands = script_commands_->statistics();
  statistics.streaming = loop_->statistics();
}

Status ServerGeneration::sendToolContactStart(uint64_t connection_id)
{
  return script_commands_->startToolContact(connection_id);
}

Status ServerGeneration::sendToolContactEnd(uint64_t connection_id)
{
  return script_commands_->endToolContact(connection_id);
}

void ServerGeneration::holdForToolContact(const char* reason)
{
  loop_->holdMotion(reason);
}

void ServerGeneration::releaseToolContactHold()
{
  loop_->releaseMotion();
}

}  // namespace core
}  // namespace ur_reverse_interface
