/**
 * @file driver_statistics.h
 * @brief A snapshot of one driver's state and counters (Driver::statistics()).
 */
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "ur_reverse_interface/core/counter.h"
#include "ur_reverse_interface/core/driver/tool_contact.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"
#include "ur_reverse_interface/core/streaming/realtime_thread.h"
#include "ur_reverse_interface/core/streaming/streaming_loop.h"
#include "ur_reverse_interface/core/transport/reverse_interface.h"
#include "ur_reverse_interface/core/transport/rtde_client.h"
#include "ur_reverse_interface/core/transport/script_command_interface.h"
#include "ur_reverse_interface/core/transport/script_sender.h"
#include "ur_reverse_interface/core/transport/trajectory_point_interface.h"

namespace ur_reverse_interface
{
namespace core
{
/// A snapshot of the driver's state and counters (Driver::statistics()).
struct DriverStatistics
{
  bool servers_running = false;
  /// Why the servers do not run (empty while they do).
  std::string start_error;
  uint16_t reverse_port = 0;
  uint16_t trajectory_port = 0;
  uint16_t script_sender_port = 0;
  uint16_t script_command_port = 0;
  std::string robot_ip;
  /// The robot program on the reverse socket, and on both sockets (what a trajectory needs).
  bool robot_connected = false;
  bool trajectory_connected = false;
  /// The robot program on the script command socket.
  bool script_command_connected = false;
  ToolContactState tool_contact = ToolContactState::OFF;
  std::string robot_address;
  ControlMode active_mode = ControlMode::UNINITIALIZED;
  RealtimeStatus streaming_thread;
  /// Counters of the running servers and loop (they start from zero with new servers).
  ReverseInterfaceStatistics reverse;
  TrajectoryPointInterfaceStatistics trajectory;
  ScriptSenderStatistics script_sender;
  ScriptCommandInterfaceStatistics script_commands;
  StreamingStatistics streaming;
  /// Counters over the driver's life.
  Counter server_starts;
  Counter failed_server_starts;
  Counter refused_settings;
  Counter trajectories_started;
  Counter refused_trajectories;
  Counter trajectories_lost;
  Counter unexpected_trajectory_results;
  Counter programs_sent_to_robot;
  Counter failed_program_sends;
  /// Tool contact: starts and ends refused (state, or the interface refused), contacts the robot reported, detections
  /// the driver ended because the robot could not report, and results that came while no detection was on. Motion
  /// refused while the tool is in contact: streaming.refused_while_held.
  Counter refused_tool_contact_requests;
  Counter tool_contacts;
  Counter tool_contacts_lost;
  Counter unexpected_tool_contact_results;
  /// Answers the robot did not give within confirmation_timeout: trajectories ended (FAILURE) because their CANCEL was
  /// not answered, and ends of tool contact (CANCELED) not answered. Also counted in trajectories_lost and
  /// tool_contacts_lost.
  Counter trajectories_cancel_unconfirmed;
  Counter tool_contact_ends_unconfirmed;
  /// The robot's state over RTDE: whether it is read, the client's counters, and the newest state while it streams.
  bool robot_state_enabled = false;
  RtdeClientStatistics robot_state;
  std::optional<rtde::RobotState> latest_robot_state;
  /// The robot's safety system stopped it (an RTDE safety mode other than NORMAL or REDUCED): motion is refused.
  bool safety_stopped = false;
  /// The streaming loop's cycles follow the robot's steps now (a step aligned them within the last five steps).
  bool robot_paced = false;
  /// Times the robot entered a safety stop, and the trajectories that ended with FAILURE because of one.
  Counter safety_stops;
  Counter trajectories_ended_by_safety_stop;
  /// Robot states not acted on (not published, followed or paced by): a NaN or infinite value, a timestamp not after
  /// the last usable one.
  Counter robot_states_non_finite;
  Counter robot_states_out_of_order;
};

struct ServerSupervisorCounters;
struct TrajectoryCounters;
struct ProgramSendCounters;
struct RobotStateLinkStatistics;

/// @name What each part of the driver adds to its snapshot (the running servers: ServerGeneration::reportTo()).
/// @{
void addTo(DriverStatistics& statistics, const ServerSupervisorCounters& servers);
void addTo(DriverStatistics& statistics, const TrajectoryCounters& trajectories);
void addTo(DriverStatistics& statistics, const ProgramSendCounters& program_sends);
void addTo(DriverStatistics& statistics, ToolContactState state, const ToolContactCounters& tool_contact);
void addTo(DriverStatistics& statistics, const RobotStateLinkStatistics& robot_state);
/// @}

}  // namespace core
}  // namespace ur_reverse_interface
