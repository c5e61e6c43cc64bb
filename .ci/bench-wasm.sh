#!/usr/bin/env bash
# `npm run bench:wasm`: the solver-only wasm API (feature `embed`) built for
# Node, running the default take (assets/takes/hand_on_belly.bvh) on every
# project avatar with every method, printing the same JSON records as
# `selftouch bench --json` (method, avatar, frames, median_us, p95_us).
#
# Steps (everything goes under target/bench-wasm/, nothing into the repo):
#   1. `selftouch bench --export-setups`: the body models the native bench
#      solves with, as calibration JSON (so both solve the same problem);
#   2. cargo rustc --release --target wasm32-unknown-unknown --lib
#      --crate-type cdylib --features embed (LTO kept, as build-web.sh; wasm
#      SIMD on, -C target-feature=+simd128 from wasm-tools.sh, as the page and
#      the npm package);
#   3. wasm-bindgen --target nodejs, wasm-opt -Oz (what the npm package ships);
#   4. node .ci/bench-wasm.mjs.
# Prints the wasm size (raw, gzip -9) on stderr. SELFTOUCH_BENCH_SKIP_BUILD=1
# reuses the last build. SELFTOUCH_BENCH_PROFILE=profiling (or embed, the npm
# package's profile) builds with that cargo profile instead of release:
# profiling is several times faster to build, for iterating; figures to report
# come from release.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=target/bench-wasm
PROFILE="${SELFTOUCH_BENCH_PROFILE:-release}"
mkdir -p "$OUT"

if [ "${SELFTOUCH_BENCH_SKIP_BUILD:-0}" != 1 ]; then
  # Native, release (what `selftouch bench` measures; leaves target/debug,
  # which the browser tests serve with, alone), before wasm-tools.sh points
  # cargo at the wasm build directory.
  cargo run --quiet --release --bin selftouch -- bench --export-setups "$OUT/setups" >&2
  . www/scripts/wasm-tools.sh
  wasm_tools_setup bench:wasm
  cargo rustc --profile "$PROFILE" --target wasm32-unknown-unknown --lib --crate-type cdylib --features embed >&2
  "$WB" --target nodejs --out-dir "$OUT/pkg" "$WASM_TARGET_DIR/wasm32-unknown-unknown/$PROFILE/selftouch.wasm"
  wasm_opt_oz "$OUT/pkg/selftouch_bg.wasm"
fi
RAW=$(stat -c %s "$OUT/pkg/selftouch_bg.wasm")
GZ=$(gzip -9 -c "$OUT/pkg/selftouch_bg.wasm" | wc -c)
echo "bench:wasm: $OUT/pkg/selftouch_bg.wasm $RAW bytes, $GZ bytes gzip -9" >&2
node .ci/bench-wasm.mjs "$OUT"
