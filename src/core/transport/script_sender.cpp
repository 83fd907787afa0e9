#include "ur_reverse_interface/core/transport/script_sender.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <functional>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "asio_helpers.h"
#include "ur_reverse_interface/core/protocol/request_line_reader.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

namespace
{
/// Bytes to read from the robot's primary or secondary interface before closing (the manual's "at least 79").
constexpr std::size_t ROBOT_GREETING_BYTES = 79;
}  // namespace

/// Lives as long as a handler of it or of a client is pending on the I/O thread (each holds it).
class ScriptSender::Impl : public std::enable_shared_from_this<ScriptSender::Impl>
{
public:
  Impl(ScriptSenderConfig config, std::string program_template, RobotProgramSettings settings, IoThread& io_thread)
    : config_(std::move(config)),
      program_template_(std::move(program_template)),
      settings_(std::move(settings)),
      io_thread_(io_thread),
      acceptor_(io_thread.context())
  {
    RobotProgramSettings check = settings_;
    if (check.pc_address.empty())
    {
      check.pc_address = "127.0.0.1";
    }
    std::string ignored;
    const Status filled = fillRobotProgram(program_template_, check, ignored);
    if (!filled.ok())
    {
      throw std::runtime_error("script sender: the robot program is not usable: " + filled.reason());
    }
    if (config_.max_request_bytes == 0 || config_.max_clients == 0 || config_.request_timeout.count() <= 0 ||
        config_.write_timeout.count() <= 0)
    {
      throw std::invalid_argument(
          "script sender: max_request_bytes, max_clients, request_timeout and write_timeout must be positive");
    }
    const asio::ip::address bind_address = bindAddressOf(config_.bind_address, "script sender");
    robot_ip_ = RobotIpFilter(config_.robot_ip, "script sender");
    bound_port_ = listenOn(acceptor_, tcp::endpoint(bind_address, config_.port), "script sender");
    log(LogLevel::INFO, "listening on " + endpointText(bind_address.to_string(), bound_port_));
  }

  /// Starts accepting; once, right after construction.
  void start()
  {
    startAccept();
  }

  /// Closes the listening socket and every client on the I/O thread and returns once they are closed.
  void close()
  {
    io_thread_.runAndWait([this] {
      stopping_ = true;
      error_code ignored;
      acceptor_.close(ignored);
      for (const auto& session : sessions_)
      {
        session->close();
      }
      sessions_.clear();
    });
  }

  uint16_t port() const
  {
    return bound_port_;
  }

  ScriptSenderStatistics statistics() const
  {
    return counters_;
  }

private:
  /// One client. Lives on the I/O thread; kept alive by its pending handlers and by sessions_.
  class Session : public std::enable_shared_from_this<Session>
  {
  public:
    Session(std::shared_ptr<Impl> owner, tcp::socket socket, std::string peer, uint64_t sequence)
      : owner_(std::move(owner)),
        socket_(std::move(socket)),
        deadline_timer_(socket_.get_executor()),
        peer_(std::move(peer)),
        sequence_(sequence),
        line_reader_(owner_->config_.max_request_bytes)
    {
    }

    void start()
    {
      armDeadline(owner_->config_.request_timeout, "sent no complete request within");
      readRequest();
    }

    void close()
    {
      error_code ignored;
      deadline_timer_.cancel();
      socket_.shutdown(tcp::socket::shutdown_both, ignored);
      socket_.close(ignored);
    }

  private:
    void readRequest()
    {
      auto self = shared_from_this();
      socket_.async_read_some(asio::buffer(read_buffer_), [this, self](const error_code& ec, std::size_t size) {
        if (owner_->stopping_)
        {
          return;
        }
        if (ec)
        {
          owner_->finished(*this);
          return;
        }
        unprocessed_.append(reinterpret_cast<const char*>(read_buffer_.data()), size);
        processRequests();
      });
    }

    /// Drops the client unless the deadline is re-armed or cancelled first; bytes that trickle in do not move it.
    void armDeadline(std::chrono::milliseconds timeout, const std::string& what)
    {
      deadline_timer_.expires_after(timeout);
      auto self = shared_from_this();
      deadline_timer_.async_wait([this, self, timeout, what](const error_code& ec) {
        if (!ec && !owner_->stopping_)
        {
          owner_->drop(*this, what + " " + std::to_string(timeout.count()) + " ms");
        }
      });
    }

    /// Handles the complete lines received so far, one at a time: an answer is sent before the next line is read.
    void processRequests()
    {
      while (!unprocessed_.empty())
      {
        std::size_t consumed = 0;
        std::string line;
        const RequestLineReader::Result result = line_reader_.feed(
            reinterpret_cast<const uint8_t*>(unprocessed_.data()), unprocessed_.size(), consumed, line);
        unprocessed_.erase(0, consumed);
        if (result == RequestLineReader::Result::TOO_LONG)
        {
          owner_->drop(*this, "sent more than " + std::to_string(owner_->config_.max_request_bytes) +
                                  " bytes without a newline");
          return;
        }
        if (result == RequestLineReader::Result::NEED_MORE)
        {
          break;
        }
        if (line != PROGRAM_REQUEST)
        {
          owner_->ignoreRequest(peer_, line);
          continue;
        }
        sendProgram();
        return;
      }
      readRequest();
    }

    void sendProgram()
    {
      const Status status = owner_->programFor(socket_, response_);
      if (!status.ok())
      {
        owner_->drop(*this, "cannot fill the program: " + status.reason());
        return;
      }
      response_ += '\n';
      armDeadline(owner_->config_.write_timeout, "did not take the program within");
      auto self = shared_from_this();
      asio::async_write(socket_, asio::buffer(response_), [this, self](const error_code& write_ec, std::size_t) {
        if (owner_->stopping_)
        {
          return;
        }
        if (write_ec)
        {
          if (write_ec != asio::error::operation_aborted)
          {
            owner_->drop(*this, "sending the program failed: " + write_ec.message());
          }
          return;
        }
        owner_->programSent(peer_);
        armDeadline(owner_->config_.request_timeout, "sent no complete request within");
        processRequests();
      });
    }

    const std::shared_ptr<Impl> owner_;
    tcp::socket socket_;
    asio::steady_timer deadline_timer_;
    std::string peer_;
    /// Order of acceptance: the smallest is the longest-connected client.
    uint64_t sequence_ = 0;
    std::array<uint8_t, 1024> read_buffer_{};
    std::string unprocessed_;
    RequestLineReader line_reader_;
    std::string response_;

    friend class Impl;
  };

  void log(LogLevel level, const std::string& message) const
  {
    logTo(config_.log_handler, level, "script sender: " + message);
  }

  void startAccept()
  {
    acceptor_.async_accept([this, self = shared_from_this()](const error_code& ec, tcp::socket socket) {
      if (stopping_ || ec == asio::error::operation_aborted)
      {
        return;
      }
      if (ec)
      {
        accept_error_throttle_.log(config_.log_handler, LogLevel::ERROR,
                                   [&] { return "script sender: accepting a connection failed: " + ec.message(); });
      }
      else
      {
        onAccept(std::move(socket));
      }
      startAccept();
    });
  }

  void onAccept(tcp::socket socket)
  {
    error_code ec;
    const tcp::endpoint remote = socket.remote_endpoint(ec);
    if (ec)
    {
      return;
    }
    const asio::ip::address address = normalizedAddress(remote.address());
    const std::string peer = endpointText(address.to_string(), remote.port());
    std::string refusal;
    if (!robot_ip_.admits(address))
    {
      refusal = "only robot_ip " + robot_ip_.address.to_string() + " is served";
    }
    if (!refusal.empty())
    {
      ++counters_.refused_connections;
      refusal_throttle_.log(config_.log_handler, LogLevel::WARN,
                            [&] { return "script sender: refused connection from " + peer + ": " + refusal; });
      socket.set_option(asio::socket_base::linger(true, 0), ec);
      socket.close(ec);
      return;
    }
    if (sessions_.size() >= config_.max_clients)
    {
      const auto oldest = std::min_element(sessions_.begin(), sessions_.end(),
                                           [](const auto& a, const auto& b) { return a->sequence_ < b->sequence_; });
      const std::string reason = "was the longest connected of the " + std::to_string(sessions_.size()) +
                                 " clients the limit allows; making room for " + peer;
      Session& session = **oldest;
      drop(session, reason);
    }
    ++counters_.accepted_connections;
    auto session = std::make_shared<Session>(shared_from_this(), std::move(socket), peer, ++session_sequence_);
    sessions_.insert(session);
    session->start();
  }

  Status programFor(const tcp::socket& socket, std::string& program) const
  {
    RobotProgramSettings settings = settings_;
    if (settings.pc_address.empty())
    {
      error_code ec;
      const tcp::endpoint local = socket.local_endpoint(ec);
      if (ec)
      {
        return Status::failure("cannot tell the local address: " + ec.message());
      }
      settings.pc_address = normalizedAddress(local.address()).to_string();
    }
    return fillRobotProgram(program_template_, settings, program);
  }

  void ignoreRequest(const std::string& peer, const std::string& line)
  {
    ++counters_.ignored_requests;
    ignored_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
      std::string shown = line.substr(0, 64);
      for (char& c : shown)
      {
        c = (c >= 0x20 && c < 0x7f) ? c : '?';
      }
      return "script sender: ignoring request '" + shown + (line.size() > 64 ? "...'" : "'") + " from " + peer +
             " (only '" + PROGRAM_REQUEST + "' is answered)";
    });
  }

  void programSent(const std::string& peer)
  {
    ++counters_.programs_sent;
    sent_throttle_.log(config_.log_handler, LogLevel::INFO,
                       [&] { return "script sender: sent the robot program to " + peer; });
  }

  void drop(Session& session, const std::string& reason)
  {
    ++counters_.dropped_clients;
    // Peers decide how often this happens: one line per second at most, with the count of the others.
    drop_throttle_.log(config_.log_handler, LogLevel::WARN,
                       [&] { return "script sender: disconnecting " + session.peer_ + ": it " + reason; });
    finished(session);
  }

  void finished(Session& session)
  {
    session.close();
    for (auto it = sessions_.begin(); it != sessions_.end(); ++it)
    {
      if (it->get() == &session)
      {
        sessions_.erase(it);
        break;
      }
    }
  }

  const ScriptSenderConfig config_;
  const std::string program_template_;
  const RobotProgramSettings settings_;
  RobotIpFilter robot_ip_;
  uint16_t bound_port_ = 0;

  IoThread& io_thread_;
  tcp::acceptor acceptor_;
  bool stopping_ = false;                        // I/O thread only
  std::set<std::shared_ptr<Session>> sessions_;  // I/O thread only

  LogThrottle refusal_throttle_;
  LogThrottle ignored_throttle_;
  LogThrottle accept_error_throttle_;
  LogThrottle drop_throttle_;
  LogThrottle sent_throttle_;
  uint64_t session_sequence_ = 0;  // I/O thread only

  ScriptSenderStatistics counters_;
};

ScriptSender::ScriptSender(ScriptSenderConfig config, std::string program_template, RobotProgramSettings settings)
  : io_thread_(takeOrStartIoThread(config.io_thread, "ur_io", config.log_handler))
{
  impl_ = std::make_shared<Impl>(std::move(config), std::move(program_template), std::move(settings), *io_thread_);
  impl_->start();
}

ScriptSender::~ScriptSender()
{
  impl_->close();
  impl_.reset();
  io_thread_.reset();
}

uint16_t ScriptSender::port() const
{
  return impl_->port();
}

ScriptSenderStatistics ScriptSender::statistics() const
{
  return impl_->statistics();
}

namespace
{
/// sendProgramToSecondaryInterface()'s steps on an io_context: connect, read the robot's greeting, send the program;
/// each step within the timeout. Kept alive by its pending handlers.
class SecondaryInterfaceSend : public std::enable_shared_from_this<SecondaryInterfaceSend>
{
public:
  SecondaryInterfaceSend(asio::io_context& io, const asio::ip::address& address, uint16_t port,
                         const std::string& program_template, RobotProgramSettings settings,
                         std::chrono::milliseconds timeout, std::function<void(const Status&)> done)
    : socket_(io),
      timer_(io),
      endpoint_(address, port),
      target_(endpointText(address.to_string(), port)),
      program_template_(program_template),
      settings_(std::move(settings)),
      timeout_(timeout),
      done_(std::move(done))
  {
  }

  void start()
  {
    step_ = Step::CONNECT;
    armDeadline();
    socket_.async_connect(endpoint_, [self = shared_from_this()](const error_code& ec) { self->onConnected(ec); });
  }

  /// Ends the send with failure (@p why); the callback runs now, unless it already ran.
  void cancel(const std::string& why)
  {
    finish(Status::failure(why));
  }

private:
  enum class Step
  {
    CONNECT,
    GREETING,
    WRITE,
  };

  /// A wait whose completion was already queued when the timer was re-armed finds its arm number stale.
  void armDeadline()
  {
    timer_.expires_after(timeout_);
    const uint64_t arm = ++deadline_arm_;
    timer_.async_wait([self = shared_from_this(), arm](const error_code& ec) {
      if (!ec && arm == self->deadline_arm_)
      {
        self->onDeadline();
      }
    });
  }

  void onDeadline()
  {
    const std::string ms = std::to_string(timeout_.count());
    switch (step_)
    {
      case Step::CONNECT:
        finish(Status::failure("cannot reach the robot's secondary interface at " + target_ + " within " + ms + " ms"));
        return;
      case Step::GREETING:
        finish(greetingMissing());
        return;
      case Step::WRITE:
        finish(Status::failure("sending the program to " + target_ + " timed out after " + ms + " ms"));
        return;
    }
  }

  void onConnected(const error_code& ec)
  {
    if (finished_)
    {
      return;
    }
    if (ec)
    {
      finish(Status::failure("cannot connect to the robot's secondary interface at " + target_ + ": " + ec.message()));
      return;
    }
    if (settings_.pc_address.empty())
    {
      error_code ignored;
      settings_.pc_address = normalizedAddress(socket_.local_endpoint(ignored).address()).to_string();
    }
    const Status filled = fillRobotProgram(program_template_, settings_, program_);
    if (!filled.ok())
    {
      finish(filled);
      return;
    }
    program_ = wrapAsProgram(program_);
    // A robot's interface sends its state at once, whatever the client sends: read the first 79 bytes of it before
    // sending anything, so that a peer that is no robot (it closes at once, or never sends) never gets the program,
    // and a robot's slow greeting never makes a retry send it twice. Reading them also lets TCP close orderly (the
    // manual, "Connecting to URControl": closing with unread data resets the connection, and the robot may then drop
    // the program before running it).
    step_ = Step::GREETING;
    armDeadline();
    readGreeting();
  }

  void readGreeting()
  {
    socket_.async_read_some(asio::buffer(discard_), [self = shared_from_this()](const error_code& ec, std::size_t n) {
      self->onGreeting(ec, n);
    });
  }

  void onGreeting(const error_code& ec, std::size_t bytes)
  {
    if (finished_)
    {
      return;
    }
    greeting_bytes_ += bytes;
    if (greeting_bytes_ >= ROBOT_GREETING_BYTES)
    {
      step_ = Step::WRITE;
      armDeadline();
      asio::async_write(
          socket_, asio::buffer(program_),
          [self = shared_from_this()](const error_code& write_ec, std::size_t) { self->onWritten(write_ec); });
      return;
    }
    if (ec)
    {
      finish(greetingMissing());
      return;
    }
    readGreeting();
  }

  void onWritten(const error_code& ec)
  {
    if (finished_)
    {
      return;
    }
    if (ec)
    {
      finish(Status::failure("sending the program to " + target_ + " failed: " + ec.message()));
      return;
    }
    error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_send, ignored);
    finish(Status::success());
  }

  Status greetingMissing() const
  {
    return Status::failure("the secondary interface at " + target_ + " sent " + std::to_string(greeting_bytes_) +
                           " bytes of its state within " + std::to_string(timeout_.count()) + " ms, not the at least " +
                           std::to_string(ROBOT_GREETING_BYTES) +
                           " a robot sends at once: not a robot's interface, or it closed; nothing was sent");
  }

  void finish(const Status& outcome)
  {
    if (finished_)
    {
      return;
    }
    finished_ = true;
    timer_.cancel();
    error_code ignored;
    socket_.close(ignored);
    done_(outcome);
  }

  tcp::socket socket_;
  asio::steady_timer timer_;
  const tcp::endpoint endpoint_;
  const std::string target_;
  const std::string program_template_;
  RobotProgramSettings settings_;
  const std::chrono::milliseconds timeout_;
  const std::function<void(const Status&)> done_;
  Step step_ = Step::CONNECT;
  uint64_t deadline_arm_ = 0;
  std::string program_;
  std::array<uint8_t, 512> discard_{};
  std::size_t greeting_bytes_ = 0;
  bool finished_ = false;
};
}  // namespace

struct ProgramSend::Impl
{
  std::shared_ptr<SecondaryInterfaceSend> send;
};

ProgramSend::ProgramSend(std::shared_ptr<Impl> impl) : impl_(std::move(impl))
{
}

void ProgramSend::cancel(const std::string& why)
{
  if (impl_ && impl_->send)
  {
    impl_->send->cancel(why);
  }
}

ProgramSend startProgramSendToSecondaryInterface(IoThread& io_thread, const std::string& robot_ip,
                                                 const std::string& program_template, RobotProgramSettings settings,
                                                 uint16_t port, std::chrono::milliseconds timeout,
                                                 std::function<void(const Status&)> done)
{
  error_code ec;
  const asio::ip::address address = asio::ip::make_address(robot_ip, ec);
  if (ec)
  {
    done(Status::failure("robot_ip '" + robot_ip + "' is not an IP address"));
    return ProgramSend(nullptr);
  }
  auto impl = std::make_shared<ProgramSend::Impl>();
  impl->send = std::make_shared<SecondaryInterfaceSend>(io_thread.context(), address, port, program_template,
                                                        std::move(settings), timeout, std::move(done));
  impl->send->start();
  return ProgramSend(impl);
}

Status sendProgramToSecondaryInterface(const std::string& robot_ip, const std::string& program_template,
                                       RobotProgramSettings settings, uint16_t port, std::chrono::milliseconds timeout)
{
  error_code ec;
  const asio::ip::address address = asio::ip::make_address(robot_ip, ec);
  if (ec)
  {
    return Status::failure("robot_ip '" + robot_ip + "' is not an IP address");
  }
  asio::io_context io;
  Status outcome = Status::failure("internal error: the send to the secondary interface never ended");
  auto send = std::make_shared<SecondaryInterfaceSend>(io, address, port, program_template, std::move(settings),
                                                       timeout, [&outcome](const Status& status) { outcome = status; });
  send->start();
  send.reset();
  io.run();
  return outcome;
}

}  // namespace core
}  // namespace ur_reverse_interface
