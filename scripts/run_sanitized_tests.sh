#!/usr/bin/env bash
# Builds the unit tests (no roscore needed) with AddressSanitizer + UndefinedBehaviorSanitizer and with
# ThreadSanitizer, in build-address/ and build-thread/, and runs them; any report fails the run.
# Called by run_tests.sh after the normal suite; expects the dependencies to be installed.
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

unit_tests=(
  test_core_driver test_protocol_and_codec test_read_timeout test_reverse_interface test_robot_program test_script_sender
  test_stream_readers test_streaming_loop test_trajectory_point_interface test_command_mapping
  test_driver_diagnostics
  test_kinematics test_builtin_catalogue test_urscript_corpus test_urscript_interpreter test_urscript_sockets
  test_served_program test_robot_program_review
)
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:strict_string_checks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1"

for sanitizer in address thread; do
  build_dir="$repo_root/build-$sanitizer"
  echo "== unit tests with the $sanitizer sanitizer =="
  cmake -S "$repo_root" -B "$build_dir" -DUR_SANITIZER="$sanitizer" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  make -C "$build_dir" -j"$(nproc)" --no-print-directory "${unit_tests[@]}" >/dev/null
  (cd "$build_dir" && ctest --output-on-failure --timeout 300 -R '_gtest_')
done
