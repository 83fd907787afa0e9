#!/usr/bin/env bash
# The ROS Noetic check on a Debian 12 machine: builds a bare Debian 11 (bullseye: GCC 9.3 as g++-9, roscpp 1.15.9,
# catkin 0.8.9, gtest 1.10, CMake 3.18, Boost 1.74, the nearest Debian gets to a Noetic cell) in a chroot, clones this
# repository's HEAD into it and runs the tests there with GCC 9: `CXX=g++-9 bash scripts/run_tests.sh`, the same
# command a bare Debian 11 machine runs directly. Only committed work is checked (the clone is of HEAD).
#
# Usage, as root: bash scripts/check_noetic.sh [COMMAND...]
#   COMMAND (default: CXX=g++-9 bash scripts/run_tests.sh) runs in the clone's folder inside the chroot.
# Environment: NOETIC_CHECK_MIRROR (default: the Debian mirror this machine's apt uses, else deb.debian.org),
#   NOETIC_CHECK_CACHE (default /var/cache/ur_reverse_interface: the bare Debian 11 is kept there as a tarball and
#   reused), NOETIC_CHECK_KEEP=1 (keep the chroot afterwards, to look into it).
# Writes the whole output to build/noetic_check.log, prints its last lines and exits with the command's status
# (2 when the chroot could not be made). About 35 minutes on 2 cores, a few more the first time.
set -euo pipefail
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
command_in_chroot=${*:-CXX=g++-9 bash scripts/run_tests.sh}
suite=bullseye
cache=${NOETIC_CHECK_CACHE:-/var/cache/ur_reverse_interface}
export PATH="/usr/sbin:/usr/bin:/sbin:/bin:$PATH"
git_here=(git -c safe.directory="$repo_root")

if [ "$(id -u)" -ne 0 ]; then
  echo "check_noetic: needs root (debootstrap, mount and chroot)" >&2
  exit 2
fi

# The first Debian archive this machine's apt names (one-line sources.list entries first, then deb822 files); other
# archives (ROS, Docker, security) are not Debian's main archive.
debian_mirror() {
  {
    cat /etc/apt/sources.list 2>/dev/null || true
    cat /etc/apt/sources.list.d/*.list 2>/dev/null || true
    cat /etc/apt/sources.list.d/*.sources 2>/dev/null || true
  } | grep -oE '(https?|ftp)://[^ ]*/debian/?( |$)' | grep -v security | head -1 | tr -d ' ' || true
}
mirror=${NOETIC_CHECK_MIRROR:-$(debian_mirror)}
mirror=${mirror:-http://deb.debian.org/debian}

base="$cache/debian-$suite-minbase.tar"
if [ ! -s "$base" ]; then
  if ! command -v debootstrap >/dev/null; then
    echo "check_noetic: installing debootstrap"
    apt-get update -q >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends debootstrap >/dev/null
  fi
  mkdir -p "$cache"
  staging=$(mktemp -d /tmp/noetic-base-XXXXXX)
  echo "check_noetic: making a bare Debian $suite from $mirror (a few minutes, once)"
  # ca-certificates: an https mirror must work for apt inside the chroot too.
  if ! debootstrap --variant=minbase --include=ca-certificates "$suite" "$staging" "$mirror" >"$staging.log" 2>&1; then
    echo "check_noetic: debootstrap failed, see $staging.log" >&2
    rm -rf --one-file-system "$staging"
    exit 2
  fi
  tar --one-file-system -C "$staging" -cf "$base.partial" .
  mv "$base.partial" "$base"
  rm -rf --one-file-system "$staging" "$staging.log"
fi

root=$(mktemp -d /tmp/noetic-check-XXXXXX)
mounted=()
# Ends what still runs inside the chroot, unmounts (the last mount first) and removes the chroot unless something
# is still mounted in it.
# shellcheck disable=SC2317 # called by the traps
release() {
  trap '' INT TERM
  local pid index
  for pid in /proc/[0-9]*; do
    if [ "$(readlink "$pid/root" 2>/dev/null)" = "$root" ]; then
      kill -KILL "${pid#/proc/}" 2>/dev/null || true
    fi
  done
  for ((index = ${#mounted[@]} - 1; index >= 0; --index)); do
    umount "${mounted[$index]}" 2>/dev/null || umount -l "${mounted[$index]}" 2>/dev/null || true
  done
  mounted=()
  if [ "${NOETIC_CHECK_KEEP:-0}" = 1 ]; then
    echo "check_noetic: the chroot is kept in $root"
  elif grep -q " $root/" /proc/mounts; then
    echo "check_noetic: something is still mounted in $root; it is left in place" >&2
  else
    rm -rf --one-file-system "$root"
  fi
}
trap release EXIT
trap 'exit 143' TERM
trap 'exit 130' INT
tar -C "$root" -xf "$base"
cp /etc/resolv.conf "$root/etc/resolv.conf"
printf '127.0.0.1\tlocalhost\n::1\tlocalhost ip6-localhost ip6-loopback\n127.0.1.1\t%s\n' "$(hostname)" >"$root/etc/hosts"
mount_in_root() { # mount arguments, the mount point last
  mount "$@"
  mounted+=("${*: -1}")
}
mount_in_root -t proc proc "$root/proc"
mount_in_root --bind /dev "$root/dev"
# A slave of the host's /dev: the mounts below must not propagate back onto the host's /dev/shm and /dev/pts.
mount --make-rslave "$root/dev"
mount_in_root -t tmpfs tmpfs "$root/dev/shm"
mount_in_root -t devpts devpts "$root/dev/pts"
"${git_here[@]}" clone -q "$repo_root" "$root/root/ur_reverse_interface"
echo "check_noetic: running '$command_in_chroot' at $("${git_here[@]}" -C "$repo_root" rev-parse --short HEAD)" \
  "in Debian $suite"

if [ ! -d "$repo_root/build" ]; then
  mkdir "$repo_root/build"
  chown --reference="$repo_root" "$repo_root/build"
fi
log="$repo_root/build/noetic_check.log"
: >"$log"
chown --reference="$repo_root" "$log"
set +e
# In the background, so that a signal to this script ends the run at once (the traps end what runs inside).
chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
  LANG=C.UTF-8 /bin/bash -c "cd /root/ur_reverse_interface && $command_in_chroot" >"$log" 2>&1 </dev/null &
wait $!
status=$?
set -e
tail -n 5 "$log"
echo "check_noetic: exit status $status; the whole output is in $log"
exit "$status"
