// Internal helpers shared by the core's Boost.Asio servers. Not part of the public API.
#pragma once

#include <boost/asio.hpp>
#include <stdexcept>
#include <string>

namespace ur_reverse_interface
{
namespace core
{
/// Shows IPv4-mapped IPv6 addresses (from a server bound to "::") as plain IPv4.
inline boost::asio::ip::address normalizedAddress(const boost::asio::ip::address& address)
{
  if (address.is_v6() && address.to_v6().is_v4_mapped())
  {
    return boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, address.to_v6());
  }
  return address;
}

/// Parses an IP address, throwing std::runtime_error "<server>: <what> '<text>' is not an IP address".
inline boost::asio::ip::address parseIpAddress(const std::string& text, const std::string& server_name,
                                               const char* what)
{
  boost::system::error_code ec;
  const boost::asio::ip::address address = boost::asio::ip::make_address(text, ec);
  if (ec)
  {
    throw std::runtime_error(server_name + ": " + what + " '" + text + "' is not an IP address: " + ec.message());
  }
  return normalizedAddress(address);
}

/// The address a server binds: @p text, or every IPv4 address when it is empty (see parseIpAddress()).
inline boost::asio::ip::address bindAddressOf(const std::string& text, const std::string& server_name)
{
  return text.empty() ? boost::asio::ip::address(boost::asio::ip::address_v4::any())
                      : parseIpAddress(text, server_name, "bind_address");
}

/// Whom a server accepts: everyone, or only the robot at robot_ip.
struct RobotIpFilter
{
  /// Accepts everyone.
  RobotIpFilter() = default;
  /// Only the address @p text, or everyone when it is empty; throws as parseIpAddress() does.
  RobotIpFilter(const std::string& text, const std::string& server_name)
    : restricted(!text.empty()),
      address(restricted ? parseIpAddress(text, server_name, "robot_ip") : boost::asio::ip::address())
  {
  }

  /// True when @p peer may connect.
  bool admits(const boost::asio::ip::address& peer) const
  {
    return !restricted || peer == address;
  }

  bool restricted = false;
  /// The robot's address, when restricted.
  boost::asio::ip::address address;
};

/// "address:port", with brackets around IPv6 addresses.
inline std::string endpointText(const std::string& address, uint16_t port)
{
  return (address.find(':') == std::string::npos ? address : "[" + address + "]") + ":" + std::to_string(port);
}

/// Opens, binds and listens, throwing std::runtime_error "<server>: cannot listen on <address:port>: <reason>".
/// @return the port bound.
inline uint16_t listenOn(boost::asio::ip::tcp::acceptor& acceptor, const boost::asio::ip::tcp::endpoint& endpoint,
                         const std::string& server_name)
{
  boost::system::error_code ec;
  acceptor.open(endpoint.protocol(), ec);
  if (!ec)
  {
    acceptor.set_option(boost::asio::ip::tcp::acceptor::reuse_address(true), ec);
  }
  if (!ec && endpoint.address().is_v6())
  {
    // "::" serves IPv4 clients too, as IPv4-mapped addresses.
    acceptor.set_option(boost::asio::ip::v6_only(false), ec);
  }
  if (!ec)
  {
    acceptor.bind(endpoint, ec);
  }
  if (!ec)
  {
    acceptor.listen(boost::asio::socket_base::max_listen_connections, ec);
  }
  if (ec)
  {
    throw std::runtime_error(server_name + ": cannot listen on " +
                             endpointText(endpoint.address().to_string(), endpoint.port()) + ": " + ec.message());
  }
  return acceptor.local_endpoint().port();
}

}  // namespace core
}  // namespace ur_reverse_interface
