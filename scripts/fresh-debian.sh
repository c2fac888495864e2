#!/usr/bin/env bash
# The set-up contract, proved where nothing was installed by hand: build a Debian 12
# (bookworm) root with debootstrap, clone this repository into it, and run the README's
# two commands there (`make demo`, then `make test`), timing each stage.
#
#   sudo bash scripts/fresh-debian.sh [ROOT]      # ROOT defaults to /var/tmp/micropatterns-fresh
#
# The root holds only what debootstrap puts there plus what a new user has before the README:
# git, make, python3 and the CA certificates. It has none of this machine's hand-placed tools
# (naga, tint, rustup's cargo), no pip, cargo or npm cache and no ../shared (the tests that read
# the authors' inputs skip). Stage times go to stdout and to ROOT.times; the whole log to
# ROOT.log. The root gets this machine's network settings only: its resolv.conf, and the CA
# certificates it added to Debian's (a TLS-inspecting proxy's), with the variables that make
# pip and node, which carry their own CA lists, read Debian's bundle. ROOT is created by this script and marked; an existing folder without the mark is
# refused, never reused or deleted. FRESH_KEEP=1 keeps the root afterwards (default: removed).
set -euo pipefail

SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ROOT=${1:-/var/tmp/micropatterns-fresh}
MIRROR=${FRESH_MIRROR:-http://deb.debian.org/debian}
MARK=.micropatterns-fresh-root
LOG="$ROOT.log" TIMES="$ROOT.times"

if [[ $(id -u) -ne 0 ]]; then
    echo "fresh-debian: needs root (debootstrap, chroot and mounts): run it with sudo" >&2; exit 2
fi
if [[ -e $ROOT && ! -e $ROOT/$MARK ]]; then
    echo "fresh-debian: $ROOT exists and was not made by this script: give another ROOT" >&2; exit 2
fi
if ! command -v debootstrap >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends debootstrap >&2
fi

MOUNTS=()
cleanup() {
    local i
    for ((i = ${#MOUNTS[@]} - 1; i >= 0; i--)); do umount -l "${MOUNTS[i]}" 2>/dev/null || true; done
    if [[ ${FRESH_KEEP:-0} != 1 && -e $ROOT/$MARK ]]; then rm -rf --one-file-system "$ROOT"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

: >"$TIMES"
stage() {  # stage NAME COMMAND...: run it, log its output, record its wall time
    local name=$1 t0 t1 rc=0
    shift
    echo "fresh-debian: $name ..." >&2
    t0=$(date +%s)
    "$@" >>"$LOG" 2>&1 || rc=$?
    t1=$(date +%s)
    printf '%-28s %5d s  exit %d\n' "$name" $((t1 - t0)) "$rc" | tee -a "$TIMES"
    if [[ $rc -ne 0 ]]; then
        echo "fresh-debian: $name failed (exit $rc); the end of $LOG:" >&2
        tail -n 40 "$LOG" >&2
        exit 1
    fi
}

NET_ENV=()
in_root() {  # a login-like shell in the root, as a new user's root shell would be
    chroot "$ROOT" /usr/bin/env -i HOME=/root TERM=dumb LANG=C.UTF-8 "${NET_ENV[@]}" \
        PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin bash -lc "$1"
}

bootstrap() {
    rm -rf --one-file-system "$ROOT"
    mkdir -p "$ROOT" && touch "$ROOT/$MARK"
    debootstrap --variant=minbase --include=git,make,python3,ca-certificates bookworm "$ROOT" "$MIRROR"
    # The archive as a stock bookworm has it: chromium and cargo-web come from the security suite.
    cat >"$ROOT/etc/apt/sources.list" <<EOF
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb http://deb.debian.org/debian-security bookworm-security main
EOF
    cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
}

network() {  # this machine's own CA certificates, if it added any to Debian's
    local extra=(/usr/local/share/ca-certificates/*.crt)
    [[ -e ${extra[0]} ]] || return 0
    cp "${extra[@]}" "$ROOT/usr/local/share/ca-certificates/"
    in_root update-ca-certificates
    local bundle=/etc/ssl/certs/ca-certificates.crt
    NET_ENV=(SSL_CERT_FILE=$bundle PIP_CERT=$bundle NODE_EXTRA_CA_CERTS=$bundle)
}

mount_all() {
    mount -t proc proc "$ROOT/proc" && MOUNTS+=("$ROOT/proc")
    mount --rbind /sys "$ROOT/sys" && MOUNTS+=("$ROOT/sys")
    mount --rbind /dev "$ROOT/dev" && MOUNTS+=("$ROOT/dev")
    mkdir -p "$ROOT/dev/shm"
    mount -t tmpfs -o size=2g tmpfs "$ROOT/dev/shm" && MOUNTS+=("$ROOT/dev/shm")
    mount -t tmpfs -o size=8g tmpfs "$ROOT/tmp" && MOUNTS+=("$ROOT/tmp")
}

clone() {
    git clone --no-local --quiet "$SRC" "$ROOT/root/micropatterns"
    git -C "$ROOT/root/micropatterns" log -1 --format='cloned %h %s'
}

: >"$LOG"
stage "debootstrap bookworm" bootstrap
mount_all
stage "network settings" network
stage "clone" clone
stage "make demo (first run)" in_root "cd /root/micropatterns && make demo"
stage "make test (first run)" in_root "cd /root/micropatterns && make test"
echo "fresh-debian: all stages passed; times in $TIMES" >&2
