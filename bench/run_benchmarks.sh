#!/usr/bin/env bash
# The benchmark command: builds, runs bench/streaming_bench (each figure beside its floor, measured in the same
# run), prints the table and PASS/FAIL per target, and writes bench/results/streaming.json and streaming.png.
# Usage: bash bench/run_benchmarks.sh [SECONDS_PER_STREAMING_RUN]   (default 30; about 13 runs of that length)
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-30}

# shellcheck source=../scripts/build.sh
source "$repo_root/scripts/build.sh"
missing=()
for package in stress-ng gnuplot-nox; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ "${#missing[@]}" -gt 0 ]; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi

mkdir -p "$repo_root/bench/results"
prefix="$repo_root/bench/results/streaming"
set +e
"$repo_root/build/devel/lib/ur_reverse_interface/streaming_bench" --seconds "$seconds" --output "$prefix"
status=$?
set -e
gnuplot <<PLOT
set terminal png size 1200,500
set output "$prefix.png"
set multiplot layout 1,2
set title "write -> robot read latency (us)"
set style fill transparent solid 0.5
set boxwidth 2
bin(x) = 2 * floor(x / 2)
set xrange [0:200]
plot "${prefix}_latency.dat" using (bin(\$1)):(1) smooth freq with boxes title "core", \
     "${prefix}_latency.dat" using (bin(\$2)):(1) smooth freq with boxes title "bare socket"
set title "lateness of each send at 500 Hz, other core busy (us)"
set xrange [*:*]
set xlabel "s"
plot "${prefix}_lateness.dat" using 1:2 with dots title "streaming loop"
unset multiplot
PLOT
echo "plot: $prefix.png"
exit $status
