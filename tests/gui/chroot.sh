#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# A Debian trixie chroot with Blender 4.3 for GUI end-to-end tests: the host
# (bookworm) only packages Blender 3.4, which has no extension platform.
#
#   chroot.sh ensure          build the chroot once (marker file = done)
#   chroot.sh mount DIR       mount proc/dev/... and bind DIR at the same path
#   chroot.sh run DIR CMD...  ensure + mount, run CMD in DIR, unmount, exit CMD's code
#   chroot.sh umount          unmount everything below the chroot
#
# Env: PR_CHROOT (default /var/cache/photo-resection/trixie), PR_MIRROR.
set -euo pipefail

ROOT=$(realpath -m "${PR_CHROOT:-/var/cache/photo-resection/trixie}")
MIRROR=${PR_MIRROR:-http://deb.debian.org/debian}
PKGS="blender python3-numpy xvfb xauth xdotool imagemagick libgl1-mesa-dri libegl-mesa0"
MARKER=$ROOT/.photo-resection-ready   # holds $PKGS once they are all installed

log() { echo "chroot.sh: $*" >&2; }
die() { log "$*"; exit 2; }

# Is PATH a mount point? (/proc/mounts is the truth, so never mount twice.)
mounted() { awk -v p="$1" '$2 == p { f = 1 } END { exit !f }' /proc/mounts; }

bind() {  # bind SRC DST
    mounted "$2" && return 0
    mkdir -p "$2"
    mount --bind "$1" "$2"
}

# In the chroot, as a clean root environment (no host variables leak in).
in_root() { chroot "$ROOT" /usr/bin/env -i HOME=/root LANG=C.UTF-8 \
    PATH=/usr/sbin:/usr/bin:/sbin:/bin "$@"; }
chroot_apt() { in_root DEBIAN_FRONTEND=noninteractive apt-get "$@"; }

mount_base() {
    mounted "$ROOT/proc" || mount -t proc proc "$ROOT/proc"
    bind /dev "$ROOT/dev"            # not --rbind: pts and shm come next, so
    bind /dev/pts "$ROOT/dev/pts"    # umount sees each mount on its own
    bind /dev/shm "$ROOT/dev/shm"
    [ -e /etc/resolv.conf ] && cp -L --remove-destination /etc/resolv.conf "$ROOT/etc/resolv.conf"
    [ -L "$ROOT/etc/mtab" ] || ln -sfn /proc/mounts "$ROOT/etc/mtab"
}

do_mount() {  # do_mount DIR
    local dir
    dir=$(realpath -e "$1") || die "no such directory: $1"
    [ -d "$ROOT/usr/bin" ] || die "no chroot at $ROOT (run: chroot.sh ensure)"
    mount_base
    bind "$dir" "$ROOT$dir"
}

do_umount() {
    # Every mount at or below ROOT, deepest (latest) first; lazy as a fallback
    # when something inside still holds a file open.
    local m
    awk -v r="$ROOT" '$2 == r || index($2, r "/") == 1 { print $2 }' /proc/mounts | tac |
        while read -r m; do
            umount "$m" 2>/dev/null || umount -l "$m"
        done
}

build() {
    log "building $ROOT (1-3 min, ~1.4 GB)"
    # A half-built chroot (no marker) is wiped. Unmount first and refuse if
    # anything stays: rm would follow a bind of /dev or of the work tree into
    # the host (--one-file-system cannot tell a bind of the same disk).
    do_umount
    if awk -v r="$ROOT" 'index($2, r "/") == 1 { f = 1 } END { exit !f }' /proc/mounts; then
        die "still mounted below $ROOT, not wiping"
    fi
    rm -rf --one-file-system "$ROOT"
    if ! command -v debootstrap >/dev/null; then
        apt-get install -y debootstrap || { apt-get update && apt-get install -y debootstrap; }
    fi
    mkdir -p "$ROOT"
    debootstrap --variant=minbase trixie "$ROOT" "$MIRROR"
    # No package may start a daemon inside the chroot.
    printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"
    chmod +x "$ROOT/usr/sbin/policy-rc.d"
}

ensure() {
    mkdir -p "$(dirname "$ROOT")"
    exec 9>"$ROOT.lock"; flock 9        # two builds at once would wreck each other
    [ "$(cat "$MARKER" 2>/dev/null)" = "$PKGS" ] || install_packages
    # Released: every process started later (Xvfb, Blender) would inherit it, and one left running
    # would make the next run wait for it forever.
    exec 9>&-
}

install_packages() {
    [ -f "$MARKER" ] || build           # marker with another list: just install more
    trap do_umount EXIT                 # apt needs proc/dev; leave nothing behind
    mount_base
    chroot_apt update
    # shellcheck disable=SC2086
    chroot_apt install -y --no-install-recommends $PKGS
    chroot_apt clean
    echo "$PKGS" >"$MARKER"
    do_umount; trap - EXIT
    log "ready: $ROOT"
}

run() {  # run DIR CMD...
    [ $# -ge 2 ] || die "usage: chroot.sh run DIR CMD..."
    local dir rc=0
    dir=$(realpath -e "$1") || die "no such directory: $1"; shift
    ensure
    trap do_umount EXIT
    trap 'exit 130' INT; trap 'exit 143' TERM   # so the EXIT trap runs on ^C / kill too
    do_mount "$dir"
    # Blender's temp files (quit.blend, ...) go to the work tree, never to a home.
    mkdir -p "$dir/build/gui/tmp"
    in_root TMPDIR="$dir/build/gui/tmp" bash -c "cd $(printf %q "$dir") && $*" || rc=$?
    exit "$rc"
}

[ "$(id -u)" = 0 ] || die "must run as root (chroot, mount)"
case "${1:-}" in
    ensure) ensure ;;
    mount) [ $# -eq 2 ] || die "usage: chroot.sh mount DIR"; do_mount "$2" ;;
    run) shift; run "$@" ;;
    umount) do_umount ;;
    *) die "usage: chroot.sh ensure | mount DIR | run DIR CMD... | umount" ;;
esac
