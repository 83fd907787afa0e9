#!/usr/bin/env bash
# Builds the package as one among others in a fresh catkin workspace (catkin_make, then catkin_make install), then
# loads the driver nodelet from the install space and waits until its servers and its trajectory action are up.
# Exits non-zero on any failure.
# Expects the dependencies to be installed (scripts/install_deps.sh). About a full build's time.
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

workspace=$(mktemp -d /tmp/ur_reverse_interface_ws-XXXX)
roscore_pid=""
driver_pid=""
cleanup() {
  for pid in $driver_pid $roscore_pid; do
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  rm -rf "$workspace"
}
trap cleanup EXIT

# The package (a copy: a workspace build must not depend on the clone's build/ folder) and a neighbour, as the other
# drivers of a cell would be.
mkdir -p "$workspace/src/cell_neighbour"
tar -C "$repo_root" --exclude=./build --exclude='./build-*' --exclude=./.git -cf - . |
  (mkdir "$workspace/src/ur_reverse_interface" && tar -C "$workspace/src/ur_reverse_interface" -xf -)
# Where control_msgs is not installed (Debian), the test-only stand-in joins the workspace, as control_msgs would in
# a cell's: catkin builds it first and the driver finds it, so the trajectory action is built and installed too.
if [ ! -f /opt/ros/noetic/share/control_msgs/cmake/control_msgsConfig.cmake ] &&
  [ ! -f /usr/share/control_msgs/cmake/control_msgsConfig.cmake ]; then
  cp -r "$repo_root/test/control_msgs" "$workspace/src/control_msgs"
fi
cat >"$workspace/src/cell_neighbour/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="2">
  <name>cell_neighbour</name>
  <version>0.0.1</version>
  <description>Another package of the cell's workspace.</description>
  <maintainer email="cell@example.invalid">cell</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
</package>
EOF
cat >"$workspace/src/cell_neighbour/CMakeLists.txt" <<'EOF'
cmake_minimum_required(VERSION 3.16)
project(cell_neighbour)
find_package(catkin REQUIRED COMPONENTS roscpp)
catkin_package()
EOF

cd "$workspace"
echo "== catkin_make in $workspace =="
catkin_make -DCMAKE_BUILD_TYPE=Release -DCATKIN_ENABLE_TESTING=OFF -j"$(nproc)" >"$workspace/build.log" 2>&1 ||
  { tail -40 "$workspace/build.log"; echo "check_catkin_workspace: catkin_make failed" >&2; exit 1; }
echo "== catkin_make install =="
catkin_make install -DCMAKE_BUILD_TYPE=Release -DCATKIN_ENABLE_TESTING=OFF -j"$(nproc)" >"$workspace/install.log" 2>&1 ||
  { tail -40 "$workspace/install.log"; echo "check_catkin_workspace: catkin_make install failed" >&2; exit 1; }

# Only the install space from here on.
set +u
# shellcheck disable=SC1091
source "$workspace/install/setup.bash"
set -u
found=$(rospack find ur_reverse_interface)
if [ "$found" != "$workspace/install/share/ur_reverse_interface" ]; then
  echo "check_catkin_workspace: the package resolves to $found, not the install space" >&2
  exit 1
fi

port=$((20000 + RANDOM % 20000))
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_IP=127.0.0.1
roscore -p "$port" >"$workspace/roscore.log" 2>&1 &
roscore_pid=$!
for _ in $(seq 100); do
  rosparam list >/dev/null 2>&1 && break
  sleep 0.2
done
rosrun nodelet nodelet standalone ur_reverse_interface/ReverseInterfaceNodelet __name:=driver _reverse_port:=0 \
  _trajectory_port:=0 _script_sender_port:=0 _script_command_port:=0 _bind_address:=127.0.0.1 _realtime_priority:=0 \
  >"$workspace/driver.log" 2>&1 &
driver_pid=$!
for _ in $(seq 100); do
  if port_served=$(rosparam get /driver/bound_ports/script_sender 2>/dev/null) && [ "$port_served" -gt 0 ]; then
    if ! rostopic list 2>/dev/null | grep -qx /driver/follow_joint_trajectory/goal; then
      sleep 0.2
      continue
    fi
    echo "check_catkin_workspace: OK, the nodelet from the install space serves the robot program on port" \
      "$port_served and offers follow_joint_trajectory"
    exit 0
  fi
  sleep 0.2
done
cat "$workspace/driver.log"
echo "check_catkin_workspace: the nodelet did not start from the install space" >&2
exit 1
