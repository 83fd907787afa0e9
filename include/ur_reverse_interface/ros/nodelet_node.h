// The main() of a plain node that runs one of this package's nodelets in-process (the driver's and the simulator's).
#pragma once

#include <nodelet/loader.h>
#include <ros/ros.h>

#include <string>

namespace ur_reverse_interface
{
/// Starts ROS as the node @p node_name, loads the nodelet @p type under the node's name (so that its parameters,
/// topics and services are in the node's private namespace) and spins. @return main()'s exit code: 1 when the nodelet
/// cannot be loaded.
inline int runNodeletAsNode(int argc, char** argv, const std::string& node_name, const std::string& type)
{
  ros::init(argc, argv, node_name);
  nodelet::Loader loader;
  const nodelet::M_string remappings(ros::names::getRemappings());
  const nodelet::V_string arguments;
  if (!loader.load(ros::this_node::getName(), type, remappings, arguments))
  {
    ROS_FATAL("could not load %s", type.c_str());
    return 1;
  }
  ros::spin();
  return 0;
}

}  // namespace ur_reverse_interface
