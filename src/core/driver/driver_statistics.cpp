#include "ur_reverse_interface/core/driver/driver_statistics.h"

#include "ur_reverse_interface/core/driver/headless_program_sender.h"
#include "ur_reverse_interface/core/driver/robot_state_link.h"
#include "ur_reverse_interface/core/driver/server_supervisor.h"
#include "ur_reverse_interface/core/driver/trajectory_runner.h"

namespace ur_reverse_interface
{
namespace core
{
void addTo(DriverStatistics& statistics, const ServerSupervisorCounters& servers)
{
  statistics.server_starts = servers.server_starts;
  statistics.failed_server_starts = servers.failed_server_starts;
}

void addTo(DriverStatistics& statistics, const TrajectoryCounters& trajectories)
{
  statistics.trajectories_started = trajectories.started;
  statistics.refused_trajectories = trajectories.refused;
  statistics.trajectories_lost = trajectories.lost;
  statistics.unexpected_trajectory_results = trajectories.unexpected_results;
  statistics.trajectories_cancel_unconfirmed = trajectories.cancel_unconfirmed;
  statistics.trajectories_ended_by_safety_stop = trajectories.ended_by_safety_stop;
}

void addTo(DriverStatistics& statistics, const ProgramSendCounters& program_sends)
{
  statistics.programs_sent_to_robot = program_sends.sent;
  statistics.failed_program_sends = program_sends.failed;
}

void addTo(DriverStatistics& statistics, ToolContactState state, const ToolContactCounters& tool_contact)
{
  statistics.tool_contact = state;
  statistics.refused_tool_contact_requests = tool_contact.refused_requests;
  statistics.tool_contacts = tool_contact.contacts;
  statistics.tool_contacts_lost = tool_contact.lost;
  statistics.unexpected_tool_contact_results = tool_contact.unexpected_results;
  statistics.tool_contact_ends_unconfirmed = tool_contact.ends_unconfirmed;
}

void addTo(DriverStatistics& statistics, const RobotStateLinkStatistics& robot_state)
{
  statistics.safety_stopped = robot_state.safety_stopped;
  statistics.robot_paced = robot_state.paced;
  statistics.robot_state_enabled = robot_state.enabled;
  statistics.robot_state = robot_state.client;
  statistics.latest_robot_state = robot_state.latest;
  statistics.robot_states_non_finite = robot_state.non_finite;
  statistics.robot_states_out_of_order = robot_state.out_of_order;
  statistics.safety_stops = robot_state.safety_stops;
}

}  // namespace core
}  // namespace ur_reverse_interface
