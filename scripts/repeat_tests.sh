#!/usr/bin/env bash
# Runs the ctest suite (ctest only: not the sanitizers, the fuzzers or the catkin workspace check) N times in build/
# and prints, per test, how many of the runs it failed in. A test that fails now and then shows up here where one run
# of README command 2 would call it bad luck.
#
#   scripts/repeat_tests.sh [--stress] N [FILTER]
#
# FILTER is a ctest -R regular expression (e.g. '_gtest_test_streaming_loop$' for one gtest binary). --stress runs
# `stress-ng --cpu 2` beside the tests for the whole time (Debian package stress-ng): two more busy processes on a
# 2-core machine, so that a test that needs an idle machine fails. Expects a build with the tests (command 2, or
# `bash scripts/build.sh --tests`). Exits non-zero when any run failed; the output of each failed run is kept in
# build/repeat_tests/ (run-K.log).
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

usage() {
  echo "usage: $0 [--stress] N [ctest -R filter]" >&2
  exit 2
}
stress=false
if [ "${1:-}" = "--stress" ]; then
  stress=true
  shift
fi
[ $# -ge 1 ] && [ $# -le 2 ] || usage
runs=$1
filter=${2:-}
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || usage

build_dir="$repo_root/build"
if [ ! -f "$build_dir/CTestTestfile.cmake" ]; then
  echo "no test build in $build_dir: run 'bash scripts/build.sh --tests' first" >&2
  exit 2
fi
set +u
# shellcheck disable=SC1091
source "$build_dir/devel/setup.bash"
set -u

stress_pid=
stop_stress() {
  if [ -n "$stress_pid" ]; then
    kill -- "-$stress_pid" 2>/dev/null || kill "$stress_pid" 2>/dev/null || true
    wait "$stress_pid" 2>/dev/null || true
  fi
}
trap stop_stress EXIT
if $stress; then
  if ! command -v stress-ng >/dev/null; then
    echo "stress-ng is not installed (apt-get install stress-ng)" >&2
    exit 2
  fi
  set -m
  stress-ng --cpu 2 --quiet &
  stress_pid=$!
  set +m
  echo "stress-ng --cpu 2 running beside the tests (pid $stress_pid)"
fi

log_dir="$build_dir/repeat_tests"
rm -rf "$log_dir"
mkdir -p "$log_dir"
ctest_args=(--timeout 300 --output-on-failure)
if [ -n "$filter" ]; then
  ctest_args+=(-R "$filter")
fi
declare -A failures=()
declare -a test_names=()
mapfile -t test_names < <(cd "$build_dir" && ctest -N "${ctest_args[@]}" | sed -n 's/^ *Test *#[0-9]*: //p')
if [ "${#test_names[@]}" -eq 0 ]; then
  echo "no test matches '${filter}'" >&2
  exit 2
fi
for name in "${test_names[@]}"; do
  failures[$name]=0
done

failed_runs=0
started=$SECONDS
for ((run = 1; run <= runs; ++run)); do
  failed_list="$build_dir/Testing/Temporary/LastTestsFailed.log"
  rm -f "$failed_list"
  if (cd "$build_dir" && ctest "${ctest_args[@]}") >"$log_dir/run-$run.log" 2>&1; then
    rm -f "$log_dir/run-$run.log"
    echo "run $run/$runs: passed ($((SECONDS - started)) s so far)"
    continue
  fi
  failed_runs=$((failed_runs + 1))
  failed_now=()
  if [ -f "$failed_list" ]; then
    while IFS=: read -r _ name; do
      failures[$name]=$((${failures[$name]:-0} + 1))
      failed_now+=("$name")
    done <"$failed_list"
  fi
  if [ "${#failed_now[@]}" -eq 0 ]; then
    failed_now=("(ctest itself: see the log)")
  fi
  echo "run $run/$runs: FAILED ${failed_now[*]} (log: $log_dir/run-$run.log)"
done

echo
echo "failed runs per test, of $runs ($((SECONDS - started)) s$($stress && echo ', stress-ng --cpu 2 beside'))):"
for name in "${test_names[@]}"; do
  printf '%4d  %s\n' "${failures[$name]}" "$name"
done
echo "$((runs - failed_runs)) passed, $failed_runs failed"
[ "$failed_runs" -eq 0 ]
