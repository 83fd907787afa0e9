#!/usr/bin/env bash
# README command 1: installs what is missing, builds, and runs the driver against a loopback robot,
# printing every frame the robot receives.
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# shellcheck source=build.sh
source "$repo_root/scripts/build.sh"

"$repo_root/build/devel/lib/ur_reverse_interface/core_demo"
