#!/usr/bin/env bash
# Installs what is missing, then configures and builds the package in build/: with --tests its test binaries too,
# with --benchmarks the benchmarks (CMake option UR_BUILD_BENCHMARKS). Sourced by run_demo.sh, run_tests.sh and the
# benchmark scripts; leaves the devel space sourced for the caller.
# With --tests on a machine without control_msgs (Debian packages none), the test-only stand-in in test/control_msgs
# is built first into build/control_msgs, so that the trajectory action is built and tested too.
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Debian's ROS tools need the system python (catkin_pkg); a python3 earlier on PATH lacks it.
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

bash "$repo_root/scripts/install_deps.sh"

build_dir="$repo_root/build"
targets=(all)
options=(-DCMAKE_BUILD_TYPE=RelWithDebInfo)
with_tests=false
for argument in "$@"; do
  case "$argument" in
    --tests) targets+=(tests) with_tests=true ;;
    --benchmarks) options+=(-DUR_BUILD_BENCHMARKS=ON) ;;
    *) ;; # sourced without arguments, it sees its caller's: those are not for it
  esac
done
control_msgs_installed() {
  local prefix
  local -a prefixes
  IFS=: read -r -a prefixes <<<"${CMAKE_PREFIX_PATH:-}"
  for prefix in "${prefixes[@]}" /usr /opt/ros/noetic; do
    if [ -n "$prefix" ] && [ "$prefix" != "$build_dir/control_msgs/devel" ] &&
      [ -f "$prefix/share/control_msgs/cmake/control_msgsConfig.cmake" ]; then
      return 0
    fi
  done
  return 1
}
if $with_tests && ! control_msgs_installed; then
  echo "build: control_msgs is not installed; building the test-only stand-in (test/control_msgs)"
  cmake -S "$repo_root/test/control_msgs" -B "$build_dir/control_msgs" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  make -C "$build_dir/control_msgs" -j"$(nproc)" --no-print-directory >/dev/null
  set +u
  # shellcheck disable=SC1091
  source "$build_dir/control_msgs/devel/setup.bash"
  set -u
fi
cmake -S "$repo_root" -B "$build_dir" "${options[@]}" >/dev/null
make -C "$build_dir" -j"$(nproc)" --no-print-directory "${targets[@]}"

# setup.bash reads unset variables (ROS_DISTRO).
set +u
# shellcheck disable=SC1091
source "$build_dir/devel/setup.bash"
set -u
