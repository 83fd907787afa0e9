// The simulated URScript controller as a plain node (its own process), e.g. to pause the driver's process without
// pausing the robot.

#include "ur_reverse_interface/ros/nodelet_node.h"

int main(int argc, char** argv)
{
  return ur_reverse_interface::runNodeletAsNode(argc, argv, "robot", "ur_reverse_interface/URScriptSimulatorNodelet");
}
