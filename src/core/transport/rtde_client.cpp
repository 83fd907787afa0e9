#include "ur_reverse_interface/core/transport/rtde_client.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <cmath>
#include <stdexcept>

#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using rtde::OutputVariable;
using rtde::Package;
using rtde::PackageType;

namespace
{
using Clock = std::chrono::steady_clock;

void checkConfig(const RtdeClientConfig& config)
{
  if (config.robot_ip.empty())
  {
    throw std::invalid_argument("RTDE client: robot_ip is empty");
  }
  if (!std::isfinite(config.frequency) || config.frequency < 0.0)
  {
    throw std::invalid_argument("RTDE client: frequency must be 0 (the robot's rate) or positive, not " +
                                std::to_string(config.frequency));
  }
  for (const OutputVariable required : rtde::requiredOutputs())
  {
    if (std::find(config.outputs.begin(), config.outputs.end(), required) == config.outputs.end())
    {
      throw std::invalid_argument(std::string("RTDE client: the recipe lacks ") + rtde::describe(required).name +
                                  ", which the driver needs");
    }
  }
  if (config.connect_timeout.count() <= 0 || config.answer_timeout.count() <= 0 || config.data_timeout.count() <= 0 ||
      config.reconnect_interval.count() <= 0)
  {
    throw std::invalid_argument("RTDE client: every timeout and the reconnect interval must be positive");
  }
}

std::vector<std::string> namesOf(const std::vector<OutputVariable>& recipe)
{
  std::vector<std::string> names;
  for (const OutputVariable variable : recipe)
  {
    names.emplace_back(rtde::describe(variable).name);
  }
  return names;
}

}  // namespace

/// Lives as long as a handler of it is pending on the I/O thread (each holds it). Each connection is a session:
/// connect, protocol version, controller version, output recipe, start, then the stream; a handler of an earlier
/// session finds its number stale and does nothing.
class RtdeClient::Impl : public std::enable_shared_from_this<RtdeClient::Impl>
{
public:
  Impl(RtdeClientConfig config, Callbacks callbacks, IoThread& io_thread)
    : config_(std::move(config)),
      callbacks_(std::move(callbacks)),
      io_thread_(io_thread),
      socket_(io_thread.context()),
      deadline_(io_thread.context()),
      pause_(io_thread.context())
  {
    recipe_ = config_.outputs;
  }

  /// Connects for the first time; once, right after construction.
  void start()
  {
    asio::post(io_thread_.context(), [self = shared_from_this()] { self->beginSession(); });
  }

  /// Closes the connection on the I/O thread and returns once it is closed; no callback runs after that.
  void close()
  {
    stopping_ = true;
    io_thread_.runAndWait([this] {
      ++session_;
      closeSocket();
      pause_.cancel();
    });
  }

  // The readers copy on the I/O thread, where everything they read changes.
  bool isStreaming() const
  {
    bool streaming = false;
    io_thread_.runAndWait([&] { streaming = streaming_; });
    return streaming;
  }

  std::optional<rtde::RobotState> latestState() const
  {
    std::optional<rtde::RobotState> latest;
    io_thread_.runAndWait([&] {
      if (streaming_ && has_state_)
      {
        latest = latest_;
      }
    });
    return latest;
  }

  std::vector<OutputVariable> activeRecipe() const
  {
    std::vector<OutputVariable> recipe;
    io_thread_.runAndWait([&] { recipe = recipe_; });
    return recipe;
  }

  RtdeClientStatistics statistics() const
  {
    RtdeClientStatistics statistics;
    io_thread_.runAndWait([&] {
      statistics = counters_;
      statistics.streaming = streaming_;
      statistics.frequency = frequency_;
      statistics.controller_version = controller_version_;
      statistics.last_error = last_error_;
    });
    return statistics;
  }

private:
  /// What the session waits for.
  enum class Phase
  {
    CONNECTING,
    ANSWER,
    STREAMING,
  };
  using AnswerHandler = void (Impl::*)(const Package& answer);

  /// A handler of session @p session may act: it is the current one and the client is not closing.
  bool current(uint64_t session) const
  {
    return session == session_ && !stopping_;
  }

  void beginSession()
  {
    if (stopping_)
    {
      return;
    }
    ++counters_.connection_attempts;
    const uint64_t session = ++session_;
    streamed_ = false;
    reader_.reset();
    failure_prefix_.clear();
    error_code ec;
    const asio::ip::address address = asio::ip::make_address(config_.robot_ip, ec);
    where_ = config_.robot_ip + ":" + std::to_string(config_.port);
    if (ec)
    {
      endSession(Status::failure("'" + config_.robot_ip + "' is not an IP address: " + ec.message()));
      return;
    }
    const tcp::endpoint endpoint(address, config_.port);
    socket_.open(endpoint.protocol(), ec);
    if (ec)
    {
      endSession(Status::failure("no socket: " + ec.message()));
      return;
    }
    socket_.set_option(tcp::no_delay(true), ec);
    phase_ = Phase::CONNECTING;
    armDeadline(session, config_.connect_timeout,
                "no connection to " + where_ + " within " + std::to_string(config_.connect_timeout.count()) + " ms");
    socket_.async_connect(endpoint, [self = shared_from_this(), session](const error_code& connect_ec) {
      if (self->current(session))
      {
        self->onConnected(session, connect_ec);
      }
    });
  }

  void onConnected(uint64_t session, const error_code& ec)
  {
    if (ec)
    {
      endSession(Status::failure("cannot connect to " + where_ + ": " + ec.message()));
      return;
    }
    request(session, rtde::encodeRequestProtocolVersion(rtde::PROTOCOL_VERSION), PackageType::REQUEST_PROTOCOL_VERSION,
            "", &Impl::onProtocolVersion);
  }

  void onProtocolVersion(const Package& answer)
  {
    bool accepted = false;
    const Status status = rtde::decodeAccepted(answer.payload, accepted);
    if (!status.ok() || !accepted)
    {
      endSession(Status::failure("the controller does not speak RTDE protocol version " +
                                 std::to_string(rtde::PROTOCOL_VERSION) + (status.ok() ? "" : ": " + status.reason())));
      return;
    }
    request(session_, rtde::encodeGetUrControlVersion(), PackageType::GET_URCONTROL_VERSION,
            "no controller version: ", &Impl::onControllerVersion);
  }

  void onControllerVersion(const Package& answer)
  {
    rtde::ControllerVersion version;
    const Status status = rtde::decodeControllerVersion(answer.payload, version);
    if (!status.ok())
    {
      endSession(Status::failure("no controller version: " + status.reason()));
      return;
    }
    version_ = version.toString();
    session_frequency_ = config_.frequency > 0.0 ? config_.frequency : (version.major >= 5 ? 500.0 : 125.0);
    controller_version_ = version_;
    frequency_ = session_frequency_;
    // The guide allows one output recipe per connection: a recipe without the variables this robot lacks is asked for
    // on the next connection. Kept for the client's life, whatever version the robot reports: a controller that
    // reported another version on every connection used to make the client connect again at once for ever.
    session_recipe_ = left_out_.empty() ? config_.outputs : reduced_recipe_;
    std::vector<uint8_t> setup;
    const Status encoded = rtde::encodeSetupOutputs(session_frequency_, namesOf(session_recipe_), setup);
    if (!encoded.ok())
    {
      endSession(Status::failure("output recipe: " + encoded.reason()));
      return;
    }
    request(session_, setup, PackageType::CONTROL_PACKAGE_SETUP_OUTPUTS, "output recipe: ", &Impl::onSetupAnswer);
  }

  /// Takes the recipe; once without the variables the controller lacks when none of them is required.
  void onSetupAnswer(const Package& answer)
  {
    const std::vector<OutputVariable>& recipe = session_recipe_;
    rtde::SetupAnswer setup_answer;
    const Status decoded = rtde::decodeSetupAnswer(answer.payload, setup_answer);
    if (!decoded.ok())
    {
      endSession(Status::failure("output recipe: " + decoded.reason()));
      return;
    }
    const Status checked = rtde::checkSetupAnswer(recipe, setup_answer);
    if (checked.ok())
    {
      recipe_id_ = setup_answer.recipe_id;
      recipe_ = recipe;
      request(session_, rtde::encodeStart(), PackageType::CONTROL_PACKAGE_START,
              "the controller did not start the stream: ", &Impl::onStarted);
      return;
    }
    if (setup_answer.types.size() != recipe.size())
    {
      endSession(Status::failure("output recipe refused: " + checked.reason()));
      return;
    }
    std::vector<OutputVariable> known;
    std::string left_out;
    const std::vector<OutputVariable> required = rtde::requiredOutputs();
    for (std::size_t i = 0; i < recipe.size(); ++i)
    {
      if (setup_answer.types[i] != "NOT_FOUND")
      {
        known.push_back(recipe[i]);
        continue;
      }
      if (std::find(required.begin(), required.end(), recipe[i]) != required.end())
      {
        endSession(Status::failure("output recipe refused: " + checked.reason() + " (" +
                                   rtde::describe(recipe[i]).name + " is required)"));
        return;
      }
      left_out += (left_out.empty() ? "" : ", ") + std::string(rtde::describe(recipe[i]).name);
    }
    if (known.size() == recipe.size())
    {
      endSession(Status::failure("output recipe refused: " + checked.reason()));
      return;
    }
    counters_.variables_left_out += recipe.size() - known.size();
    for (const OutputVariable variable : recipe)
    {
      if (std::find(known.begin(), known.end(), variable) == known.end())
      {
        left_out_.push_back(variable);
      }
    }
    reduced_recipe_ = std::move(known);
    // At once only for variables not left out before: so at most once per optional variable in the client's life.
    connect_again_at_once_ = true;
    logTo(config_.log_handler, LogLevel::WARN,
          "RTDE client: controller " + version_ + " does not know " + left_out + "; connecting again without them");
    endSession(Status::failure("the controller does not know " + left_out));
  }

  void onStarted(const Package& answer)
  {
    bool accepted = false;
    const Status status = rtde::decodeAccepted(answer.payload, accepted);
    if (!status.ok() || !accepted)
    {
      endSession(
          Status::failure("the controller did not start the stream" + (status.ok() ? "" : ": " + status.reason())));
      return;
    }
    streamed_ = true;
    ++counters_.streams_started;
    streaming_ = true;
    has_state_ = false;
    logTo(config_.log_handler, LogLevel::INFO,
          "RTDE client: streaming " + std::to_string(session_recipe_.size()) + " variables at " +
              std::to_string(session_frequency_) + " Hz from controller " + version_ + " at " + config_.robot_ip);
    if (callbacks_.on_streaming)
    {
      callbacks_.on_streaming(true, "");
    }
    if (!current(session_))
    {
      return;  // the callback ended the client (it must not), or it is closing
    }
    phase_ = Phase::STREAMING;
    failure_prefix_.clear();
    last_timestamp_ = -1.0;
    // Only a decoded data package keeps the stream alive: text messages and packages that do not decode do not.
    last_data_ = Clock::now();
    armDataDeadline(session_);
  }

  /// Sends @p bytes and waits for the answer of @p type, then calls @p next with it; a failure on the way ends the
  /// session with @p prefix before its reason. Text messages that come meanwhile are delivered.
  void request(uint64_t session, std::vector<uint8_t> bytes, PackageType type, const std::string& prefix,
               AnswerHandler next)
  {
    phase_ = Phase::ANSWER;
    awaited_ = type;
    on_answer_ = next;
    failure_prefix_ = prefix;
    write_buffer_ = std::move(bytes);
    armDeadline(session, config_.answer_timeout,
                "the controller took no data for " + std::to_string(config_.answer_timeout.count()) + " ms");
    asio::async_write(socket_, asio::buffer(write_buffer_),
                      [self = shared_from_this(), session](const error_code& ec, std::size_t) {
                        if (self->current(session))
                        {
                          self->onRequestWritten(session, ec);
                        }
                      });
  }

  void onRequestWritten(uint64_t session, const error_code& ec)
  {
    if (ec)
    {
      endSession(Status::failure("sending to the controller failed: " + ec.message()));
      return;
    }
    armDeadline(session, config_.answer_timeout,
                std::string("no answer to ") + rtde::toString(awaited_) + " within " +
                    std::to_string(config_.answer_timeout.count()) + " ms");
    readMore(session);
  }

  void readMore(uint64_t session)
  {
    socket_.async_read_some(asio::buffer(buffer_),
                            [self = shared_from_this(), session](const error_code& ec, std::size_t size) {
                              if (self->current(session))
                              {
                                self->onRead(session, ec, size);
                              }
                            });
  }

  void onRead(uint64_t session, const error_code& ec, std::size_t size)
  {
    if (ec)
    {
      endSession(Status::failure(ec == asio::error::eof ? std::string("the controller closed the connection")
                                                        : "reading from the controller failed: " + ec.message()));
      return;
    }
    if (phase_ == Phase::STREAMING)
    {
      onStreamBytes(session, size);
      return;
    }
    bool found = false;
    Package answer;
    const PackageType type = awaited_;
    const bool intact = reader_.feed(buffer_.data(), size, [&](const Package& package) {
      if (!found && package.type == static_cast<uint8_t>(type))
      {
        answer = package;
        found = true;
        return;
      }
      if (package.type == static_cast<uint8_t>(PackageType::TEXT_MESSAGE))
      {
        onTextMessage(package);
        return;
      }
      if (type == PackageType::CONTROL_PACKAGE_START && package.type == static_cast<uint8_t>(PackageType::DATA_PACKAGE))
      {
        return;  // the guide: data may come just before the answer to START; the stream's next package follows
      }
      noteUnexpected(package, std::string("while waiting for ") + rtde::toString(type));
    });
    if (!current(session))
    {
      return;  // a callback ended the client
    }
    if (!intact)
    {
      endSession(Status::failure("the stream broke: " + reader_.error()));
      return;
    }
    if (!found)
    {
      readMore(session);
      return;
    }
    // The answer came: what fails from here on says so itself (the next request sets its own prefix).
    failure_prefix_.clear();
    (this->*on_answer_)(answer);
    if (current(session) && phase_ == Phase::STREAMING)
    {
      readMore(session);
    }
  }

  void onStreamBytes(uint64_t session, std::size_t size)
  {
    const double period = 1.0 / session_frequency_;
    const bool intact = reader_.feed(buffer_.data(), size, [&](const Package& package) {
      if (!current(session))
      {
        return;  // a callback ended the client
      }
      if (package.type == static_cast<uint8_t>(PackageType::TEXT_MESSAGE))
      {
        onTextMessage(package);
        return;
      }
      if (package.type != static_cast<uint8_t>(PackageType::DATA_PACKAGE))
      {
        noteUnexpected(package, "while streaming");
        return;
      }
      const Status decoded = rtde::decodeDataPackage(package.payload, recipe_id_, session_recipe_, state_);
      if (!decoded.ok())
      {
        noteMalformed(decoded);
        return;
      }
      ++counters_.data_packages;
      last_data_ = Clock::now();
      if (last_timestamp_ >= 0.0 && state_.timestamp - last_timestamp_ > 1.5 * period)
      {
        ++counters_.timestamp_gaps;
      }
      last_timestamp_ = state_.timestamp;
      latest_ = state_;
      has_state_ = true;
      if (callbacks_.on_state)
      {
        callbacks_.on_state(state_);
      }
    });
    if (!current(session))
    {
      return;
    }
    if (!intact)
    {
      ++counters_.malformed_packages;
      endSession(Status::failure("the stream broke: " + reader_.error()));
      return;
    }
    // Judged after what came was read: data that waited in the socket while this thread was busy elsewhere counts.
    if (Clock::now() > last_data_ + config_.data_timeout)
    {
      endSession(noData());
      return;
    }
    readMore(session);
  }

  Status noData() const
  {
    return Status::failure("no data package for " + std::to_string(config_.data_timeout.count()) + " ms");
  }

  /// Ends the session with @p message unless it is re-armed first. A wait whose completion was already queued when the
  /// timer was re-armed finds its arm number stale.
  void armDeadline(uint64_t session, std::chrono::milliseconds timeout, const std::string& message)
  {
    deadline_message_ = message;
    deadline_.expires_after(timeout);
    const uint64_t arm = ++deadline_arm_;
    deadline_.async_wait([self = shared_from_this(), session, arm](const error_code& ec) {
      if (!ec && self->current(session) && arm == self->deadline_arm_)
      {
        self->endSession(Status::failure(self->deadline_message_));
      }
    });
  }

  /// Due data_timeout after the last data package; moved on, not re-armed, by each package.
  void armDataDeadline(uint64_t session)
  {
    deadline_.expires_at(last_data_ + config_.data_timeout);
    const uint64_t arm = ++deadline_arm_;
    deadline_.async_wait([self = shared_from_this(), session, arm](const error_code& ec) {
      if (ec || !self->current(session) || arm != self->deadline_arm_)
      {
        return;
      }
      error_code ignored;
      if (Clock::now() >= self->last_data_ + self->config_.data_timeout && self->socket_.available(ignored) == 0)
      {
        self->endSession(self->noData());
        return;
      }
      if (Clock::now() >= self->last_data_ + self->config_.data_timeout)
      {
        // Bytes wait to be read (this thread was busy elsewhere): the read that takes them decides.
        self->deadline_.expires_after(std::chrono::milliseconds(1));
        const uint64_t retry_arm = ++self->deadline_arm_;
        self->deadline_.async_wait([self, session, retry_arm](const error_code& retry_ec) {
          if (!retry_ec && self->current(session) && retry_arm == self->deadline_arm_)
          {
            self->armDataDeadline(session);
          }
        });
        return;
      }
      self->armDataDeadline(session);
    });
  }

  void closeSocket()
  {
    error_code ignored;
    deadline_.cancel();
    socket_.close(ignored);
  }

  /// The session ended with @p ended: counted, logged and told; the next one starts at once (a recipe left without
  /// variables the controller lacks) or after reconnect_interval.
  void endSession(Status ended)
  {
    ++session_;
    closeSocket();
    if (stopping_)
    {
      return;
    }
    if (!failure_prefix_.empty())
    {
      ended = Status::failure(failure_prefix_ + ended.reason());
    }
    if (connect_again_at_once_)
    {
      connect_again_at_once_ = false;  // with the recipe this controller has (logged by onSetupAnswer())
      asio::post(io_thread_.context(), [self = shared_from_this()] { self->beginSession(); });
      return;
    }
    last_error_ = ended.reason();
    streaming_ = false;
    if (streamed_)
    {
      ++counters_.streams_lost;
      logTo(config_.log_handler, LogLevel::ERROR,
            "RTDE client: the robot's state stream ended: " + ended.reason() + "; connecting again");
      if (callbacks_.on_streaming)
      {
        callbacks_.on_streaming(false, ended.reason());
      }
    }
    else
    {
      ++counters_.failed_setups;
      setup_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return "RTDE client: no state stream from " + config_.robot_ip + ": " + ended.reason() + "; trying again in " +
               std::to_string(config_.reconnect_interval.count()) + " ms";
      });
    }
    if (stopping_)
    {
      return;
    }
    pause_.expires_after(config_.reconnect_interval);
    pause_.async_wait([self = shared_from_this()](const error_code& ec) {
      if (!ec)
      {
        self->beginSession();
      }
    });
  }

  void onTextMessage(const Package& package)
  {
    rtde::TextMessage message;
    const Status decoded = rtde::decodeTextMessage(package.payload, message);
    if (!decoded.ok())
    {
      noteMalformed(decoded);
      return;
    }
    ++counters_.text_messages;
    const LogLevel level = message.level <= static_cast<uint8_t>(rtde::TextMessage::Level::ERROR)     ? LogLevel::ERROR
                           : message.level == static_cast<uint8_t>(rtde::TextMessage::Level::WARNING) ? LogLevel::WARN
                                                                                                      : LogLevel::INFO;
    // Counted and passed on each; logged ten in ten seconds at most: a controller (or a peer) that floods them must
    // not flood the log.
    text_message_throttle_.log(config_.log_handler, level, [&] {
      return "RTDE client: the controller says (" + rtde::textMessageLevelName(message.level) + ", " + message.source +
             "): " + message.message;
    });
    if (callbacks_.on_text_message)
    {
      callbacks_.on_text_message(message);
    }
  }

  void noteMalformed(const Status& why)
  {
    ++counters_.malformed_packages;
    malformed_throttle_.log(config_.log_handler, LogLevel::WARN,
                            [&] { return "RTDE client: ignoring " + why.reason(); });
  }

  void noteUnexpected(const Package& package, const std::string& when)
  {
    ++counters_.unexpected_packages;
    unexpected_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
      const std::string type = rtde::isPackageType(package.type)
                                   ? rtde::toString(static_cast<PackageType>(package.type))
                                   : "of unknown type " + std::to_string(package.type);
      return "RTDE client: ignoring a package " + type + " (" + std::to_string(package.payload.size()) + " bytes) " +
             when;
    });
  }

  const RtdeClientConfig config_;
  const Callbacks callbacks_;
  IoThread& io_thread_;
  std::atomic<bool> stopping_{ false };

  // The I/O thread only.
  tcp::socket socket_;
  asio::steady_timer deadline_;
  asio::steady_timer pause_;
  uint64_t session_ = 0;
  Phase phase_ = Phase::CONNECTING;
  std::string where_;
  std::string deadline_message_;
  /// Counts the deadline's arms: only the last one's wait may act.
  uint64_t deadline_arm_ = 0;
  /// Put before the reason of a failure while the current request waits (which step failed).
  std::string failure_prefix_;
  PackageType awaited_ = PackageType::REQUEST_PROTOCOL_VERSION;
  AnswerHandler on_answer_ = nullptr;
  std::vector<uint8_t> write_buffer_;
  std::array<uint8_t, 4096> buffer_{};
  rtde::PackageReader reader_;
  bool streamed_ = false;
  std::string version_;
  double session_frequency_ = 0.0;
  std::vector<OutputVariable> session_recipe_;
  uint8_t recipe_id_ = 0;
  rtde::RobotState state_;
  Clock::time_point last_data_;
  double last_timestamp_ = -1.0;
  /// The configured recipe less the variables the robot lacked (left_out_); asked for from the next connection on.
  std::vector<OutputVariable> reduced_recipe_;
  std::vector<OutputVariable> left_out_;
  bool connect_again_at_once_ = false;
  LogThrottle setup_throttle_{ std::chrono::seconds(10) };
  LogThrottle text_message_throttle_{ std::chrono::seconds(10), 10 };
  LogThrottle malformed_throttle_;
  LogThrottle unexpected_throttle_;

  RtdeClientStatistics counters_;
  // What the readers copy.
  bool streaming_ = false;
  bool has_state_ = false;
  rtde::RobotState latest_;
  std::vector<OutputVariable> recipe_;
  double frequency_ = 0.0;
  std::string controller_version_;
  std::string last_error_;
};

RtdeClient::RtdeClient(RtdeClientConfig config, Callbacks callbacks)
{
  checkConfig(config);
  io_thread_ = takeOrStartIoThread(config.io_thread, "ur_rtde", config.log_handler);
  impl_ = std::make_shared<Impl>(std::move(config), std::move(callbacks), *io_thread_);
  impl_->start();
}

RtdeClient::~RtdeClient()
{
  impl_->close();
  impl_.reset();
  io_thread_.reset();
}

bool RtdeClient::isStreaming() const
{
  return impl_->isStreaming();
}

std::optional<rtde::RobotState> RtdeClient::latestState() const
{
  return impl_->latestState();
}

std::vector<rtde::OutputVariable> RtdeClient::activeRecipe() const
{
  return impl_->activeRecipe();
}

RtdeClientStatistics RtdeClient::statistics() const
{
  return impl_->statistics();
}

}  // namespace core
}  // namespace ur_reverse_interface
