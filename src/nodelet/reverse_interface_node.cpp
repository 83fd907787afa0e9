// A plain node that runs the ReverseInterfaceNodelet in-process, for cells that do not use a nodelet manager.
// Parameters, topics and services are the nodelet's, in this node's private namespace.

#include "ur_reverse_interface/ros/nodelet_node.h"

int main(int argc, char** argv)
{
  return ur_reverse_interface::runNodeletAsNode(argc, argv, "ur_reverse_interface",
                                                "ur_reverse_interface/ReverseInterfaceNodelet");
}
