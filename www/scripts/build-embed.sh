#!/usr/bin/env bash
# `npm run build:embed`: the npm package `selftouch-solver` (the solver-only
# wasm, feature `embed`, no renderer) into target/npm/selftouch-solver/, and a
# copy for the example page (www/embed/) under www/pkg/embed/ together with
# three, three-vrm and the project's avatars and default take.
#   1. cargo rustc --profile embed (opt-level "z", LTO; see Cargo.toml; this
#      crate and glam at opt-level 3) into target/wasm (wasm-tools.sh)
#      --target wasm32-unknown-unknown --lib --crate-type cdylib
#      --no-default-features --features embed, wasm SIMD (simd128);
#   2. wasm-bindgen --target web (the CLI pinned to Cargo.lock, set up by
#      wasm-tools.sh), wasm-opt -Oz (npm binaryen);
#   3. the package: package.json (version from Cargo.toml), the wasm, the
#      glue, index.js/index.d.ts/worker.js/README.md from www/embed/package/;
#   4. `npm pack --dry-run` checks the package.
# wasm-bindgen and wasm-opt are skipped when the cargo output did not change.
# Prints the wasm size (raw and gzip -9).
set -euo pipefail
cd "$(dirname "$0")/../.."

. www/scripts/wasm-tools.sh
wasm_tools_setup build-embed node_modules/three node_modules/@pixiv/three-vrm

cargo rustc --profile embed --target wasm32-unknown-unknown --lib --crate-type cdylib \
  --no-default-features --features embed
SRC=$WASM_TARGET_DIR/wasm32-unknown-unknown/embed/selftouch.wasm
SRC_SHA=$(sha256sum "$SRC" | cut -d' ' -f1)
BUILD=target/npm/build
mkdir -p "$BUILD"
if [ -f "$BUILD/selftouch_solver_bg.wasm" ] && [ "$(cat "$BUILD/.source-sha256" 2>/dev/null)" = "$SRC_SHA" ]; then
  echo "build-embed: $BUILD is up to date with $SRC"
else
  rm -f "$BUILD"/selftouch_solver*
  "$WB" --target web --out-name selftouch_solver --out-dir "$BUILD" "$SRC"
  wasm_opt_oz "$BUILD/selftouch_solver_bg.wasm" --strip-producers --strip-target-features
  echo "$SRC_SHA" > "$BUILD/.source-sha256"
fi

PKG=target/npm/selftouch-solver
rm -rf "$PKG"
mkdir -p "$PKG"
cp "$BUILD/selftouch_solver.js" "$BUILD/selftouch_solver.d.ts" "$BUILD/selftouch_solver_bg.wasm" "$PKG/"
cp www/embed/package/index.js www/embed/package/index.d.ts www/embed/package/worker.js www/embed/package/README.md "$PKG/"
VERSION=$(awk -F'"' '/^version = / { print $2; exit }' Cargo.toml)
node -e '
  const [version, out] = process.argv.slice(1);
  const pkg = {
    name: "selftouch-solver",
    version,
    description: "Self-contact retargeting (Delahaye, Herbelin & Boulic) for your own avatar in three.js or Babylon: the selftouch solver as wasm, with a Web Worker host",
    license: "MIT OR Apache-2.0",
    type: "module",
    main: "./index.js",
    types: "./index.d.ts",
    exports: {
      ".": { types: "./index.d.ts", default: "./index.js" },
      "./worker": "./worker.js",
      "./wasm": "./selftouch_solver_bg.wasm",
      "./package.json": "./package.json",
    },
    files: ["index.js", "index.d.ts", "worker.js", "selftouch_solver.js", "selftouch_solver.d.ts", "selftouch_solver_bg.wasm", "README.md"],
    sideEffects: false,
    keywords: ["retargeting", "avatar", "vrm", "three.js", "babylonjs", "webassembly", "motion-capture"],
  };
  require("fs").writeFileSync(out, JSON.stringify(pkg, null, 2) + "\n");
' "$VERSION" "$PKG/package.json"
(cd "$PKG" && npm pack --dry-run --json > ../pack.json 2>/dev/null) ||
  { echo "build-embed: npm pack --dry-run failed" >&2; exit 1; }

# The example page's copy (served with www/): the package, three and
# three-vrm (module builds only), the project's avatars and default take.
EX=www/pkg/embed
rm -rf "$EX"
mkdir -p "$EX/vendor/three/build" "$EX/vendor/three/examples/jsm/loaders" "$EX/vendor/three/examples/jsm/utils" \
  "$EX/vendor/three-vrm" "$EX/assets/avatars" "$EX/assets/takes"
cp -r "$PKG" "$EX/selftouch-solver"
cp node_modules/three/build/three.module.js node_modules/three/build/three.core.js "$EX/vendor/three/build/"
cp node_modules/three/examples/jsm/loaders/GLTFLoader.js "$EX/vendor/three/examples/jsm/loaders/"
cp node_modules/three/examples/jsm/utils/BufferGeometryUtils.js node_modules/three/examples/jsm/utils/SkeletonUtils.js "$EX/vendor/three/examples/jsm/utils/"
cp node_modules/@pixiv/three-vrm/lib/three-vrm.module.js "$EX/vendor/three-vrm/"
cp assets/avatars/*.glb "$EX/assets/avatars/"
cp assets/takes/hand_on_belly.bvh "$EX/assets/takes/"

RAW=$(stat -c %s "$PKG/selftouch_solver_bg.wasm")
GZ=$(gzip -9 -c "$PKG/selftouch_solver_bg.wasm" | wc -c)
TGZ=$(node -e 'const p = require("./target/npm/pack.json")[0]; console.log(`${p.filename} ${p.size} bytes packed, ${p.unpackedSize} unpacked, ${p.entryCount} files`)')
echo "build-embed: $PKG/selftouch_solver_bg.wasm $RAW bytes, $GZ bytes gzip -9; npm pack: $TGZ"
