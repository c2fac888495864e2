#!/usr/bin/env bash
# naga (the WGSL translator of a bake's wgsl target) is a crate, not a Debian package: build
# the pinned naga-cli with Debian's cargo-web / rustc-web (bookworm's plain rustc 1.63 is too
# old for naga 30) into a per-user cache that later runs, and other clones, reuse.
# Prints the folder that holds the naga binary. A build takes ~9 min on 2 cores, once.
set -euo pipefail
NAGA_VERSION=30.0.1
CACHE=${MICROPATTERNS_TOOLS:-${XDG_CACHE_HOME:-$HOME/.cache}/micropatterns/tools}
ROOT="$CACHE/naga-$NAGA_VERSION"
if [[ -x "$ROOT/bin/naga" ]] && [[ "$("$ROOT/bin/naga" --version 2>/dev/null)" == "$NAGA_VERSION" ]]; then
    echo "$ROOT/bin"; exit 0
fi
CARGO=/usr/bin/cargo RUSTC=/usr/bin/rustc
if [[ ! -x $CARGO || ! -x $RUSTC ]]; then
    echo "naga: Debian's cargo-web is needed to build naga $NAGA_VERSION" >&2; exit 1
fi
mkdir -p "$CACHE"
TMP=$(mktemp -d "$CACHE/.naga-build.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
echo "naga: building naga-cli $NAGA_VERSION with $($CARGO --version) into $ROOT (once; ~9 min on 2 cores)" >&2
CARGO_HOME="$CACHE/cargo-home" RUSTC=$RUSTC CARGO_TARGET_DIR="$TMP/target" \
    "$CARGO" install naga-cli --version "$NAGA_VERSION" --locked --root "$TMP/root" >&2
mv -T "$TMP/root" "$ROOT" 2>/dev/null || { rm -rf "$ROOT"; mv -T "$TMP/root" "$ROOT"; }
echo "$ROOT/bin"
