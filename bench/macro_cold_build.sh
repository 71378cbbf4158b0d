#!/usr/bin/env bash
# Cold release build of a crate that uses only `polesynth_macros::gains!`
# (docs/performance.md, "gains! cold build"): CPU seconds (user + sys) and
# wall seconds of `cargo build --release` in a fresh target directory.
#
#   bench/macro_cold_build.sh [CHECKOUT...]   (default: this checkout)
#
# Each checkout is built in turn, in the same run, so that two revisions
# are compared side by side on the same machine load. CPU time, not wall
# time, is the figure to compare on a shared machine.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
[ $# -eq 0 ] && set -- "$here"
for checkout in "$@"; do
  checkout=$(cd "$checkout" && pwd)
  dir=$(mktemp -d)
  mkdir -p "$dir/src"
  cat >"$dir/Cargo.toml" <<TOML
[package]
name = "gains_only"
version = "0.1.0"
edition = "2021"
[dependencies]
polesynth-macros = { path = "$checkout/macros" }
[workspace]
TOML
  cp "$checkout/specs/pitch.toml" "$dir/pitch.toml"
  echo 'polesynth_macros::gains!(spec = "pitch.toml");' >"$dir/src/lib.rs"
  cp "$checkout/Cargo.lock" "$dir/Cargo.lock"
  (cd "$dir" && CARGO_TARGET_DIR="$dir/target" /usr/bin/time -f '%U %S %e' -o "$dir/time" \
    cargo build --release --offline --quiet)
  read -r user sys wall <"$dir/time"
  cpu=$(echo "$user + $sys" | bc)
  crates=$(ls "$dir/target/release/deps" | grep -c '\.rlib$\|\.so$' || true)
  echo "$checkout: cpu ${cpu} s (user ${user}, sys ${sys}), wall ${wall} s, ${crates} crate artifacts"
  rm -rf "$dir"
done
