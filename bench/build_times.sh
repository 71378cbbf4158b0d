#!/usr/bin/env bash
# Clean release build times of polesynth, and of a crate that uses only the
# `gains!` macro, at several commits, alternating the commits in one run so
# that the machine's load falls on each alike.
#
#   bench/build_times.sh ROUNDS COMMIT...
#
# For every round and commit: a fresh `git worktree` of the commit under
# $WORK (default /tmp/polesynth-build-times), an empty target directory,
# then
#   1. `cargo build --release --locked -p polesynth` (library and binary,
#      default features), and
#   2. `cargo build --release --offline` of a new crate whose only
#      dependency is that commit's `polesynth-macros` and whose source is
#      `polesynth_macros::gains!(spec = "pitch.toml");` (the commit's
#      specs/pitch.toml beside it; the lock file copied from the commit, so
#      both resolve to the same crate versions).
# Prints one line per build: commit, what, wall seconds, user+system CPU
# seconds (from /usr/bin/time), and `cargo tree -p polesynth-macros -e
# normal` packages. Each tree's crates are fetched before its builds, so no
# download is timed. With MACRO_ONLY=1, step 1 is skipped (the gains!-only
# crate is what a macro user builds).
set -euo pipefail
rounds=$1
shift
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=${WORK:-/tmp/polesynth-build-times}
mkdir -p "$work"

measure() { # label, directory, cargo arguments...
  local label=$1 dir=$2
  shift 2
  local t="$work/time.txt"
  (cd "$dir" && /usr/bin/time -f "%e %U %S" -o "$t" cargo "$@" >/dev/null 2>"$work/cargo.log") ||
    { cat "$work/cargo.log" >&2; exit 1; }
  read -r wall user sys <"$t"
  printf '%s\t%s\twall %s s\tcpu %.1f s\n' "$commit" "$label" "$wall" "$(echo "$user + $sys" | bc)"
}

for round in $(seq 1 "$rounds"); do
  for commit in "$@"; do
    tree="$work/tree-$commit"
    rm -rf "$tree" "$work/user-$commit"
    git -C "$repo" worktree remove --force "$tree" 2>/dev/null || true
    git -C "$repo" worktree add --detach -q "$tree" "$commit"
    (cd "$tree" && cargo fetch --locked -q) # downloads are not build time
    export CARGO_TARGET_DIR="$work/target-$commit"
    rm -rf "$CARGO_TARGET_DIR"
    if [ "${MACRO_ONLY:-0}" != 1 ]; then
      measure "polesynth (release, default features)" "$tree" build --release --locked -p polesynth
    fi

    user="$work/user-$commit"
    mkdir -p "$user/src"
    cp "$tree/specs/pitch.toml" "$user/pitch.toml"
    cp "$tree/Cargo.lock" "$user/Cargo.lock"
    cat >"$user/Cargo.toml" <<EOF
[package]
name = "gains-only"
version = "0.1.0"
edition = "2021"
publish = false

[dependencies]
polesynth-macros = { path = "$tree/macros" }

[workspace]
EOF
    printf '#![allow(dead_code)]\npolesynth_macros::gains!(spec = "pitch.toml");\nfn main() {}\n' >"$user/src/main.rs"
    export CARGO_TARGET_DIR="$work/target-user-$commit"
    rm -rf "$CARGO_TARGET_DIR"
    measure "crate using only gains! (release)" "$user" build --release --offline
    printf '%s\tpackages in cargo tree -p polesynth-macros -e normal: %s\n' "$commit" \
      "$(cd "$tree" && cargo tree -p polesynth-macros -e normal --prefix none --offline 2>/dev/null | sort -u | wc -l)"
    rm -rf "$work/target-$commit" "$work/target-user-$commit" "$user"
    git -C "$repo" worktree remove --force "$tree"
  done
done
