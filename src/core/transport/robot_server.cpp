#include "ur_reverse_interface/core/transport/robot_server.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "asio_helpers.h"
#include "ur_reverse_interface/core/transport/io_thread.h"

namespace ur_reverse_interface
{
namespace core
{
namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

const char* toString(SendResult result)
{
  switch (result)
  {
    case SendResult::SENT:
      return "SENT";
    case SendResult::NOT_CONNECTED:
      return "NOT_CONNECTED";
    case SendResult::TIMED_OUT:
      return "TIMED_OUT";
    case SendResult::FAILED:
      return "FAILED";
  }
  return "INVALID";
}

/// Lives as long as a handler of it is pending on the I/O thread (each holds it), so a shared thread may complete
/// them after the RobotServer is gone.
class RobotServer::Impl : public std::enable_shared_from_this<RobotServer::Impl>
{
public:
  Impl(RobotServerConfig config, Callbacks callbacks, IoThread& io_thread)
    : config_(std::move(config)),
      callbacks_(std::move(callbacks)),
      io_thread_(io_thread),
      acceptor_(io_thread.context()),
      accept_retry_timer_(io_thread.context())
  {
    if (config_.write_timeout.count() <= 0)
    {
      throw std::invalid_argument(config_.name + ": write_timeout must be positive");
    }
    const asio::ip::address bind_address = bindAddressOf(config_.bind_address, config_.name);
    robot_ip_ = RobotIpFilter(config_.robot_ip, config_.name);
    bound_port_ = listenOn(acceptor_, tcp::endpoint(bind_address, config_.port), config_.name);
    log(LogLevel::INFO, "listening on " + endpointText(bind_address.to_string(), bound_port_) +
                            (robot_ip_.restricted ? ", accepting only " + robot_ip_.address.to_string() : ""));
  }

  /// Starts accepting; once, right after construction.
  void start()
  {
    startAccept();
  }

  /// Closes the listening socket and the connection on the I/O thread and returns once they are closed; no callback
  /// runs after that.
  void close()
  {
    stopping_ = true;
    io_thread_.runAndWait([this] {
      error_code ignored;
      acceptor_.close(ignored);
      accept_retry_timer_.cancel();
      std::shared_ptr<Connection> connection;
      {
        std::lock_guard<std::mutex> lock(connection_mutex_);
        connection = std::move(connection_);
      }
      if (connection)
      {
        closeSocket(*connection);
      }
    });
  }

  uint16_t port() const
  {
    return bound_port_;
  }

  bool isConnected() const
  {
    std::lock_guard<std::mutex> lock(connection_mutex_);
    return connection_ != nullptr;
  }

  ConnectionInfo connection() const
  {
    std::lock_guard<std::mutex> lock(connection_mutex_);
    return connection_ ? connection_->info : ConnectionInfo{};
  }

  SendResult send(const uint8_t* data, std::size_t size, std::string* error, uint64_t expected_connection_id)
  {
    std::unique_lock<std::mutex> lock(connection_mutex_);
    if (!connection_ || (expected_connection_id != 0 && connection_->info.id != expected_connection_id))
    {
      ++counters_.failed_sends;
      if (error)
      {
        *error = connection_ ? "the robot reconnected since; the data was meant for its previous connection"
                             : "no robot is connected";
      }
      return SendResult::NOT_CONNECTED;
    }
    const int fd = connection_->socket.native_handle();
    const auto deadline = std::chrono::steady_clock::now() + config_.write_timeout;
    std::size_t sent = 0;
    while (sent < size)
    {
      const ssize_t result = ::send(fd, data + sent, size - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (result > 0)
      {
        sent += static_cast<std::size_t>(result);
        continue;
      }
      const int send_errno = errno;
      if (result < 0 && send_errno == EINTR)
      {
        continue;
      }
      if (result < 0 && (send_errno == EAGAIN || send_errno == EWOULDBLOCK))
      {
        const auto remaining = deadline - std::chrono::steady_clock::now();
        if (remaining > std::chrono::steady_clock::duration::zero())
        {
          pollfd writable{ fd, POLLOUT, 0 };
          const auto remaining_ms = std::chrono::ceil<std::chrono::milliseconds>(remaining).count();
          ::poll(&writable, 1, static_cast<int>(remaining_ms));
          continue;
        }
        return dropWhileSending(lock, SendResult::TIMED_OUT,
                                "the robot did not read its socket for " +
                                    std::to_string(config_.write_timeout.count()) + " ms (" + std::to_string(sent) +
                                    " of " + std::to_string(size) + " bytes sent)",
                                error);
      }
      return dropWhileSending(lock, SendResult::FAILED,
                              std::string("send failed: ") + (result == 0 ? "no progress" : std::strerror(send_errno)),
                              error);
    }
    counters_.bytes_sent += size;
    return SendResult::SENT;
  }

  bool drop(uint64_t connection_id, const std::string& reason)
  {
    std::unique_lock<std::mutex> lock(connection_mutex_);
    if (!connection_ || connection_->info.id != connection_id)
    {
      return false;
    }
    detach(lock, reason, LogLevel::WARN);
    return true;
  }

  RobotServerStatistics statistics() const
  {
    return counters_;
  }

private:
  struct Connection
  {
    Connection(tcp::socket accepted, ConnectionInfo connection_info)
      : socket(std::move(accepted)), info(std::move(connection_info))
    {
    }

    tcp::socket socket;
    ConnectionInfo info;
    std::array<uint8_t, 4096> read_buffer{};
    /// Set on the I/O thread once the socket is closed; later completions for it are stale.
    bool closed = false;
    /// Set by a sender that dropped the connection: why, and whether to reset rather than close gracefully.
    std::string drop_reason;
    bool abort_on_close = false;
  };

  void log(LogLevel level, const std::string& message) const
  {
    logTo(config_.log_handler, level, config_.name + ": " + message);
  }

  void startAccept()
  {
    acceptor_.async_accept([self = shared_from_this()](const error_code& ec, tcp::socket socket) {
      self->onAccept(ec, std::move(socket));
    });
  }

  void onAccept(const error_code& ec, tcp::socket socket)
  {
    if (stopping_ || ec == asio::error::operation_aborted)
    {
      return;
    }
    if (ec)
    {
      // For example too many open files: wait a little instead of spinning on the error.
      accept_error_throttle_.log(config_.log_handler, LogLevel::ERROR,
                                 [&] { return config_.name + ": accepting a connection failed: " + ec.message(); });
      accept_retry_timer_.expires_after(std::chrono::milliseconds(100));
      accept_retry_timer_.async_wait([self = shared_from_this()](const error_code& timer_ec) {
        if (!timer_ec && !self->stopping_)
        {
          self->startAccept();
        }
      });
      return;
    }
    handleNewConnection(std::move(socket));
    startAccept();
  }

  void handleNewConnection(tcp::socket socket)
  {
    error_code ec;
    const tcp::endpoint remote = socket.remote_endpoint(ec);
    if (ec)
    {
      // A peer can make this happen as fast as it can connect and reset: at most one line per second.
      drop_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return config_.name + ": dropping a connection whose peer is already gone: " + ec.message();
      });
      return;
    }
    const asio::ip::address remote_address = normalizedAddress(remote.address());
    ConnectionInfo info{ 0, remote_address.to_string(), remote.port() };

    if (!robot_ip_.admits(remote_address))
    {
      refuse(socket, info, "only robot_ip " + robot_ip_.address.to_string() + " may connect");
      return;
    }

    std::string busy_reason;
    {
      std::lock_guard<std::mutex> lock(connection_mutex_);
      if (connection_ && connection_->info.address != info.address)
      {
        busy_reason =
            "robot " + endpointText(connection_->info.address, connection_->info.port) + " is already connected";
      }
    }
    if (!busy_reason.empty())
    {
      refuse(socket, info, busy_reason);
      return;
    }

    configureSocket(socket);
    info.id = ++last_connection_id_;
    auto connection = std::make_shared<Connection>(std::move(socket), info);
    // The old connection is detached and reported before the new one is installed, so nothing meant for the old
    // robot program can reach the new one.
    std::shared_ptr<Connection> replaced;
    {
      std::lock_guard<std::mutex> lock(connection_mutex_);
      replaced = std::move(connection_);
    }
    if (replaced)
    {
      ++counters_.replaced_connections;
      // A robot (or anything at its address) can reconnect as fast as it likes: one line per second at most.
      reconnect_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
        return config_.name + ": robot " + endpointText(info.address, info.port) +
               " connected again; replacing its old connection from port " + std::to_string(replaced->info.port);
      });
      finishConnection(replaced, "replaced by a new connection from the same address");
    }
    {
      std::lock_guard<std::mutex> lock(connection_mutex_);
      connection_ = connection;
    }
    ++counters_.accepted_connections;
    connect_throttle_.log(config_.log_handler, LogLevel::INFO, [&] {
      return config_.name + ": robot connected from " + endpointText(info.address, info.port);
    });
    if (callbacks_.on_connect)
    {
      callbacks_.on_connect(info);
    }
    startRead(connection);
  }

  void refuse(tcp::socket& socket, const ConnectionInfo& info, const std::string& reason)
  {
    ++counters_.refused_connections;
    refusal_throttle_.log(config_.log_handler, LogLevel::WARN, [&] {
      return config_.name + ": refused connection from " + endpointText(info.address, info.port) + ": " + reason;
    });
    error_code ignored;
    socket.set_option(asio::socket_base::linger(true, 0), ignored);
    socket.close(ignored);
  }

  void configureSocket(tcp::socket& socket)
  {
    error_code ec;
    socket.set_option(tcp::no_delay(true), ec);
    if (ec)
    {
      log(LogLevel::WARN, "cannot set TCP_NODELAY: " + ec.message());
    }
    if (config_.send_buffer_bytes > 0)
    {
      socket.set_option(asio::socket_base::send_buffer_size(config_.send_buffer_bytes), ec);
      if (ec)
      {
        log(LogLevel::WARN, "cannot set the send buffer size: " + ec.message());
      }
    }
  }

  void startRead(const std::shared_ptr<Connection>& connection)
  {
    connection->socket.async_read_some(asio::buffer(connection->read_buffer),
                                       [self = shared_from_this(), connection](const error_code& ec, std::size_t size) {
                                         self->onRead(connection, ec, size);
                                       });
  }

  void onRead(const std::shared_ptr<Connection>& connection, const error_code& ec, std::size_t size)
  {
    if (stopping_ || connection->closed)
    {
      return;
    }
    if (ec)
    {
      std::string reason;
      {
        std::lock_guard<std::mutex> lock(connection_mutex_);
        reason = connection->drop_reason;
        if (connection_ == connection)
        {
          connection_.reset();
        }
      }
      if (reason.empty())
      {
        reason = ec == asio::error::eof ? "the robot closed the connection" : "connection lost: " + ec.message();
      }
      finishConnection(connection, reason);
      return;
    }
    counters_.bytes_received += size;
    if (callbacks_.on_data)
    {
      callbacks_.on_data(connection->info, connection->read_buffer.data(), size);
    }
    startRead(connection);
  }

  /// Closes a connection that is no longer the current one and reports it. Internal thread only.
  void finishConnection(const std::shared_ptr<Connection>& connection, const std::string& reason)
  {
    closeSocket(*connection);
    ++counters_.disconnections;
    log(LogLevel::INFO,
        "robot " + endpointText(connection->info.address, connection->info.port) + " disconnected: " + reason);
    if (callbacks_.on_disconnect)
    {
      callbacks_.on_disconnect(connection->info, reason);
    }
  }

  void closeSocket(Connection& connection)
  {
    error_code ignored;
    bool abort = false;
    {
      std::lock_guard<std::mutex> lock(connection_mutex_);
      abort = connection.abort_on_close;
    }
    if (abort)
    {
      // The robot stopped reading: reset instead of leaving unsent frames for the kernel to deliver later.
      connection.socket.set_option(asio::socket_base::linger(true, 0), ignored);
    }
    connection.socket.shutdown(tcp::socket::shutdown_both, ignored);
    connection.socket.close(ignored);
    connection.closed = true;
  }

  /// With @p lock held: detaches the connection for the I/O thread to close, unlocks, and logs @p reason at
  /// @p level.
  void detach(std::unique_lock<std::mutex>& lock, const std::string& reason, LogLevel level)
  {
    connection_->drop_reason = reason;
    connection_->abort_on_close = true;
    // shutdown() makes the pending read complete, so the I/O thread closes the socket and reports; the
    // descriptor stays open until then, so no other socket can reuse its number meanwhile.
    ::shutdown(connection_->socket.native_handle(), SHUT_RDWR);
    connection_.reset();
    lock.unlock();
    drop_throttle_.log(config_.log_handler, level,
                       [&] { return config_.name + ": dropping the robot connection: " + reason; });
  }

  /// Called by send() with the lock held: detaches the connection and wakes the I/O thread to close it.
  SendResult dropWhileSending(std::unique_lock<std::mutex>& lock, SendResult result, const std::string& reason,
                              std::string* error)
  {
    ++counters_.failed_sends;
    detach(lock, reason, LogLevel::ERROR);
    if (error)
    {
      *error = reason;
    }
    return result;
  }

  const RobotServerConfig config_;
  const Callbacks callbacks_;
  RobotIpFilter robot_ip_;
  uint16_t bound_port_ = 0;

  IoThread& io_thread_;
  tcp::acceptor acceptor_;
  asio::steady_timer accept_retry_timer_;
  std::atomic<bool> stopping_{ false };

  /// Guards connection_ and the use of its descriptor by senders.
  mutable std::mutex connection_mutex_;
  std::shared_ptr<Connection> connection_;
  uint64_t last_connection_id_ = 0;  // I/O thread only

  LogThrottle refusal_throttle_;
  LogThrottle accept_error_throttle_;
  LogThrottle reconnect_throttle_;
  LogThrottle connect_throttle_;
  /// Drops a peer can cause one after another (connect and reset, connect and stop reading).
  LogThrottle drop_throttle_;

  RobotServerStatistics counters_;
};

RobotServer::RobotServer(RobotServerConfig config, Callbacks callbacks)
  : io_thread_(takeOrStartIoThread(config.io_thread, "ur_io", config.log_handler))
{
  impl_ = std::make_shared<Impl>(std::move(config), std::move(callbacks), *io_thread_);
  impl_->start();
}

RobotServer::~RobotServer()
{
  impl_->close();
  impl_.reset();
  // A thread of its own stops here; pending handlers still hold what they need.
  io_thread_.reset();
}

uint16_t RobotServer::port() const
{
  return impl_->port();
}

bool RobotServer::isConnected() const
{
  return impl_->isConnected();
}

ConnectionInfo RobotServer::connection() const
{
  return impl_->connection();
}

SendResult RobotServer::send(const uint8_t* data, std::size_t size, std::string* error, uint64_t expected_connection_id)
{
  return impl_->send(data, size, error, expected_connection_id);
}

bool RobotServer::drop(uint64_t connection_id, const std::string& reason)
{
  return impl_->drop(connection_id, reason);
}

RobotServerStatistics RobotServer::statistics() const
{
  return impl_->statistics();
}

void RobotServer::runOnIoThread(const std::function<void()>& work)
{
  io_thread_->runAndWait(work);
}

}  // namespace core
}  // namespace ur_reverse_interface
