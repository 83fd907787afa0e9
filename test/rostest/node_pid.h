// The pid of a ROS node, for the rostests and the soak benchmark that watch the driver's process.
#pragma once

#include <dirent.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpc.h>

#include <cstdint>
#include <fstream>
#include <map>
#include <string>

namespace ur_reverse_interface
{
namespace rostest_helpers
{
/// The pid of the ROS node @p node ("/driver_manager"), asked from the node itself (its getPid XML-RPC call) after
/// looking it up at this test's master; -1 when it cannot be found. Unlike a search of the process table it cannot
/// find another launch's node of the same name.
inline int nodePid(const std::string& node)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  request[1] = node;
  if (!ros::master::execute("lookupNode", request, response, payload, false))
  {
    return -1;
  }
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port))
  {
    return -1;
  }
  XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
  XmlRpc::XmlRpcValue pid_request, pid_response;
  pid_request[0] = ros::this_node::getName();
  if (!client.execute("getPid", pid_request, pid_response) || pid_response.size() < 3)
  {
    return -1;
  }
  return static_cast<int>(pid_response[2]);
}

/// The threads of process @p pid, by thread id, with their names (/proc/<pid>/task/<tid>/comm); empty when the process
/// cannot be read.
inline std::map<int, std::string> threadsOf(int pid)
{
  std::map<int, std::string> threads;
  const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
  DIR* directory = ::opendir(tasks.c_str());
  if (directory == nullptr)
  {
    return threads;
  }
  while (const dirent* entry = ::readdir(directory))
  {
    const std::string tid = entry->d_name;
    if (tid.empty() || tid.find_first_not_of("0123456789") != std::string::npos)
    {
      continue;
    }
    std::ifstream comm(tasks + "/" + tid + "/comm");
    std::string name;
    std::getline(comm, name);
    threads[std::stoi(tid)] = name;
  }
  ::closedir(directory);
  return threads;
}

}  // namespace rostest_helpers
}  // namespace ur_reverse_interface
