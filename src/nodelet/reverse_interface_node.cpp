// A plain node that runs the ReverseInterfaceNodelet in-process, for cells that do not use a nodelet manager.
// Parameters, topics and services are the nodelet's, in this node's private namespace.

#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv)
{
  ros::init(argc, argv, "ur_reverse_interface");
  nodelet::Loader loader;
  const nodelet::M_string remappings(ros::names::getRemappings());
  const nodelet::V_string arguments;
  if (!loader.load(ros::this_node::getName(), "ur_reverse_interface/ReverseInterfaceNodelet", remappings, arguments))
  {
    ROS_FATAL("could not load ur_reverse_interface/ReverseInterfaceNodelet");
    return 1;
  }
  ros::spin();
  return 0;
}
