#!/usr/bin/env bash
# Builds the browser app into www/pkg (idempotent; safe to rerun):
#   1. the wasm32 target (rustup) and wasm-bindgen-cli pinned to Cargo.lock's
#      wasm-bindgen, installed once into ~/.cache/selftouch/wasm-bindgen-<v>;
#   2. cargo rustc --release --lib --crate-type cdylib --features web (keeps LTO,
#      which crate-type = ["cdylib", "rlib"] would silently drop; wasm SIMD,
#      -C target-feature=+simd128 from wasm-tools.sh);
#   3. wasm-bindgen --target web, then wasm-opt -Oz from npm binaryen (Debian's
#      binaryen 108 produces modules that fail to load).
#   4. copies assets/avatars/*.glb and assets/takes/*.bvh into www/pkg/assets
#      with an index.json (the page's presets), and the iwer WebXR emulator
#      (node_modules/iwer/build/iwer.module.js) into www/pkg/iwer/.
# wasm-bindgen and wasm-opt are skipped when the cargo output did not change.
# SELFTOUCH_WEB_PROFILE=profiling builds with the `profiling` cargo profile
# (no LTO, incremental) and skips wasm-opt: several times faster, for
# iterating on the page; figures and CI use the default (release).
# Prints the wasm size (raw and gzip).
set -euo pipefail
cd "$(dirname "$0")/../.."

. www/scripts/wasm-tools.sh
wasm_tools_setup build-web node_modules/iwer/build/iwer.module.js

PROFILE="${SELFTOUCH_WEB_PROFILE:-release}"
cargo rustc --profile "$PROFILE" --target wasm32-unknown-unknown --lib --crate-type cdylib --features web
SRC=$WASM_TARGET_DIR/wasm32-unknown-unknown/$PROFILE/selftouch.wasm
SRC_SHA=$(sha256sum "$SRC" | cut -d' ' -f1)
mkdir -p www/pkg
if [ -f www/pkg/selftouch_bg.wasm ] && [ "$(cat www/pkg/.source-sha256 2>/dev/null)" = "$SRC_SHA" ]; then
  echo "build-web: www/pkg is up to date with $SRC"
else
  "$WB" --target web --out-dir www/pkg "$SRC"
  if [ "$PROFILE" = release ]; then
    wasm_opt_oz www/pkg/selftouch_bg.wasm
  fi
  echo "$SRC_SHA" > www/pkg/.source-sha256
fi

# The bundled presets: the repository's generated avatars and takes, served
# beside the wasm (not embedded in it, which keeps the module small) so any
# static host of www/ has the default ogre and hand_on_belly.
rm -rf www/pkg/assets
mkdir -p www/pkg/assets/avatars www/pkg/assets/takes
cp assets/avatars/*.glb www/pkg/assets/avatars/
cp assets/takes/*.bvh www/pkg/assets/takes/
node -e '
  const fs = require("fs");
  const list = (d, ext) => fs.readdirSync(d).filter((f) => f.endsWith(ext)).sort();
  fs.writeFileSync("www/pkg/assets/index.json", JSON.stringify({
    avatars: list("www/pkg/assets/avatars", ".glb"),
    takes: list("www/pkg/assets/takes", ".bvh"),
  }, null, 1) + "\n");
'
# The WebXR emulator for /?xr=emulate (npm iwer, a self-contained ES module):
# served from www/pkg/iwer/ like the rest, so any static host has it.
rm -rf www/pkg/iwer
mkdir -p www/pkg/iwer
cp node_modules/iwer/build/iwer.module.js node_modules/iwer/LICENSE www/pkg/iwer/

RAW=$(stat -c %s www/pkg/selftouch_bg.wasm)
GZ=$(gzip -9 -c www/pkg/selftouch_bg.wasm | wc -c)
echo "build-web: www/pkg/selftouch_bg.wasm $RAW bytes, $GZ bytes gzip -9"
