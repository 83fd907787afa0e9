#!/usr/bin/env bash
# Proves the core layer has no ROS dependency: its shared library needs no ROS library, and none of its
# sources or headers includes a ROS header. Usage: check_core_is_ros_free.sh LIBRARY DIR...
set -u
library=$1
shift
failures=0

ros_libraries='lib(ros|roscpp|rosconsole|roslib|rostime|cpp_common|xmlrpcpp|nodelet|class_loader|pluginlib|tf2|dynamic_reconfigure|diagnostic_updater|message_filters|actionlib)'
needed=$(readelf -d "$library" | awk '/NEEDED/ {print $NF}' | tr -d '[]')
if [ -z "$needed" ]; then
  echo "FAIL: readelf found no NEEDED entries in $library (is it a shared library?)"
  failures=$((failures + 1))
fi
echo "$library needs: $(echo $needed)"
if echo "$needed" | grep -Eq "^${ros_libraries}"; then
  echo "FAIL: the core links a ROS library: $(echo "$needed" | grep -E "^${ros_libraries}" | tr '\n' ' ')"
  failures=$((failures + 1))
fi

ros_headers='#[[:space:]]*include[[:space:]]*[<"](ros|nodelet|pluginlib|tf2|tf2_ros|tf2_eigen|dynamic_reconfigure|diagnostic_updater|std_msgs|sensor_msgs|geometry_msgs|trajectory_msgs|std_srvs|actionlib|rosconsole|class_loader)/'
for dir in "$@"; do
  if [ ! -d "$dir" ]; then
    echo "FAIL: $dir does not exist"
    failures=$((failures + 1))
    continue
  fi
  found=$(grep -rnE "$ros_headers" "$dir" || true)
  if [ -n "$found" ]; then
    echo "FAIL: ROS includes in the core:"
    echo "$found"
    failures=$((failures + 1))
  fi
  echo "$dir: $(find "$dir" -type f | wc -l) files checked"
done

if [ "$failures" -ne 0 ]; then
  exit 1
fi
echo "PASS: the core has no ROS include and no ROS library"
