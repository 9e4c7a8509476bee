#!/usr/bin/env bash
# The set-up on a bare Debian 12, as a new user meets it.
#
#   bash scripts/check-fresh.sh [--keep] [--rev REV] [ROOT]      (or: make check-fresh)
#
# Builds a minimal Debian 12 root with debootstrap (--variant=minbase) from the mirror this
# machine's apt uses, adds only what a user brings (python3, python3-venv, make, git,
# ca-certificates: BASE_PACKAGES), clones this repository's REV (default HEAD: what is committed,
# as CI sees it) into it, and there, in a chroot with an empty environment:
#   1. make bootstrap          the set-up of the README's two commands (system packages, .venv)
#   2. make test-fast          the fast tests
#   3. make run ARGS=...       the README's run command, on the tiny curriculum
#   4. pip install .           into a fresh venv (not editable), then pps-run curriculum=tiny
#                              from another directory
# It prints each step's outcome and exits non-zero on the first failure.  Needs root (debootstrap,
# chroot, mounts), about 6 GB of disk in ROOT (default /var/tmp/pps-fresh) and 10-20 minutes;
# most of it is downloading wheels.  Not part of `make test`.  --keep leaves ROOT for a look
# (chroot ROOT bash); otherwise it is removed at the end.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
keep=0
rev=HEAD
root=/var/tmp/pps-fresh
while [ $# -gt 0 ]; do
  case "$1" in
    --keep) keep=1 ;;
    --rev) rev=$2; shift ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    -*) echo "check-fresh: unknown option $1 (allowed: --keep, --rev REV, ROOT)" >&2; exit 2 ;;
    *) root=$1 ;;
  esac
  shift
done
BASE_PACKAGES=${BASE_PACKAGES:-python3 python3-venv make git ca-certificates}

[ "$(id -u)" -eq 0 ] || { echo "check-fresh: needs root (debootstrap, chroot and mounts)" >&2; exit 2; }
git -C "$here" rev-parse --verify -q "$rev^{commit}" >/dev/null \
  || { echo "check-fresh: --rev $rev is not a commit of $here" >&2; exit 2; }
if ! command -v debootstrap >/dev/null 2>&1; then
  echo "check-fresh: installing debootstrap"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
fi

mounts_under() { awk -v r="$1" '$2 == r || index($2, r "/") == 1 {print $2}' /proc/mounts | sort -r; }

release() {  # unmount everything under ROOT; then remove ROOT (unless $1 is 1), only when nothing is mounted there
  local m
  for m in $(mounts_under "$root"); do umount "$m" 2>/dev/null || umount -l "$m"; done
  if [ -n "$(mounts_under "$root")" ]; then
    echo "check-fresh: still mounted under $root; not removing it" >&2
    return 1
  fi
  if [ "${1:-0}" -eq 0 ]; then rm -rf --one-file-system "$root"; else echo "check-fresh: kept $root"; fi
}

if [ -e "$root" ]; then
  echo "check-fresh: removing the previous $root"
  release 0
fi
trap 'release "$keep"' EXIT
trap 'echo "check-fresh: FAILED (line $LINENO: $BASH_COMMAND)" >&2' ERR

if found=$(python3 "$here/scripts/debian_mirror.py" --suite bookworm); then
  mirror=$(printf '%s' "$found" | cut -f1)
else
  mirror=http://deb.debian.org/debian
fi
step() { printf '\n== check-fresh: %s\n' "$*"; }

step "debootstrap --variant=minbase bookworm from $mirror"
debootstrap --variant=minbase bookworm "$root" "$mirror" >"$root.debootstrap.log" 2>&1 \
  || { tail -20 "$root.debootstrap.log" >&2; exit 1; }
rm -f "$root.debootstrap.log"
# What this machine needs to reach its mirrors, the root needs too: apt's proxy setting, the
# certificate authorities added locally (a site's TLS proxy) and pip's site-wide settings.
for f in /etc/apt/apt.conf.d/*; do
  if grep -qis "proxy" "$f"; then cp "$f" "$root/etc/apt/apt.conf.d/"; fi
done
mkdir -p "$root/usr/local/share/ca-certificates"
cp -r /usr/local/share/ca-certificates/. "$root/usr/local/share/ca-certificates/" 2>/dev/null || true
[ ! -f /etc/pip.conf ] || cp /etc/pip.conf "$root/etc/pip.conf"
cp /etc/resolv.conf "$root/etc/resolv.conf"
mount -t proc proc "$root/proc"
mount -t sysfs sys "$root/sys"
mount --bind /dev "$root/dev"
mount --bind /dev/pts "$root/dev/pts"

in_root() {  # run a shell command in the root with an empty environment, as a new user's shell
  chroot "$root" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin /bin/bash -euo pipefail -c "$1"
}

step "what a user brings: $BASE_PACKAGES"
in_root "export DEBIAN_FRONTEND=noninteractive; apt-get update -qq;
         apt-get install -y -qq --no-install-recommends $BASE_PACKAGES >/dev/null
         update-ca-certificates >/dev/null"

step "git clone ($(git -C "$here" rev-parse --short "$rev"))"
mkdir -p "$root/src"
git clone -q --no-local "$here" "$root/src/ppsframework"
git -C "$root/src/ppsframework" checkout -q "$(git -C "$here" rev-parse "$rev")"

step "make bootstrap"
in_root "cd /src/ppsframework && make bootstrap"

step "make test-fast"
in_root "cd /src/ppsframework && make test-fast"

step "make run ARGS='curriculum=tiny hydra.run.dir=/tmp/run-tiny'"
in_root "cd /src/ppsframework && make run ARGS='curriculum=tiny hydra.run.dir=/tmp/run-tiny' >/tmp/run-tiny.log 2>&1 \
         || { tail -30 /tmp/run-tiny.log; exit 1; }; tail -1 /tmp/run-tiny.log; test -s /tmp/run-tiny/report.md"

step "pip install . (not editable) into a fresh venv; pps-run curriculum=tiny from another directory"
in_root "python3 -m venv /opt/wheel-venv
         /opt/wheel-venv/bin/python -m pip install -q -c /src/ppsframework/constraints.txt /src/ppsframework
         mkdir -p /tmp/elsewhere && cd /tmp/elsewhere
         /opt/wheel-venv/bin/pps-run curriculum=tiny hydra.run.dir=/tmp/elsewhere/run >run.log 2>&1 \
           || { tail -30 run.log; exit 1; }
         tail -1 run.log; test -s /tmp/elsewhere/run/report.md"

step "passed: the set-up, the fast tests and both tiny runs work on a bare Debian 12"
