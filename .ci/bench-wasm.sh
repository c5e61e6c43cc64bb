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
#      --crate-type cdylib --features embed (LTO kept, as build-web.sh);
#   3. wasm-bindgen --target nodejs, wasm-opt -Oz (what the npm package ships);
#   4. node .ci/bench-wasm.mjs.
# Prints the wasm size (raw, gzip -9) on stderr. SELFTOUCH_BENCH_SKIP_BUILD=1
# reuses the last build.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=target/bench-wasm
mkdir -p "$OUT"

WB_VERSION=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
CACHE="${SELFTOUCH_CACHE:-$HOME/.cache/selftouch}"
WB="$CACHE/wasm-bindgen-$WB_VERSION/bin/wasm-bindgen"
WASM_OPT="node_modules/.bin/wasm-opt"
if [ "${SELFTOUCH_BENCH_SKIP_BUILD:-0}" != 1 ]; then
  if [ ! -x "$WB" ]; then
    echo "bench:wasm: $WB missing (run npm run build:web once to install wasm-bindgen-cli $WB_VERSION)" >&2
    exit 1
  fi
  if [ ! -x "$WASM_OPT" ]; then
    npm install --no-audit --no-fund >&2
  fi
  cargo run --quiet --bin selftouch -- bench --export-setups "$OUT/setups" >&2
  cargo rustc --release --target wasm32-unknown-unknown --lib --crate-type cdylib --features embed >&2
  "$WB" --target nodejs --out-dir "$OUT/pkg" target/wasm32-unknown-unknown/release/selftouch.wasm
  "$WASM_OPT" -Oz \
    --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
    --enable-mutable-globals --enable-reference-types --enable-multivalue \
    "$OUT/pkg/selftouch_bg.wasm" -o "$OUT/pkg/selftouch_bg.opt.wasm"
  mv "$OUT/pkg/selftouch_bg.opt.wasm" "$OUT/pkg/selftouch_bg.wasm"
fi
RAW=$(stat -c %s "$OUT/pkg/selftouch_bg.wasm")
GZ=$(gzip -9 -c "$OUT/pkg/selftouch_bg.wasm" | wc -c)
echo "bench:wasm: $OUT/pkg/selftouch_bg.wasm $RAW bytes, $GZ bytes gzip -9" >&2
node .ci/bench-wasm.mjs "$OUT"
