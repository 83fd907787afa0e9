#!/usr/bin/env bash
# Installs what is missing, then configures and builds the package (and, with --tests, its test binaries) in build/.
# Sourced by run_demo.sh and run_tests.sh; leaves the devel space sourced for the caller.
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Debian's ROS tools need the system python (catkin_pkg); a python3 earlier on PATH lacks it.
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

bash "$repo_root/scripts/install_deps.sh"

build_dir="$repo_root/build"
targets=(all)
if [ "${1:-}" = "--tests" ]; then
  targets+=(tests)
fi
cmake -S "$repo_root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
make -C "$build_dir" -j"$(nproc)" --no-print-directory "${targets[@]}"

# setup.bash reads unset variables (ROS_DISTRO).
set +u
# shellcheck disable=SC1091
source "$build_dir/devel/setup.bash"
set -u
