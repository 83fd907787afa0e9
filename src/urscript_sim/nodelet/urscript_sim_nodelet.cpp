// Nodelet ur_reverse_interface/URScriptSimulatorNodelet: the simulated URScript controller (urscript_sim) as the
// robot of the demo and the rostests. Like the External Control URCap it fetches the program from the driver's
// script sender, checks it and runs it in real time against a simulated UR5e; "pressing play" again after a halt is
// automatic after restart_pause.
//
// Parameters (private): driver (namespace whose bound_ports/script_sender to use) or script_sender_port; pc_address
// (127.0.0.1); step_time_ms (2 e-Series, 8 CB3); restart_pause (s after a program halted before it is fetched and
// started again; negative: never); restart_after_finish (false: a program that reached its end stays ended);
// restart_after_fault (false: after a protective stop or a runtime error the program stays stopped, as an operator
// has to look at it first; play starts it again);
// reverse_socket (reverse_socket: the socket whose 8-integer reads are published as received_frames);
// mode_variable (control_mode: the program's global published as control_mode); joint_names / tf_prefix;
// base_frame; initial_joint_positions; secondary_interface (false: fetch the program from the script sender as the
// URCap does; true: be the robot's secondary interface instead, a TCP server on secondary_interface_port (0: any free
// port, set as bound_ports/secondary_interface) and secondary_interface_address (127.0.0.1) that runs every complete
// program sent to it, replacing the running one, as a robot does with what arrives on port 30002).
// Publishes joint_states, tcp_pose, received_frames, control_mode, program_state (latched), textmsg and connected
// (latched: the program runs), builtin_calls (every settings built-in the program ran: set_payload, force_mode, ...;
// not the tool_contact checks, one per control step). contact_plane ([x y z nx ny nz], base frame, m; empty: none):
// the tool touches the half-space behind this plane (point, then the normal towards the arm's side), for tool contact.
// Services pause, resume (as the pendant: threads stop, sockets stay open) and play; protective_stop (the safety
// system stops the arm and pauses the program), unlock_protective_stop (the operator's unlock; resume then continues
// the program), set_speed_slider (the pendant's slider, 0..1). RTDE: rtde (true: the controller's RTDE interface runs,
// fed from the simulated arm, from the start), rtde_port (30004; 0: any free port, set as bound_ports/rtde),
// rtde_address (127.0.0.1), controller_version ("5.23.0" for a 2 ms step, "3.15.7" for 8 ms: what GET_URCONTROL_VERSION
// answers, and which RTDE outputs exist).

#include <geometry_msgs/PoseStamped.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <pluginlib/class_list_macros.hpp>
#include <thread>

#include "ur_reverse_interface/ControlModeState.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/SetSpeedSlider.h"
#include "ur_reverse_interface/URScriptBuiltinCall.h"
#include "ur_reverse_interface/URScriptProgramState.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/software_version.h"
#include "ur_reverse_interface/core/transport/robot_server.h"
#include "ur_reverse_interface/ros/command_mapping.h"
#include "ur_reverse_interface/urscript_sim/controller.h"
#include "ur_reverse_interface/urscript_sim/rtde_server.h"

namespace ur_reverse_interface
{
class URScriptSimulatorNodelet : public nodelet::Nodelet
{
public:
  ~URScriptSimulatorNodelet() override
  {
    {
      std::lock_guard<std::mutex> lock(supervisor_mutex_);
      stopping_ = true;
    }
    supervisor_wake_.notify_all();
    if (supervisor_.joinable())
    {
      supervisor_.join();
    }
    timer_.stop();
    secondary_server_ = nullptr;  // the server's callbacks and the timer find none from here on
    secondary_interface_.reset();
    if (controller_)
    {
      controller_->stop();
    }
  }

private:
  /// A Trigger service @p name: runs @p act, answers with its result as the success and the program status.
  ros::ServiceServer advertiseStatusTrigger(ros::NodeHandle& nh, const std::string& name, std::function<bool()> act)
  {
    return nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        name, [this, act](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
          response.success = act();
          response.message = controller_->status().toString();
          return true;
        });
  }

  void onInit() override
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    joint_names_ = nh.param<std::vector<std::string>>(
        "joint_names", mapping::defaultJointNames(nh.param<std::string>("tf_prefix", "")));
    base_frame_ = nh.param<std::string>("base_frame", nh.param<std::string>("tf_prefix", "") + "base");
    reverse_socket_ = nh.param<std::string>("reverse_socket", "reverse_socket");
    mode_variable_ = nh.param<std::string>("mode_variable", "control_mode");
    restart_pause_ = nh.param<double>("restart_pause", 1.0);
    restart_after_finish_ = nh.param<bool>("restart_after_finish", false);
    restart_after_fault_ = nh.param<bool>("restart_after_fault", false);
    pc_address_ = nh.param<std::string>("pc_address", "127.0.0.1");

    urscript_sim::ControllerConfig config;
    config.step_time = nh.param<int>("step_time_ms", 2) / 1000.0;
    std::vector<double> initial;
    if (nh.getParam("initial_joint_positions", initial))
    {
      if (initial.size() != 6)
      {
        NODELET_FATAL("initial_joint_positions needs 6 values, not %zu", initial.size());
        throw std::invalid_argument("initial_joint_positions needs 6 values");
      }
      std::copy(initial.begin(), initial.end(), config.initial_joint_positions.begin());
    }
    if (!(config.step_time > 0.0))
    {
      throw std::invalid_argument("step_time_ms must be positive");
    }
    const std::string software_version = nh.param<std::string>("software_version", "");
    if (!software_version.empty())
    {
      urscript_sim::PolyScopeVersion release;
      if (!urscript_sim::PolyScopeVersion::parse(software_version, release) ||
          (!release.isCb3() && !release.isESeries()))
      {
        NODELET_FATAL("software_version '%s' is not a CB3 (3.x) or e-Series (5.x) release", software_version.c_str());
        throw std::invalid_argument("software_version is not a CB3 or e-Series release");
      }
      config.software_version = release;
    }
    config.preemption_rate = nh.param<double>("preemption_rate", 0.0);
    if (!(config.preemption_rate >= 0.0 && config.preemption_rate <= 1.0))
    {
      NODELET_FATAL("preemption_rate %g is not a chance between 0 and 1", config.preemption_rate);
      throw std::invalid_argument("preemption_rate is not between 0 and 1");
    }
    const int preemption_seed = nh.param<int>("preemption_seed", 1);
    if (preemption_seed < 0)
    {
      NODELET_FATAL("preemption_seed %d is negative", preemption_seed);
      throw std::invalid_argument("preemption_seed is negative");
    }
    config.preemption_seed = static_cast<uint32_t>(preemption_seed);

    joint_state_publisher_ = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    tcp_pose_publisher_ = nh.advertise<geometry_msgs::PoseStamped>("tcp_pose", 10);
    frame_publisher_ = nh.advertise<ReverseFrameStamped>("received_frames", 1000);
    mode_publisher_ = nh.advertise<ControlModeState>("control_mode", 1, true);
    state_publisher_ = nh.advertise<URScriptProgramState>("program_state", 10, true);
    message_publisher_ = nh.advertise<std_msgs::String>("textmsg", 100);
    connected_publisher_ = nh.advertise<std_msgs::Bool>("connected", 1, true);
    builtin_call_publisher_ = nh.advertise<URScriptBuiltinCall>("builtin_calls", 100);

    urscript_sim::ControllerCallbacks callbacks;
    callbacks.on_message = [this](const std::string& message) {
      NODELET_INFO_STREAM("robot: " << message);
      std_msgs::String text;
      text.data = message;
      message_publisher_.publish(text);
    };
    callbacks.on_socket_read = [this](const std::string& socket, const std::vector<int32_t>& values, uint64_t) {
      if (socket == reverse_socket_ && values.size() == core::REVERSE_FRAME_FIELDS)
      {
        publishFrame(values);
      }
    };
    callbacks.on_status = [this](const urscript_sim::ProgramStatus& status) { onStatus(status); };
    callbacks.on_builtin_call = [this](const urscript_sim::BuiltinCall& call) { publishBuiltinCall(call); };
    if (nh.param<bool>("rtde", true))
    {
      startRtdeServer(config.step_time);
      callbacks.on_robot_state = [this](const urscript_sim::RobotSnapshot& snapshot) {
        rtde_server_->publish(snapshot);
      };
    }
    controller_ = std::make_unique<urscript_sim::Controller>(config, callbacks);
    // The controller's clock runs from the start, as a robot's does: its RTDE interface streams before any program.
    controller_->runClock();
    std::vector<double> plane;
    if (nh.getParam("contact_plane", plane) && !plane.empty())
    {
      if (plane.size() != 6 || (plane[3] == 0.0 && plane[4] == 0.0 && plane[5] == 0.0))
      {
        NODELET_FATAL("contact_plane needs 6 values [x y z nx ny nz] with a normal that is not zero");
        throw std::invalid_argument("contact_plane needs 6 values with a non-zero normal");
      }
      urscript_sim::ContactPlane contact;
      contact.point = { plane[0], plane[1], plane[2] };
      contact.normal = { plane[3], plane[4], plane[5] };
      controller_->setContactPlane(contact);
      NODELET_INFO("contact plane through [%g %g %g], normal [%g %g %g]", plane[0], plane[1], plane[2], plane[3],
                   plane[4], plane[5]);
    }

    pause_service_ = advertiseStatusTrigger(nh, "pause", [this] {
      controller_->pause();
      return controller_->status().state == urscript_sim::ProgramState::PAUSED;
    });
    resume_service_ = advertiseStatusTrigger(nh, "resume", [this] {
      controller_->resume();
      return controller_->status().state == urscript_sim::ProgramState::RUNNING;
    });
    protective_stop_service_ = advertiseStatusTrigger(nh, "protective_stop", [this] {
      controller_->protectiveStop("requested on the simulator's protective_stop service");
      return controller_->isProtectiveStopped();
    });
    unlock_service_ = nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        "unlock_protective_stop", [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
          response.success = controller_->unlockProtectiveStop();
          response.message =
              response.success ? "unlocked; resume continues a paused program" : "no protective stop holds";
          return true;
        });
    speed_slider_service_ = nh.advertiseService<SetSpeedSlider::Request, SetSpeedSlider::Response>(
        "set_speed_slider", [this](SetSpeedSlider::Request& request, SetSpeedSlider::Response& response) {
          response.success = controller_->setSpeedSlider(request.fraction);
          response.message = response.success
                                 ? "speed slider at " + std::to_string(request.fraction)
                                 : "the speed slider goes from 0 to 1, not " + std::to_string(request.fraction);
          return true;
        });
    rtde_silence_service_ = nh.advertiseService<std_srvs::SetBool::Request, std_srvs::SetBool::Response>(
        "rtde_silence", [this](std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response) {
          response.success = rtde_server_ != nullptr;
          if (rtde_server_)
          {
            rtde_server_->setSilent(request.data);
          }
          response.message = !rtde_server_  ? "no RTDE interface (rtde is false)"
                             : request.data ? "the RTDE interface sends no data packages (a robot that hangs)"
                                            : "the RTDE interface streams again";
          return true;
        });
    rtde_drop_service_ = nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        "rtde_drop_clients", [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
          response.success = rtde_server_ != nullptr;
          if (rtde_server_)
          {
            rtde_server_->dropClients();
          }
          response.message = rtde_server_ ? "closed every RTDE connection" : "no RTDE interface (rtde is false)";
          return true;
        });
    play_service_ = nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        "play", [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
          {
            std::lock_guard<std::mutex> lock(supervisor_mutex_);
            play_requested_ = true;
          }
          supervisor_wake_.notify_all();
          response.success = true;
          response.message = "fetching and starting the program";
          return true;
        });

    publishConnected(false);
    if (nh.param<bool>("secondary_interface", false))
    {
      startSecondaryInterface();
    }
    // Waiting for the driver's ports and fetching the program must not block the manager.
    supervisor_ = std::thread([this] { supervise(); });
    timer_ = nh.createWallTimer(ros::WallDuration(0.02), [this](const ros::WallTimerEvent&) { publishState(); });
  }

  /// Accepts programs as the robot's secondary interface: the bytes of one connection, once it closes, are a program.
  void startSecondaryInterface()
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    core::RobotServerConfig config;
    config.name = "simulated secondary interface";
    config.port = static_cast<uint16_t>(nh.param<int>("secondary_interface_port", 0));
    config.bind_address = nh.param<std::string>("secondary_interface_address", "127.0.0.1");
    config.log_handler = [this](core::LogLevel level, const std::string& message) {
      if (level >= core::LogLevel::WARN)
      {
        NODELET_WARN_STREAM(message);
      }
    };
    core::RobotServer::Callbacks callbacks;
    // As a controller's does: the robot's state at once, then at 10 Hz (publishState()).
    callbacks.on_connect = [this](const core::ConnectionInfo& connection) { sendRobotStateMessage(connection.id); };
    callbacks.on_data = [this](const core::ConnectionInfo&, const uint8_t* data, std::size_t size) {
      std::lock_guard<std::mutex> lock(supervisor_mutex_);
      receiving_program_.append(reinterpret_cast<const char*>(data), size);
    };
    callbacks.on_disconnect = [this](const core::ConnectionInfo&, const std::string&) {
      {
        std::lock_guard<std::mutex> lock(supervisor_mutex_);
        if (receiving_program_.empty())
        {
          return;
        }
        received_program_ = std::move(receiving_program_);
        receiving_program_.clear();
      }
      supervisor_wake_.notify_all();
    };
    secondary_interface_ = std::make_unique<core::RobotServer>(config, callbacks);
    secondary_server_ = secondary_interface_.get();  // a client that connected before this gets its state at 10 Hz
    nh.setParam("bound_ports/secondary_interface", static_cast<int>(secondary_interface_->port()));
    NODELET_INFO("secondary interface on port %u: waiting for programs", secondary_interface_->port());
  }

  /// The controller's RTDE interface on rtde_port, answering as controller_version.
  void startRtdeServer(double step_time)
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    urscript_sim::RtdeServerConfig rtde_config;
    rtde_config.step_time = step_time;
    const int port = nh.param<int>("rtde_port", 30004);
    if (port < 0 || port > 65535)
    {
      NODELET_FATAL("rtde_port %d is not a port", port);
      throw std::invalid_argument("rtde_port is not a port");
    }
    rtde_config.port = static_cast<uint16_t>(port);
    rtde_config.bind_address = nh.param<std::string>("rtde_address", "127.0.0.1");
    const std::string version_text =
        nh.param<std::string>("controller_version", step_time > 0.004 ? "3.15.7" : "5.23.0");
    core::SoftwareVersion version;
    const core::Status parsed = core::SoftwareVersion::parse(version_text, version);
    if (!parsed.ok())
    {
      NODELET_FATAL_STREAM("controller_version: " << parsed.reason());
      throw std::invalid_argument("controller_version is no version");
    }
    rtde_config.version_major = static_cast<uint32_t>(version.parts[0]);
    rtde_config.version_minor = static_cast<uint32_t>(version.parts[1]);
    rtde_config.version_bugfix = static_cast<uint32_t>(version.parts[2]);
    rtde_config.version_build = static_cast<uint32_t>(version.parts[3]);
    rtde_server_ = std::make_unique<urscript_sim::RtdeServer>(rtde_config);
    nh.setParam("bound_ports/rtde", static_cast<int>(rtde_server_->port()));
    NODELET_INFO("RTDE interface on %s:%u as controller %s", rtde_config.bind_address.c_str(), rtde_server_->port(),
                 version.toString().c_str());
  }

  /// Runs a program that arrived on the secondary interface, replacing the running one.
  void startReceivedProgram(const std::string& program)
  {
    controller_->stopProgram();
    controller_->unlockProtectiveStop();
    std::vector<urscript_sim::Diagnostic> diagnostics;
    if (!controller_->load(program, "secondary interface program", diagnostics))
    {
      for (const auto& diagnostic : diagnostics)
      {
        NODELET_ERROR_STREAM(
            "the controller refuses the program sent to its secondary interface: " << diagnostic.toString());
      }
      return;
    }
    if (controller_->start())
    {
      NODELET_INFO_STREAM("started the program sent to the secondary interface (" << program.size() << " bytes)");
    }
  }

  bool scriptSenderPort(int& port)
  {
    ros::NodeHandle& nh = getPrivateNodeHandle();
    if (nh.getParam("script_sender_port", port) && port > 0)
    {
      return true;
    }
    const std::string driver = nh.param<std::string>("driver", "");
    return !driver.empty() && ros::param::get(driver + "/bound_ports/script_sender", port) && port > 0;
  }

  /// Fetches, checks and starts the program; false (logged) when any step fails.
  bool fetchAndStart()
  {
    int port = 0;
    if (!scriptSenderPort(port))
    {
      NODELET_INFO_THROTTLE(5.0, "waiting for the driver's script sender port (parameter driver or "
                                 "script_sender_port)");
      return false;
    }
    std::string program;
    std::string error;
    if (!urscript_sim::requestProgram(pc_address_, static_cast<uint16_t>(port), std::chrono::seconds(2),
                                      std::chrono::milliseconds(200), program, error))
    {
      NODELET_WARN_STREAM_THROTTLE(5.0, "cannot fetch the robot program: " << error);
      return false;
    }
    std::vector<urscript_sim::Diagnostic> diagnostics;
    if (!controller_->load(program, "served program", diagnostics))
    {
      for (const auto& diagnostic : diagnostics)
      {
        NODELET_ERROR_STREAM("the controller refuses the served program: " << diagnostic.toString());
      }
      return false;
    }
    if (controller_->unlockProtectiveStop())
    {
      NODELET_WARN("unlocked the protective stop to start the program again (as an operator on the pendant)");
    }
    if (!controller_->start())
    {
      NODELET_ERROR("the controller could not start the program");
      return false;
    }
    NODELET_INFO_STREAM("fetched the robot program from " << pc_address_ << ":" << port << " (" << program.size()
                                                          << " bytes) and started it");
    return true;
  }

  /// Starts the program, and starts it again after it ended (restart_pause), like an operator pressing play.
  void supervise()
  {
    std::unique_lock<std::mutex> lock(supervisor_mutex_);
    bool start_due = true;
    auto due_at = std::chrono::steady_clock::now();
    while (!stopping_)
    {
      if (secondary_interface_)
      {
        // No fetching and no pressing play: programs come in on the secondary interface.
        if (!received_program_.empty())
        {
          std::string program = std::move(received_program_);
          received_program_.clear();
          lock.unlock();
          startReceivedProgram(program);
          lock.lock();
        }
        supervisor_wake_.wait_for(lock, std::chrono::milliseconds(20));
        continue;
      }
      const urscript_sim::ProgramStatus status = controller_->status();
      const bool running =
          status.state == urscript_sim::ProgramState::RUNNING || status.state == urscript_sim::ProgramState::PAUSED;
      if (play_requested_)
      {
        play_requested_ = false;
        start_due = true;
        due_at = std::chrono::steady_clock::now();
      }
      if (!running && start_due && std::chrono::steady_clock::now() >= due_at)
      {
        lock.unlock();
        const bool started = fetchAndStart();
        lock.lock();
        if (started)
        {
          start_due = false;
        }
        else
        {
          due_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
        }
      }
      const bool fault = ended_state_ == urscript_sim::ProgramState::PROTECTIVE_STOP ||
                         ended_state_ == urscript_sim::ProgramState::RUNTIME_ERROR;
      const bool restart = ended_state_ == urscript_sim::ProgramState::HALTED ||
                           (ended_state_ == urscript_sim::ProgramState::FINISHED && restart_after_finish_) ||
                           (fault && restart_after_fault_);
      if (!start_due && ended_ && restart_pause_ >= 0.0 && restart)
      {
        start_due = true;
        due_at = std::chrono::steady_clock::now() +
                 std::chrono::milliseconds(static_cast<int64_t>(std::lround(restart_pause_ * 1000.0)));
        NODELET_INFO("starting the program again in %.1f s (as an operator pressing play)", restart_pause_);
      }
      ended_ = false;
      supervisor_wake_.wait_for(lock, std::chrono::milliseconds(20));
    }
  }

  void onStatus(const urscript_sim::ProgramStatus& status)
  {
    URScriptProgramState message;
    message.header.stamp = ros::Time::now();
    message.state = urscript_sim::toString(status.state);
    message.reason = status.reason;
    message.line = status.line;
    message.step = status.step;
    message.step_time = controller_->stepTime();
    state_publisher_.publish(message);
    if (urscript_sim::hasEnded(status.state))
    {
      if (status.state == urscript_sim::ProgramState::PROTECTIVE_STOP ||
          status.state == urscript_sim::ProgramState::RUNTIME_ERROR)
      {
        NODELET_ERROR_STREAM("robot program: " << status.toString());
      }
      else
      {
        NODELET_INFO_STREAM("robot program: " << status.toString());
      }
      std::lock_guard<std::mutex> lock(supervisor_mutex_);
      ended_ = true;
      ended_state_ = status.state;
    }
    publishConnected(status.state == urscript_sim::ProgramState::RUNNING ||
                     status.state == urscript_sim::ProgramState::PAUSED);
  }

  void publishConnected(bool connected)
  {
    std_msgs::Bool message;
    message.data = connected;
    connected_publisher_.publish(message);
  }

  void publishBuiltinCall(const urscript_sim::BuiltinCall& call)
  {
    if (call.name == "tool_contact" || builtin_call_publisher_.getNumSubscribers() == 0)
    {
      return;
    }
    URScriptBuiltinCall message;
    message.header.stamp = ros::Time::now();
    message.name = call.name;
    message.step = call.step;
    for (const urscript_sim::Value& argument : call.arguments)
    {
      message.arguments.push_back(argument.toDisplayString());
      const std::vector<double> numbers = urscript_sim::numbersIn(argument);
      message.numbers.insert(message.numbers.end(), numbers.begin(), numbers.end());
    }
    builtin_call_publisher_.publish(message);
  }

  void publishFrame(const std::vector<int32_t>& values)
  {
    if (frame_publisher_.getNumSubscribers() == 0)
    {
      return;
    }
    ReverseFrameStamped message;
    message.header.stamp = ros::Time::now();
    message.mode = values[core::FRAME_CONTROL_MODE_INDEX];
    core::ControlMode mode = core::ControlMode::UNINITIALIZED;
    message.mode_name = core::controlModeFromWire(message.mode, mode) ? core::toString(mode) : "INVALID";
    message.read_timeout_ms = values[core::FRAME_READ_TIMEOUT_INDEX];
    for (std::size_t i = 0; i < 6; ++i)
    {
      message.fields[i] = values[core::FRAME_FIRST_VALUE_INDEX + i];
      message.values[i] = core::scaleFromWire(message.fields[i]);
    }
    frame_publisher_.publish(message);
  }

  /// A robot state message to the secondary interface's client (@p connection_id; 0: whichever is connected).
  void sendRobotStateMessage(uint64_t connection_id = 0)
  {
    urscript_sim::RobotSnapshot snapshot;
    snapshot.step = controller_->stepCount();
    snapshot.time = static_cast<double>(snapshot.step) * controller_->stepTime();
    snapshot.arm = controller_->armState();
    snapshot.program = controller_->status().state;
    snapshot.protective_stop = controller_->isProtectiveStopped();
    const std::vector<uint8_t> message = urscript_sim::robotStateMessage(snapshot);
    core::RobotServer* const server = secondary_server_.load();
    if (server)
    {
      (void)server->send(message.data(), message.size(), nullptr, connection_id);
    }
  }

  void publishState()
  {
    if (secondary_server_.load() && ++state_ticks_ % 5 == 0)
    {
      sendRobotStateMessage();  // 10 Hz on the 50 Hz timer
    }
    const urscript_sim::ArmState arm = controller_->armState();
    const ros::Time now = ros::Time::now();
    sensor_msgs::JointState joints;
    joints.header.stamp = now;
    joints.name = joint_names_;
    joints.position.assign(arm.positions.begin(), arm.positions.end());
    joints.velocity.assign(arm.velocities.begin(), arm.velocities.end());
    joint_state_publisher_.publish(joints);

    geometry_msgs::PoseStamped pose;
    pose.header.stamp = now;
    pose.header.frame_id = base_frame_;
    pose.pose.position.x = arm.tcp_pose[0];
    pose.pose.position.y = arm.tcp_pose[1];
    pose.pose.position.z = arm.tcp_pose[2];
    const double angle = std::sqrt(arm.tcp_pose[3] * arm.tcp_pose[3] + arm.tcp_pose[4] * arm.tcp_pose[4] +
                                   arm.tcp_pose[5] * arm.tcp_pose[5]);
    const double scale = angle > 1e-12 ? std::sin(angle / 2.0) / angle : 0.5;
    pose.pose.orientation.x = arm.tcp_pose[3] * scale;
    pose.pose.orientation.y = arm.tcp_pose[4] * scale;
    pose.pose.orientation.z = arm.tcp_pose[5] * scale;
    pose.pose.orientation.w = std::cos(angle / 2.0);
    tcp_pose_publisher_.publish(pose);

    const urscript_sim::Value mode = controller_->global(mode_variable_);
    const int32_t mode_value = mode.type() == urscript_sim::Value::Type::INT
                                   ? static_cast<int32_t>(mode.toInt())
                                   : static_cast<int32_t>(core::ControlMode::UNINITIALIZED);
    if (!mode_published_ || mode_value != last_mode_)
    {
      ControlModeState message;
      message.header.stamp = now;
      message.mode = mode_value;
      core::ControlMode parsed = core::ControlMode::UNINITIALIZED;
      message.name = core::controlModeFromWire(mode_value, parsed) ? core::toString(parsed) : "INVALID";
      mode_publisher_.publish(message);
      mode_published_ = true;
      last_mode_ = mode_value;
    }
  }

  std::vector<std::string> joint_names_;
  std::string base_frame_;
  std::string reverse_socket_;
  std::string mode_variable_;
  std::string pc_address_;
  double restart_pause_ = 1.0;
  bool restart_after_finish_ = false;
  bool restart_after_fault_ = false;

  // Declared before the controller, whose step callback feeds it: it goes after the controller.
  std::unique_ptr<urscript_sim::RtdeServer> rtde_server_;
  std::unique_ptr<urscript_sim::Controller> controller_;
  ros::Publisher joint_state_publisher_;
  ros::Publisher tcp_pose_publisher_;
  ros::Publisher frame_publisher_;
  ros::Publisher mode_publisher_;
  ros::Publisher state_publisher_;
  ros::Publisher message_publisher_;
  ros::Publisher connected_publisher_;
  ros::Publisher builtin_call_publisher_;
  ros::ServiceServer pause_service_;
  ros::ServiceServer resume_service_;
  ros::ServiceServer play_service_;
  ros::ServiceServer protective_stop_service_;
  ros::ServiceServer unlock_service_;
  ros::ServiceServer speed_slider_service_;
  ros::ServiceServer rtde_silence_service_;
  ros::ServiceServer rtde_drop_service_;
  ros::WallTimer timer_;
  bool mode_published_ = false;
  int32_t last_mode_ = 0;

  std::thread supervisor_;
  std::mutex supervisor_mutex_;
  std::condition_variable supervisor_wake_;
  bool stopping_ = false;
  bool play_requested_ = false;
  bool ended_ = false;
  urscript_sim::ProgramState ended_state_ = urscript_sim::ProgramState::NOT_STARTED;

  std::unique_ptr<core::RobotServer> secondary_interface_;
  /// The same server for its own callbacks and the timer: set once it is made, cleared before it goes.
  std::atomic<core::RobotServer*> secondary_server_{ nullptr };
  uint64_t state_ticks_ = 0;  // the timer's thread only
  std::string receiving_program_;
  /// A whole program from the secondary interface, waiting to be started; empty when none is.
  std::string received_program_;
};

}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::URScriptSimulatorNodelet, nodelet::Nodelet)
