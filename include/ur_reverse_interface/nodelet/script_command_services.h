/**
 * @file script_command_services.h
 * @brief The ROS side of the script command socket: one service per one-shot command and the tool contact action, all
 *        mapped onto core::Driver.
 */
#pragma once

#include <actionlib/server/action_server.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <Eigen/Geometry>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/EnableFtRtdeInput.h"
#include "ur_reverse_interface/SetFrictionScales.h"
#include "ur_reverse_interface/SetGravity.h"
#include "ur_reverse_interface/SetPayload.h"
#include "ur_reverse_interface/SetTcpOffset.h"
#include "ur_reverse_interface/SetToolVoltage.h"
#include "ur_reverse_interface/StartForceMode.h"
#include "ur_reverse_interface/ToolContactAction.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
/**
 * @brief Services zero_ftsensor, set_payload, set_tool_voltage, set_gravity, set_tcp_offset, start_force_mode,
 *        end_force_mode, set_friction_compensation, set_friction_scales, enable_ft_rtde_input and end_tool_contact,
 *        and the action tool_contact (ToolContact.action), in the given namespace.
 *
 * Every call answers success or the reason; a refused one (bad input, a robot too old, no robot) is counted through
 * the rejection callback, which the nodelet's diagnostics show, and sends nothing. One tool contact goal at a time: a
 * second one is rejected while the first runs. A cancel ends only a watch: once the robot reported a contact, the hold
 * lasts until end_tool_contact. Every accepted goal ends with the result the driver delivers for its detection (the
 * driver delivers one per detection, in order). Callbacks come on the nodelet's (single-threaded) queue;
 * onToolContactResult() on a driver thread. Nothing here calls the driver while holding its own lock, so a driver
 * callback never waits for it.
 */
class ScriptCommandServices
{
public:
  /// Looks up the transform taking poses in @p frame into the robot's base frame; false with @p error if none.
  using TransformLookup =
      std::function<bool(const std::string& frame, Eigen::Isometry3d& base_from_frame, std::string& error)>;
  /// Counts (and logs) a refused call: the reason, what was refused, and why.
  using RejectionCounter =
      std::function<void(mapping::Rejection rejection, const std::string& input, const std::string& message)>;

  ScriptCommandServices(TransformLookup lookup, RejectionCounter reject);
  ~ScriptCommandServices();

  ScriptCommandServices(const ScriptCommandServices&) = delete;
  ScriptCommandServices& operator=(const ScriptCommandServices&) = delete;

  /**
   * @brief Advertises everything in @p nh's namespace. @p driver null: every call answers @p no_driver_reason.
   *        @p driver must outlive shutdown().
   */
  void start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason);
  /// Withdraws the services and the action; an active goal is aborted. Results that come later are ignored.
  void shutdown();

  /// The driver's on_tool_contact_result: ends the active goal (SUCCEEDED, CANCELED or ABORTED with the reason).
  void onToolContactResult(core::ToolContactResult result, const std::string& reason);

private:
  using ActionServer = actionlib::ActionServer<ToolContactAction>;
  using GoalHandle = ActionServer::GoalHandle;
  struct PendingResult
  {
    core::ToolContactResult result;
    std::string reason;
  };

  bool onZeroFtSensor(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onSetPayload(SetPayload::Request& request, SetPayload::Response& response);
  bool onSetToolVoltage(SetToolVoltage::Request& request, SetToolVoltage::Response& response);
  bool onSetGravity(SetGravity::Request& request, SetGravity::Response& response);
  bool onSetTcpOffset(SetTcpOffset::Request& request, SetTcpOffset::Response& response);
  bool onStartForceMode(StartForceMode::Request& request, StartForceMode::Response& response);
  bool onEndForceMode(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onSetFrictionCompensation(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response);
  bool onSetFrictionScales(SetFrictionScales::Request& request, SetFrictionScales::Response& response);
  bool onEnableFtRtdeInput(EnableFtRtdeInput::Request& request, EnableFtRtdeInput::Response& response);
  bool onEndToolContact(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  void onGoal(GoalHandle goal);
  void onCancel(GoalHandle goal);

  /// Runs @p call against the driver (or refuses without one) and answers; a failure is counted under @p input.
  template <typename Response, typename Call>
  bool run(const char* input, Response& response, const char* done, Call&& call);
  /// How a refusal by the driver is counted: COMMAND_REFUSED with a robot on the script command socket, else NO_ROBOT.
  mapping::Rejection refusalKind() const;
  /// Answers a refusal found before the driver was asked.
  template <typename Response>
  bool refuse(const char* input, Response& response, const mapping::MappingResult& why);
  /// Ends @p goal for a result; goal_mutex_ held.
  void finishGoal(GoalHandle& goal, core::ToolContactResult result, const std::string& reason);

  const TransformLookup lookup_;
  const RejectionCounter reject_;
  core::Driver* driver_ = nullptr;
  std::string no_driver_reason_;
  std::vector<ros::ServiceServer> services_;
  std::unique_ptr<ActionServer> action_server_;

  /// Guards what follows; never held while the driver is called.
  std::mutex goal_mutex_;
  std::optional<GoalHandle> active_goal_;
  /// A goal is being started: a result that comes before it is stored waits in pending_result_.
  bool starting_goal_ = false;
  std::optional<PendingResult> pending_result_;
  bool running_ = false;
};

}  // namespace ur_reverse_interface
