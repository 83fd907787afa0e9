// The RTDE client against a scripted controller that answers what a test tells it to: refusals, malformed and
// unexpected packages, a broken stream. (The normal stream against the simulated controller: test_rtde.)

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <functional>
#include <thread>

#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/rtde_client.h"

using namespace ur_reverse_interface::core;
using namespace ur_reverse_interface::core::testing_helpers;
using rtde::OutputVariable;
using Bytes = std::vector<uint8_t>;

namespace
{
Bytes package(uint8_t type, const Bytes& payload)
{
  Bytes bytes(payload.size() + 3);
  bytes[0] = static_cast<uint8_t>(bytes.size() >> 8);
  bytes[1] = static_cast<uint8_t>(bytes.size());
  bytes[2] = type;
  std::copy(payload.begin(), payload.end(), bytes.begin() + 3);
  return bytes;
}

Bytes textPayload(const std::string& message, const std::string& source, uint8_t level)
{
  Bytes payload{ static_cast<uint8_t>(message.size()) };
  payload.insert(payload.end(), message.begin(), message.end());
  payload.push_back(static_cast<uint8_t>(source.size()));
  payload.insert(payload.end(), source.begin(), source.end());
  payload.push_back(level);
  return payload;
}

/// The guide's type of each variable of the client's default recipe, comma-separated.
std::string defaultTypes()
{
  std::string types;
  for (const OutputVariable variable : rtde::defaultOutputRecipe())
  {
    types += (types.empty() ? "" : ",") + std::string(rtde::toString(rtde::describe(variable).type));
  }
  return types;
}

/// A data package of the default recipe with every value 0 but the timestamp.
Bytes dataPackage(uint8_t recipe_id, double timestamp)
{
  Bytes payload(rtde::dataPackagePayloadBytes(rtde::defaultOutputRecipe()), 0);
  payload[0] = recipe_id;
  uint64_t bits = 0;
  std::memcpy(&bits, &timestamp, sizeof bits);
  for (int i = 0; i < 8; ++i)
  {
    payload[1 + i] = static_cast<uint8_t>(bits >> (56 - 8 * i));
  }
  return package('U', payload);
}

/**
 * @brief A controller on loopback whose every connection runs @p script: it reads the client's requests with
 *        nextRequest() and writes what the test wants with send().
 */
class ScriptedController
{
public:
  class Session
  {
  public:
    explicit Session(int fd) : fd_(fd)
    {
    }
    /// The type of the next request, or 0 when the client closed or nothing came within 2 s.
    uint8_t nextRequest(Bytes* payload = nullptr)
    {
      uint8_t header[3];
      if (!readExact(header, 3))
      {
        return 0;
      }
      Bytes body((header[0] << 8 | header[1]) - 3);
      if (!readExact(body.data(), body.size()))
      {
        return 0;
      }
      if (payload)
      {
        *payload = body;
      }
      return header[2];
    }
    void send(const Bytes& bytes)
    {
      (void)!::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    }
    /// Answers version 2, the controller version and the default recipe with @p recipe_id and @p types.
    bool setUp(uint8_t recipe_id = 1, const std::string& types = defaultTypes())
    {
      if (nextRequest() != 'V')
      {
        return false;
      }
      send(package('V', { 1 }));
      if (nextRequest() != 'v')
      {
        return false;
      }
      send(package('v', { 0, 0, 0, 5, 0, 0, 0, 23, 0, 0, 0, 0, 0, 0, 0, 0 }));
      if (nextRequest() != 'O')
      {
        return false;
      }
      Bytes answer{ recipe_id };
      answer.insert(answer.end(), types.begin(), types.end());
      send(package('O', answer));
      return true;
    }
    bool start()
    {
      if (nextRequest() != 'S')
      {
        return false;
      }
      send(package('S', { 1 }));
      return true;
    }

  private:
    bool readExact(uint8_t* data, std::size_t size)
    {
      std::size_t done = 0;
      while (done < size)
      {
        pollfd fd{ fd_, POLLIN, 0 };
        if (::poll(&fd, 1, 2000) <= 0)
        {
          return false;
        }
        const ssize_t got = ::recv(fd_, data + done, size - done, 0);
        if (got <= 0)
        {
          return false;
        }
        done += static_cast<std::size_t>(got);
      }
      return true;
    }
    int fd_;
  };

  /// What the controller does on each connection (numbered from 1).
  using Script = std::function<void(Session&, int connection)>;

  explicit ScriptedController(Script script) : script_(std::move(script))
  {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(listen_fd_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    EXPECT_EQ(::listen(listen_fd_, 4), 0);
    socklen_t length = sizeof address;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~ScriptedController()
  {
    stopping_ = true;
    ::shutdown(listen_fd_, SHUT_RDWR);
    thread_.join();
    ::close(listen_fd_);
  }
  uint16_t port() const
  {
    return port_;
  }
  int connections() const
  {
    return connections_;
  }

private:
  void serve()
  {
    while (!stopping_)
    {
      pollfd fd{ listen_fd_, POLLIN, 0 };
      if (::poll(&fd, 1, 50) <= 0 || stopping_)
      {
        continue;
      }
      const int client = ::accept(listen_fd_, nullptr, nullptr);
      if (client < 0)
      {
        continue;
      }
      Session session(client);
      script_(session, ++connections_);
      ::close(client);
    }
  }

  std::function<void(Session&, int)> script_;
  int listen_fd_ = -1;
  uint16_t port_ = 0;
  std::atomic<bool> stopping_{ false };
  std::atomic<int> connections_{ 0 };
  std::thread thread_;
};

struct ClientUnderTest
{
  explicit ClientUnderTest(uint16_t port, std::function<void(RtdeClientConfig&)> adjust = {})
  {
    RtdeClientConfig config;
    config.robot_ip = "127.0.0.1";
    config.port = port;
    config.reconnect_interval = 20ms;
    // Long enough that no stall of the scripted controller or of a test thread ends a setup or a stream; a test of the
    // timeouts themselves sets its own.
    config.answer_timeout = 5s;
    config.data_timeout = 5s;
    config.log_handler = log.handler();
    if (adjust)
    {
      adjust(config);
    }
    RtdeClient::Callbacks callbacks;
    callbacks.on_state = [this](const rtde::RobotState& state) { states.record(state.timestamp); };
    callbacks.on_text_message = [this](const rtde::TextMessage& message) { texts.record(message.message); };
    callbacks.on_streaming = [this](bool streaming, const std::string& reason) {
      streams.record(streaming ? "started" : "lost: " + reason);
    };
    client = std::make_unique<RtdeClient>(config, callbacks);
  }
  /// Waits for the first failed setup, then expects the last error to contain each of @p words.
  void expectSetupFailure(std::initializer_list<const char*> words)
  {
    ASSERT_TRUE(waitUntil([&] { return client->statistics().failed_setups >= 1; }));
    for (const char* word : words)
    {
      EXPECT_NE(client->statistics().last_error.find(word), std::string::npos) << client->statistics().last_error;
    }
  }
  LogCapture log;
  EventRecorder<double> states;
  EventRecorder<std::string> texts;
  EventRecorder<std::string> streams;
  std::unique_ptr<RtdeClient> client;
};
}  // namespace

TEST(RtdeClientSetup, AControllerThatRefusesVersion2IsLoggedAndTriedAgain)
{
  ScriptedController controller([](ScriptedController::Session& session, int) {
    if (session.nextRequest() == 'V')
    {
      session.send(package('V', { 0 }));
    }
    session.nextRequest();  // the client closes
  });
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(waitUntil([&] { return test.client->statistics().failed_setups >= 2; }));
  EXPECT_NE(test.client->statistics().last_error.find("does not speak RTDE protocol version 2"), std::string::npos)
      << test.client->statistics().last_error;
  EXPECT_TRUE(test.log.waitFor("WARN RTDE client: no state stream from 127.0.0.1: the controller does not speak"));
  EXPECT_GE(controller.connections(), 2);
  EXPECT_EQ(test.client->statistics().streams_started, 0u);
}

TEST(RtdeClientSetup, AControllerThatDoesNotAnswerTimesOut)
{
  ScriptedController controller([](ScriptedController::Session& session, int) {
    session.nextRequest();
    session.nextRequest();
  });
  ClientUnderTest test(controller.port(), [](RtdeClientConfig& config) { config.answer_timeout = 300ms; });
  test.expectSetupFailure({ "no answer to REQUEST_PROTOCOL_VERSION within 300 ms" });
}

TEST(RtdeClientSetup, ARequiredVariableTheControllerLacksFailsTheSetupWithoutARetry)
{
  // actual_q, which the driver needs, NOT_FOUND.
  std::vector<std::string> list;
  for (const OutputVariable variable : rtde::defaultOutputRecipe())
  {
    list.emplace_back(variable == OutputVariable::ACTUAL_Q ? "NOT_FOUND"
                                                           : rtde::toString(rtde::describe(variable).type));
  }
  std::string types;
  for (const auto& type : list)
  {
    types += (types.empty() ? "" : ",") + type;
  }
  std::atomic<int> setups{ 0 };
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    if (session.setUp(1, types))
    {
      ++setups;
    }
    EXPECT_NE(session.nextRequest(), 'O') << "no second setup once a required variable is missing";
  });
  ClientUnderTest test(controller.port());
  ASSERT_NO_FATAL_FAILURE(test.expectSetupFailure({ "actual_q: NOT_FOUND", "actual_q is required" }));
  EXPECT_EQ(test.client->statistics().variables_left_out, 0u);
}

TEST(RtdeClientSetup, TypesOtherThanTheGuidesFailTheSetup)
{
  std::string types = defaultTypes();
  types.replace(0, std::strlen("DOUBLE"), "UINT64");  // timestamp
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    session.setUp(1, types);
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  test.expectSetupFailure({ "timestamp: UINT64 instead of DOUBLE" });
}

TEST(RtdeClientSetup, ARefusedStartFailsTheSetup)
{
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    session.setUp();
    if (session.nextRequest() == 'S')
    {
      session.send(package('S', { 0 }));
    }
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  test.expectSetupFailure({ "did not start" });
}

TEST(RtdeClientSetup, TextMessagesAndStrayPackagesDuringTheSetupDoNotDisturbIt)
{
  Bytes request;
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    session.send(package('M', textPayload("SafetySetup has not been confirmed yet", "Controller", 2)));
    session.send(package('X', { 1, 2, 3 }));
    ASSERT_TRUE(session.setUp());
    ASSERT_TRUE(session.start());
    for (int i = 0; i < 5; ++i)
    {
      session.send(dataPackage(1, 0.002 * i));
    }
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.states.waitForCount(5));
  ASSERT_TRUE(test.texts.waitForCount(1));
  EXPECT_EQ(test.texts.events()[0], "SafetySetup has not been confirmed yet");
  EXPECT_TRUE(test.log.contains("WARN RTDE client: the controller says (WARNING, Controller): SafetySetup"));
  EXPECT_TRUE(test.log.contains("a package of unknown type 88 (3 bytes) while waiting for REQUEST_PROTOCOL_VERSION"));
  const auto statistics = test.client->statistics();
  EXPECT_EQ(statistics.unexpected_packages, 1u);
  EXPECT_EQ(statistics.text_messages, 1u);
  EXPECT_EQ(statistics.controller_version, "5.23.0.0");
  EXPECT_EQ(statistics.frequency, 500.0);
}

TEST(RtdeClientStream, AFloodOfTextMessagesIsCountedAndPassedOnButLoggedTenInTenSecondsAtMost)
{
  constexpr int MESSAGES = 2000;
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    ASSERT_TRUE(session.setUp());
    ASSERT_TRUE(session.start());
    for (int i = 0; i < MESSAGES; ++i)
    {
      session.send(package('M', textPayload("C204A3: a flood, message " + std::to_string(i), "Controller", 0)));
    }
    session.send(dataPackage(1, 0.0));
    session.nextRequest();
  });
  const auto started = std::chrono::steady_clock::now();
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.texts.waitForCount(MESSAGES, 30s));
  ASSERT_TRUE(test.states.waitForCount(1)) << "the stream goes on";
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_EQ(test.client->statistics().text_messages, static_cast<uint64_t>(MESSAGES));
  const std::size_t lines = test.log.count("the controller says");
  EXPECT_GE(lines, 1u);
  EXPECT_LE(lines, 10 * (static_cast<std::size_t>(seconds / 10.0) + 1)) << "in " << seconds << " s";
}

TEST(RtdeClientStream, MalformedAndUnexpectedPackagesAreCountedAndTheStreamGoesOn)
{
  ScriptedController controller([&](ScriptedController::Session& session, int) {
    ASSERT_TRUE(session.setUp(4));
    ASSERT_TRUE(session.start());
    session.send(dataPackage(4, 0.000));
    session.send(dataPackage(5, 0.002));          // another recipe id
    Bytes short_package = dataPackage(4, 0.004);  // a byte short of the recipe
    short_package.pop_back();
    short_package[0] = static_cast<uint8_t>(short_package.size() >> 8);
    short_package[1] = static_cast<uint8_t>(short_package.size());
    session.send(short_package);
    session.send(package('V', { 1 }));    // a setup answer nobody asked for
    session.send(package('M', { 200 }));  // a text message without its text
    session.send(dataPackage(4, 0.010));  // a gap of four steps
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.states.waitForCount(2));
  EXPECT_EQ(test.states.events(), (std::vector<double>{ 0.0, 0.010 }));
  ASSERT_TRUE(waitUntil([&] { return test.client->statistics().unexpected_packages >= 1; }));
  const auto statistics = test.client->statistics();
  EXPECT_EQ(statistics.malformed_packages, 3u) << "the wrong recipe id, the short package, the empty text";
  EXPECT_EQ(statistics.unexpected_packages, 1u);
  EXPECT_EQ(statistics.data_packages, 2u);
  EXPECT_EQ(statistics.timestamp_gaps, 1u);
  EXPECT_TRUE(statistics.streaming);
  EXPECT_EQ(statistics.streams_lost, 0u);
  EXPECT_TRUE(test.log.contains("RTDE client: ignoring a data package of recipe 5, not 4"));
}

TEST(RtdeClientStream, ABrokenPackageFramingEndsTheStreamAndTheClientConnectsAgain)
{
  ScriptedController controller([&](ScriptedController::Session& session, int connection) {
    ASSERT_TRUE(session.setUp());
    ASSERT_TRUE(session.start());
    session.send(dataPackage(1, 0.0));
    if (connection == 1)
    {
      session.send({ 0x00, 0x01, 'U' });  // a size below the header's own
    }
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.streams.waitForCount(3));
  const auto streams = test.streams.events();
  EXPECT_EQ(streams[0], "started");
  EXPECT_NE(streams[1].find("lost: the stream broke: a package header gives a size of 1 bytes"), std::string::npos)
      << streams[1];
  EXPECT_EQ(streams[2], "started");
  EXPECT_TRUE(test.log.contains("ERROR RTDE client: the robot's state stream ended: the stream broke"));
  EXPECT_EQ(test.client->statistics().streams_lost, 1u);
  EXPECT_EQ(test.client->statistics().malformed_packages, 1u);
}

/// The variable names of an output recipe request, in order.
std::vector<std::string> splitNames(const std::string& names)
{
  std::vector<std::string> split;
  std::size_t from = 0;
  while (from <= names.size())
  {
    const std::size_t comma = std::min(names.find(',', from), names.size());
    split.push_back(names.substr(from, comma - from));
    from = comma + 1;
  }
  return split;
}

bool contains(const std::vector<std::string>& names, const std::string& name)
{
  return std::find(names.begin(), names.end(), name) != names.end();
}

/// The answer of a controller that knows every variable of @p names but @p unknown: their types, comma-separated.
std::string typesFor(const std::vector<std::string>& names, const std::vector<std::string>& unknown)
{
  std::string types;
  for (const std::string& name : names)
  {
    std::string type = "NOT_FOUND";
    for (const OutputVariable variable : rtde::defaultOutputRecipe())
    {
      if (rtde::describe(variable).name == name && !contains(unknown, name))
      {
        type = rtde::toString(rtde::describe(variable).type);
      }
    }
    types += (types.empty() ? "" : ",") + type;
  }
  return types;
}

/// The names a controller lacks on a connection, given the names the client asked for.
using UnknownNames = std::function<std::vector<std::string>(const std::vector<std::string>& names)>;

/// A controller whose version differs on each connection (5.connection.0.0), answering the output recipe the client
/// asks for with NOT_FOUND for what @p unknown_among says it lacks; streams once the client asks for none of that.
ScriptedController::Script controllerOfChangingVersions(UnknownNames unknown_among)
{
  return [unknown_among](ScriptedController::Session& session, int connection) {
    ASSERT_EQ(session.nextRequest(), 'V');
    session.send(package('V', { 1 }));
    ASSERT_EQ(session.nextRequest(), 'v');
    session.send(package('v', { 0, 0, 0, 5, 0, 0, 0, static_cast<uint8_t>(connection), 0, 0, 0, 0, 0, 0, 0, 0 }));
    Bytes request;
    ASSERT_EQ(session.nextRequest(&request), 'O');
    const std::vector<std::string> names = splitNames(std::string(request.begin() + 8, request.end()));
    const std::vector<std::string> unknown = unknown_among(names);
    const std::string types = typesFor(names, unknown);
    Bytes answer{ 1 };
    answer.insert(answer.end(), types.begin(), types.end());
    session.send(package('O', answer));
    if (!unknown.empty())
    {
      session.nextRequest();  // the client connects again
      return;
    }
    ASSERT_TRUE(session.start());
    std::vector<OutputVariable> recipe;
    for (const OutputVariable variable : rtde::defaultOutputRecipe())
    {
      if (contains(names, rtde::describe(variable).name))
      {
        recipe.push_back(variable);
      }
    }
    EXPECT_EQ(recipe.size(), names.size());
    Bytes payload(rtde::dataPackagePayloadBytes(recipe), 0);
    payload[0] = 1;  // the recipe id
    session.send(package('U', payload));
    session.nextRequest();
  };
}

TEST(RtdeClientStream, AControllerReportingAnotherVersionOnEachConnectionIsNotAReconnectStorm)
{
  // The recipe without the variable it lacks used to be kept for one version only: every connection asked for it
  // again, was told NOT_FOUND and connected again at once, tens of thousands of times a second, with no stream ever.
  ScriptedController controller(controllerOfChangingVersions([](const std::vector<std::string>& names) {
    return contains(names, "joint_temperatures") ? std::vector<std::string>{ "joint_temperatures" }
                                                 : std::vector<std::string>{};
  }));
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.states.waitForCount(1)) << test.log.all();
  EXPECT_EQ(controller.connections(), 2) << "one connection to learn what it lacks, one to stream";
  EXPECT_EQ(test.client->statistics().variables_left_out, 1u);
  EXPECT_EQ(test.client->statistics().failed_setups, 0u);
  EXPECT_EQ(test.log.count("does not know joint_temperatures"), 1u) << test.log.all();
}

TEST(RtdeClientStream, ConnectingAgainAtOnceHappensOncePerVariableLeftOutAtMost)
{
  // A controller that lacks, on each connection, the first optional variable asked for: the client leaves one out a
  // connection, and never connects again at once for a variable it left out before.
  const std::vector<OutputVariable> required = rtde::requiredOutputs();
  std::vector<std::string> optional;
  for (const OutputVariable variable : rtde::defaultOutputRecipe())
  {
    if (std::find(required.begin(), required.end(), variable) == required.end())
    {
      optional.push_back(rtde::describe(variable).name);
    }
  }
  ASSERT_FALSE(optional.empty());
  ScriptedController controller(controllerOfChangingVersions([&](const std::vector<std::string>& names) {
    for (const std::string& name : optional)
    {
      if (contains(names, name))
      {
        return std::vector<std::string>{ name };
      }
    }
    return std::vector<std::string>{};
  }));
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.states.waitForCount(1)) << test.log.all();
  EXPECT_EQ(controller.connections(), static_cast<int>(optional.size()) + 1);
  EXPECT_EQ(test.client->statistics().variables_left_out, optional.size());
  EXPECT_EQ(test.client->statistics().failed_setups, 0u);
  std::vector<OutputVariable> active = test.client->activeRecipe();
  std::vector<OutputVariable> expected = required;
  std::sort(active.begin(), active.end());
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(active, expected) << "what is left: the required variables";
}

TEST(RtdeClientStream, AnOptionalVariableTheControllerLacksIsLeftOutOnce)
{
  std::vector<OutputVariable> recipe = rtde::defaultOutputRecipe();
  std::string first_answer;
  std::string second_answer;
  for (const OutputVariable variable : recipe)
  {
    const std::string type = rtde::toString(rtde::describe(variable).type);
    first_answer += (first_answer.empty() ? "" : ",") +
                    (variable == OutputVariable::JOINT_TEMPERATURES ? std::string("NOT_FOUND") : type);
    if (variable != OutputVariable::JOINT_TEMPERATURES)
    {
      second_answer += (second_answer.empty() ? "" : ",") + type;
    }
  }
  Bytes first_request;
  Bytes second_request;
  ScriptedController controller([&](ScriptedController::Session& session, int connection) {
    ASSERT_EQ(session.nextRequest(), 'V');
    session.send(package('V', { 1 }));
    ASSERT_EQ(session.nextRequest(), 'v');
    session.send(package('v', { 0, 0, 0, 5, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0 }));
    Bytes& request = connection == 1 ? first_request : second_request;
    ASSERT_EQ(session.nextRequest(&request), 'O');
    const std::string& types = connection == 1 ? first_answer : second_answer;
    Bytes answer{ static_cast<uint8_t>(connection == 1 ? 0 : 2) };
    answer.insert(answer.end(), types.begin(), types.end());
    session.send(package('O', answer));
    if (connection == 1)
    {
      EXPECT_EQ(session.nextRequest(), 0) << "one output recipe per connection: the client connects again";
      return;
    }
    ASSERT_TRUE(session.start());
    Bytes payload(rtde::dataPackagePayloadBytes(rtde::defaultOutputRecipe()) - 48, 0);
    payload[0] = 2;
    session.send(package('U', payload));
    session.nextRequest();
  });
  ClientUnderTest test(controller.port());
  ASSERT_TRUE(test.states.waitForCount(1));
  const std::string first_names(first_request.begin() + 8, first_request.end());
  EXPECT_NE(first_names.find("joint_temperatures"), std::string::npos) << first_names;
  const std::string names(second_request.begin() + 8, second_request.end());
  EXPECT_EQ(names.find("joint_temperatures"), std::string::npos) << names;
  EXPECT_NE(names.find("actual_q"), std::string::npos) << names;
  EXPECT_EQ(controller.connections(), 2);
  EXPECT_EQ(test.client->activeRecipe().size(), recipe.size() - 1);
  EXPECT_EQ(test.client->statistics().variables_left_out, 1u);
  EXPECT_EQ(test.client->statistics().failed_setups, 0u) << "an older controller is no failure";
  EXPECT_TRUE(test.log.contains(
      "WARN RTDE client: controller 5.3.0.0 does not know joint_temperatures; connecting again without them"));
}
