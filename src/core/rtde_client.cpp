#include "ur_reverse_interface/core/rtde_client.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace ur_reverse_interface
{
namespace core
{
using rtde::OutputVariable;
using rtde::Package;
using rtde::PackageType;

namespace
{
using Clock = std::chrono::steady_clock;

/// How a wait on the connection ended.
enum class Wait
{
  READY,
  TIMED_OUT,
  STOPPED,
};

/**
 * @brief One TCP connection to the controller, blocking with deadlines; another thread may interrupt every wait
 *        through wake().
 */
class Connection
{
public:
  explicit Connection(int wake_fd) : wake_fd_(wake_fd)
  {
  }
  ~Connection()
  {
    close();
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  Status connect(const std::string& host, uint16_t port, std::chrono::milliseconds timeout)
  {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV;
    addrinfo* found = nullptr;
    const int lookup = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found);
    if (lookup != 0 || found == nullptr)
    {
      return Status::failure("'" + host + "' is not an IP address: " + gai_strerror(lookup));
    }
    fd_ = ::socket(found->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0)
    {
      freeaddrinfo(found);
      return Status::failure(std::string("no socket: ") + std::strerror(errno));
    }
    const int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    const int started = ::connect(fd_, found->ai_addr, found->ai_addrlen);
    const int connect_errno = errno;
    freeaddrinfo(found);
    const std::string where = host + ":" + std::to_string(port);
    if (started != 0 && connect_errno != EINPROGRESS)
    {
      return Status::failure("cannot connect to " + where + ": " + std::strerror(connect_errno));
    }
    if (started != 0)
    {
      const Wait wait = waitFor(POLLOUT, Clock::now() + timeout);
      if (wait != Wait::READY)
      {
        return Status::failure(wait == Wait::STOPPED ? "stopped"
                                                     : "no connection to " + where + " within " +
                                                           std::to_string(timeout.count()) + " ms");
      }
      int error = 0;
      socklen_t length = sizeof error;
      ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &error, &length);
      if (error != 0)
      {
        return Status::failure("cannot connect to " + where + ": " + std::strerror(error));
      }
    }
    return Status::success();
  }

  Status send(const std::vector<uint8_t>& bytes, std::chrono::milliseconds timeout)
  {
    const auto deadline = Clock::now() + timeout;
    std::size_t sent = 0;
    while (sent < bytes.size())
    {
      const ssize_t result = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (result > 0)
      {
        sent += static_cast<std::size_t>(result);
        continue;
      }
      if (result < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
      {
        return Status::failure(std::string("sending to the controller failed: ") + std::strerror(errno));
      }
      const Wait wait = waitFor(POLLOUT, deadline);
      if (wait != Wait::READY)
      {
        return Status::failure(wait == Wait::STOPPED
                                   ? "stopped"
                                   : "the controller took no data for " + std::to_string(timeout.count()) + " ms");
      }
    }
    return Status::success();
  }

  /// Receives what has arrived, waiting until @p deadline for the first byte. @p received is 0 on a timeout.
  Status receive(uint8_t* buffer, std::size_t capacity, Clock::time_point deadline, std::size_t& received,
                 bool& stopped)
  {
    received = 0;
    stopped = false;
    for (;;)
    {
      const ssize_t result = ::recv(fd_, buffer, capacity, 0);
      if (result > 0)
      {
        received = static_cast<std::size_t>(result);
        return Status::success();
      }
      if (result == 0)
      {
        return Status::failure("the controller closed the connection");
      }
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
      {
        return Status::failure(std::string("reading from the controller failed: ") + std::strerror(errno));
      }
      const Wait wait = waitFor(POLLIN, deadline);
      if (wait == Wait::STOPPED)
      {
        stopped = true;
        return Status::success();
      }
      if (wait == Wait::TIMED_OUT)
      {
        return Status::success();
      }
    }
  }

  void close()
  {
    if (fd_ >= 0)
    {
      ::close(fd_);
      fd_ = -1;
    }
  }

private:
  Wait waitFor(short events, Clock::time_point deadline)
  {
    for (;;)
    {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
      pollfd fds[2] = { { fd_, events, 0 }, { wake_fd_, POLLIN, 0 } };
      const int ready = ::poll(fds, 2, static_cast<int>(std::max<int64_t>(0, left)));
      if (ready < 0 && errno != EINTR)
      {
        return Wait::TIMED_OUT;  // the caller gives the connection up; never a busy loop
      }
      if (ready > 0 && fds[1].revents != 0)
      {
        return Wait::STOPPED;
      }
      if (ready > 0)
      {
        return Wait::READY;
      }
      if (ready == 0 && Clock::now() >= deadline)
      {
        return Wait::TIMED_OUT;
      }
    }
  }

  int fd_ = -1;
  const int wake_fd_;
};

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

class RtdeClient::Impl
{
public:
  Impl(RtdeClientConfig config, Callbacks callbacks)
    : config_(std::move(config)), callbacks_(std::move(callbacks)), wake_fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK))
  {
    if (wake_fd_ < 0)
    {
      throw std::runtime_error(std::string("RTDE client: no eventfd: ") + std::strerror(errno));
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      recipe_ = config_.outputs;
    }
    thread_ = std::thread([this] { run(); });
  }

  ~Impl()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    pause_.notify_all();
    const uint64_t one = 1;
    (void)!::write(wake_fd_, &one, sizeof one);
    thread_.join();
    ::close(wake_fd_);
  }

  bool isStreaming() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return streaming_;
  }

  std::optional<rtde::RobotState> latestState() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!streaming_ || !has_state_)
    {
      return std::nullopt;
    }
    return latest_;
  }

  std::vector<OutputVariable> activeRecipe() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return recipe_;
  }

  RtdeClientStatistics statistics() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    RtdeClientStatistics statistics = counters_;
    statistics.streaming = streaming_;
    statistics.frequency = frequency_;
    statistics.controller_version = controller_version_;
    statistics.last_error = last_error_;
    return statistics;
  }

private:
  void run()
  {
    while (!stopping_)
    {
      ++counters_.connection_attempts;
      bool streamed = false;
      const Status ended = session(streamed);
      if (stopping_)
      {
        break;
      }
      if (connect_again_at_once_)
      {
        connect_again_at_once_ = false;  // with the recipe this controller has (logged by setUpOutputs())
        continue;
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        last_error_ = ended.reason();
        streaming_ = false;
      }
      if (streamed)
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
          return "RTDE client: no state stream from " + config_.robot_ip + ": " + ended.reason() +
                 "; trying again in " + std::to_string(config_.reconnect_interval.count()) + " ms";
        });
      }
      std::unique_lock<std::mutex> lock(mutex_);
      pause_.wait_for(lock, config_.reconnect_interval, [this] { return stopping_.load(); });
    }
  }

  /// One connection: setup, then the stream until it ends. @p streamed tells whether data streamed.
  Status session(bool& streamed)
  {
    Connection connection(wake_fd_);
    reader_.reset();
    Status status = connection.connect(config_.robot_ip, config_.port, config_.connect_timeout);
    if (!status.ok())
    {
      return status;
    }
    Package answer;
    status = request(connection, rtde::encodeRequestProtocolVersion(rtde::PROTOCOL_VERSION),
                     PackageType::REQUEST_PROTOCOL_VERSION, answer);
    if (!status.ok())
    {
      return status;
    }
    bool accepted = false;
    status = rtde::decodeAccepted(answer.payload, accepted);
    if (!status.ok() || !accepted)
    {
      return Status::failure("the controller does not speak RTDE protocol version " +
                             std::to_string(rtde::PROTOCOL_VERSION) + (status.ok() ? "" : ": " + status.reason()));
    }
    status = request(connection, rtde::encodeGetUrControlVersion(), PackageType::GET_URCONTROL_VERSION, answer);
    rtde::ControllerVersion version;
    if (status.ok())
    {
      status = rtde::decodeControllerVersion(answer.payload, version);
    }
    if (!status.ok())
    {
      return Status::failure("no controller version: " + status.reason());
    }
    const double frequency = config_.frequency > 0.0 ? config_.frequency : (version.major >= 5 ? 500.0 : 125.0);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      controller_version_ = version.toString();
      frequency_ = frequency;
    }
    uint8_t recipe_id = 0;
    std::vector<OutputVariable> recipe;
    status = setUpOutputs(connection, frequency, version.toString(), recipe, recipe_id);
    if (!status.ok())
    {
      return status;
    }
    status = request(connection, rtde::encodeStart(), PackageType::CONTROL_PACKAGE_START, answer);
    if (status.ok())
    {
      status = rtde::decodeAccepted(answer.payload, accepted);
    }
    if (!status.ok() || !accepted)
    {
      return Status::failure("the controller did not start the stream" + (status.ok() ? "" : ": " + status.reason()));
    }
    streamed = true;
    ++counters_.streams_started;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      streaming_ = true;
      has_state_ = false;
    }
    logTo(config_.log_handler, LogLevel::INFO,
          "RTDE client: streaming " + std::to_string(recipe.size()) + " variables at " + std::to_string(frequency) +
              " Hz from controller " + version.toString() + " at " + config_.robot_ip);
    if (callbacks_.on_streaming)
    {
      callbacks_.on_streaming(true, "");
    }
    return stream(connection, recipe, recipe_id, frequency);
  }

  /// Sets up the configured recipe; once without the variables the controller lacks when none of them is required.
  Status setUpOutputs(Connection& connection, double frequency, const std::string& version,
                      std::vector<OutputVariable>& recipe, uint8_t& recipe_id)
  {
    // The guide allows one output recipe per connection: a recipe without the variables this robot lacks is asked for
    // on the next connection. Kept for the client's life, whatever version the robot reports: a controller that
    // reported another version on every connection used to make the client connect again at once for ever.
    recipe = left_out_.empty() ? config_.outputs : reduced_recipe_;
    std::vector<uint8_t> setup;
    Status status = rtde::encodeSetupOutputs(frequency, namesOf(recipe), setup);
    Package answer;
    if (status.ok())
    {
      status = request(connection, setup, PackageType::CONTROL_PACKAGE_SETUP_OUTPUTS, answer);
    }
    rtde::SetupAnswer setup_answer;
    if (status.ok())
    {
      status = rtde::decodeSetupAnswer(answer.payload, setup_answer);
    }
    if (!status.ok())
    {
      return Status::failure("output recipe: " + status.reason());
    }
    const Status checked = rtde::checkSetupAnswer(recipe, setup_answer);
    if (checked.ok())
    {
      recipe_id = setup_answer.recipe_id;
      std::lock_guard<std::mutex> lock(mutex_);
      recipe_ = recipe;
      return Status::success();
    }
    if (setup_answer.types.size() != recipe.size())
    {
      return Status::failure("output recipe refused: " + checked.reason());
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
        return Status::failure("output recipe refused: " + checked.reason() + " (" + rtde::describe(recipe[i]).name +
                               " is required)");
      }
      left_out += (left_out.empty() ? "" : ", ") + std::string(rtde::describe(recipe[i]).name);
    }
    if (known.size() == recipe.size())
    {
      return Status::failure("output recipe refused: " + checked.reason());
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
          "RTDE client: controller " + version + " does not know " + left_out + "; connecting again without them");
    return Status::failure("the controller does not know " + left_out);
  }

  /// Sends @p bytes and waits for the answer of @p type; text messages that come meanwhile are delivered.
  Status request(Connection& connection, const std::vector<uint8_t>& bytes, PackageType type, Package& answer)
  {
    Status status = connection.send(bytes, config_.answer_timeout);
    if (!status.ok())
    {
      return status;
    }
    const auto deadline = Clock::now() + config_.answer_timeout;
    bool found = false;
    while (!found)
    {
      std::size_t received = 0;
      bool stopped = false;
      status = connection.receive(buffer_, sizeof buffer_, deadline, received, stopped);
      if (!status.ok() || stopped)
      {
        return stopped ? Status::failure("stopped") : status;
      }
      if (received == 0)
      {
        return Status::failure(std::string("no answer to ") + rtde::toString(type) + " within " +
                               std::to_string(config_.answer_timeout.count()) + " ms");
      }
      const bool intact = reader_.feed(buffer_, received, [&](const Package& package) {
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
        if (type == PackageType::CONTROL_PACKAGE_START &&
            package.type == static_cast<uint8_t>(PackageType::DATA_PACKAGE))
        {
          return;  // the guide: data may come just before the answer to START; the stream's next package follows
        }
        noteUnexpected(package, std::string("while waiting for ") + rtde::toString(type));
      });
      if (!intact)
      {
        return Status::failure("the stream broke: " + reader_.error());
      }
    }
    return Status::success();
  }

  Status stream(Connection& connection, const std::vector<OutputVariable>& recipe, uint8_t recipe_id, double frequency)
  {
    const double period = 1.0 / frequency;
    double last_timestamp = -1.0;
    rtde::RobotState state;
    // Only a decoded data package keeps the stream alive: text messages and packages that do not decode do not.
    Clock::time_point last_data = Clock::now();
    for (;;)
    {
      std::size_t received = 0;
      bool stopped = false;
      const Status status =
          connection.receive(buffer_, sizeof buffer_, last_data + config_.data_timeout, received, stopped);
      if (!status.ok() || stopped)
      {
        return stopped ? Status::failure("stopped") : status;
      }
      if (received == 0 || Clock::now() > last_data + config_.data_timeout)
      {
        return Status::failure("no data package for " + std::to_string(config_.data_timeout.count()) + " ms");
      }
      const bool intact = reader_.feed(buffer_, received, [&](const Package& package) {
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
        const Status decoded = rtde::decodeDataPackage(package.payload, recipe_id, recipe, state);
        if (!decoded.ok())
        {
          noteMalformed(decoded);
          return;
        }
        ++counters_.data_packages;
        last_data = Clock::now();
        if (last_timestamp >= 0.0 && state.timestamp - last_timestamp > 1.5 * period)
        {
          ++counters_.timestamp_gaps;
        }
        last_timestamp = state.timestamp;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          latest_ = state;
          has_state_ = true;
        }
        if (callbacks_.on_state)
        {
          callbacks_.on_state(state);
        }
      });
      if (!intact)
      {
        ++counters_.malformed_packages;
        return Status::failure("the stream broke: " + reader_.error());
      }
    }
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
  const int wake_fd_;
  std::atomic<bool> stopping_{ false };

  // The client's thread only.
  rtde::PackageReader reader_;
  /// The configured recipe less the variables the robot lacked (left_out_); asked for from the next connection on.
  std::vector<OutputVariable> reduced_recipe_;
  std::vector<OutputVariable> left_out_;
  bool connect_again_at_once_ = false;
  uint8_t buffer_[4096];
  LogThrottle setup_throttle_{ std::chrono::seconds(10) };
  LogThrottle text_message_throttle_{ std::chrono::seconds(10), 10 };
  LogThrottle malformed_throttle_;
  LogThrottle unexpected_throttle_;

  RtdeClientStatistics counters_;
  mutable std::mutex mutex_;  // guards what follows
  std::condition_variable pause_;
  bool streaming_ = false;
  bool has_state_ = false;
  rtde::RobotState latest_;
  std::vector<OutputVariable> recipe_;
  double frequency_ = 0.0;
  std::string controller_version_;
  std::string last_error_;

  std::thread thread_;
};

RtdeClient::RtdeClient(RtdeClientConfig config, Callbacks callbacks)
{
  checkConfig(config);
  impl_ = std::make_unique<Impl>(std::move(config), std::move(callbacks));
}

RtdeClient::~RtdeClient() = default;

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
