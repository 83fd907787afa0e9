#include "ur_reverse_interface/core/transport/script_command_interface.h"

#include <optional>
#include <stdexcept>

#include "result_receiver.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
std::optional<SoftwareVersion> configuredVersion(const std::string& text)
{
  if (text.empty())
  {
    return std::nullopt;
  }
  SoftwareVersion version;
  const Status parsed = SoftwareVersion::parse(text, version);
  if (!parsed.ok())
  {
    throw std::invalid_argument("script command interface: robot_software_version " + parsed.reason());
  }
  return version;
}
}  // namespace

class ScriptCommandInterface::Impl
{
public:
  Impl(ScriptCommandInterfaceConfig config, ToolContactCallback tool_contact_callback,
       ConnectionCallback connection_callback)
    : config_(std::move(config)),
      version_(configuredVersion(config_.robot_software_version)),
      results_("script command interface", "tool contact result", config_.result_reassembly_window, config_.log_handler,
               { counters_.tool_contact_results, counters_.unknown_results, counters_.malformed_result_bytes },
               std::move(tool_contact_callback))
  {
    server_ = std::make_unique<RobotServer>(robotServerConfig("script command interface", config_),
                                            results_.serverCallbacks(std::move(connection_callback)));
  }

  ~Impl()
  {
    server_.reset();
  }

  /// Sends @p fields as @p command when @p encoded succeeded and the robot runs it.
  Status send(ScriptCommand command, const Status& encoded, const ScriptCommandFields& fields,
              bool uses_gain_scaling = false, uint64_t expected_connection_id = 0)
  {
    if (!encoded.ok())
    {
      return reject(command, encoded.reason());
    }
    const Status supported = checkScriptCommandSupported(command, version_, uses_gain_scaling);
    if (!supported.ok())
    {
      return reject(command, supported.reason());
    }
    const ScriptCommandBytes bytes = encodeScriptCommandFields(fields);
    std::string error;
    const SendResult result = server_->send(bytes.data(), bytes.size(), &error, expected_connection_id);
    if (result == SendResult::SENT)
    {
      ++counters_.commands_sent;
      sent_throttle_.log(config_.log_handler, LogLevel::INFO,
                         [&] { return std::string("script command interface: sent ") + toString(command); });
      return Status::success();
    }
    ++counters_.failed_commands;
    if (result == SendResult::NOT_CONNECTED)
    {
      const std::string reason =
          std::string("cannot send ") + toString(command) +
          (expected_connection_id != 0 && server_->isConnected()
               ? ": the script command connection it was meant for ended (the robot program connected again)"
               : ": no robot program is connected to the script command socket");
      not_connected_throttle_.log(config_.log_handler, LogLevel::WARN,
                                  [&] { return "script command interface: " + reason; });
      return Status::failure(reason);
    }
    // TIMED_OUT and FAILED were logged by the server when it dropped the connection.
    return Status::failure(std::string("sending ") + toString(command) + " failed (" + toString(result) +
                           "): " + error + "; the script command connection was dropped");
  }

  ScriptCommandInterfaceStatistics statistics() const
  {
    ScriptCommandInterfaceStatistics statistics = counters_;
    statistics.server = server_->statistics();
    return statistics;
  }

  std::unique_ptr<RobotServer> server_;

private:
  Status reject(ScriptCommand command, const std::string& reason)
  {
    ++counters_.refused_commands;
    const std::string what = std::string("refused ") + toString(command) + ": " + reason;
    rejection_throttle_.log(config_.log_handler, LogLevel::ERROR,
                            [&] { return "script command interface: " + what + "; nothing was sent"; });
    return Status::failure(what);
  }

  const ScriptCommandInterfaceConfig config_;
  const std::optional<SoftwareVersion> version_;

  LogThrottle rejection_throttle_;
  LogThrottle not_connected_throttle_;
  LogThrottle sent_throttle_;

  ScriptCommandInterfaceStatistics counters_;
  ResultReceiver<ToolContactResult, toolContactResultFromWire> results_;  // internal thread only
};

ScriptCommandInterface::ScriptCommandInterface(ScriptCommandInterfaceConfig config,
                                               ToolContactCallback tool_contact_callback,
                                               ConnectionCallback connection_callback)
  : impl_(std::make_unique<Impl>(std::move(config), std::move(tool_contact_callback), std::move(connection_callback)))
{
}

ScriptCommandInterface::~ScriptCommandInterface() = default;

const RobotServer& ScriptCommandInterface::robotServer() const
{
  return *impl_->server_;
}

Status ScriptCommandInterface::zeroFtSensor()
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::ZERO_FTSENSOR, encodeCommandWithoutArguments(ScriptCommand::ZERO_FTSENSOR, fields),
                     fields);
}

Status ScriptCommandInterface::setPayload(double mass, const Vector3d& center_of_gravity)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_PAYLOAD, encodeSetPayload(mass, center_of_gravity, fields), fields);
}

Status ScriptCommandInterface::setToolVoltage(int32_t volts)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_TOOL_VOLTAGE, encodeSetToolVoltage(volts, fields), fields);
}

Status ScriptCommandInterface::startForceMode(const ForceModeParameters& parameters)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::START_FORCE_MODE, encodeStartForceMode(parameters, fields), fields,
                     parameters.gain_scaling.has_value());
}

Status ScriptCommandInterface::endForceMode()
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::END_FORCE_MODE,
                     encodeCommandWithoutArguments(ScriptCommand::END_FORCE_MODE, fields), fields);
}

Status ScriptCommandInterface::startToolContact(uint64_t expected_connection_id)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::START_TOOL_CONTACT,
                     encodeCommandWithoutArguments(ScriptCommand::START_TOOL_CONTACT, fields), fields, false,
                     expected_connection_id);
}

Status ScriptCommandInterface::endToolContact(uint64_t expected_connection_id)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::END_TOOL_CONTACT,
                     encodeCommandWithoutArguments(ScriptCommand::END_TOOL_CONTACT, fields), fields, false,
                     expected_connection_id);
}

Status ScriptCommandInterface::setFrictionCompensation(bool enabled)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_FRICTION_COMPENSATION, encodeSetFrictionCompensation(enabled, fields), fields);
}

Status ScriptCommandInterface::ftRtdeInputEnable(const FtRtdeInput& input)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::FT_RTDE_INPUT_ENABLE, encodeFtRtdeInputEnable(input, fields), fields);
}

Status ScriptCommandInterface::setGravity(const Vector3d& gravity)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_GRAVITY, encodeSetGravity(gravity, fields), fields);
}

Status ScriptCommandInterface::setTcpOffset(const Vector6d& tcp_offset)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_TCP_OFFSET, encodeSetTcpOffset(tcp_offset, fields), fields);
}

Status ScriptCommandInterface::setFrictionScales(const Vector6d& viscous, const Vector6d& coulomb)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_FRICTION_SCALES, encodeSetFrictionScales(viscous, coulomb, fields), fields);
}

Status ScriptCommandInterface::setTargetPayload(const TargetPayload& payload)
{
  ScriptCommandFields fields{};
  return impl_->send(ScriptCommand::SET_TARGET_PAYLOAD, encodeSetTargetPayload(payload, fields), fields);
}

ScriptCommandInterfaceStatistics ScriptCommandInterface::statistics() const
{
  return impl_->statistics();
}

}  // namespace core
}  // namespace ur_reverse_interface
