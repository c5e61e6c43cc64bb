# Sourced by build-web.sh, build-embed.sh and .ci/bench-wasm.sh (from the
# repository root): the tools every wasm build here needs, set up once and
# idempotently.
#
#   wasm_tools_setup NAME [PATH...]
#     - the wasm32-unknown-unknown rustup target;
#     - wasm-bindgen-cli at exactly Cargo.lock's wasm-bindgen version, in
#       ${SELFTOUCH_CACHE:-~/.cache/selftouch}/wasm-bindgen-<v> (one installer
#       at a time: a flock, because concurrent builds share that root);
#     - node_modules (npm install) when wasm-opt or any PATH is missing.
#     Sets WB (the wasm-bindgen binary) and WASM_OPT (npm binaryen's wasm-opt;
#     Debian's binaryen 108 produces modules that fail to load). NAME prefixes
#     the messages.
#     Exports CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS with
#     `-C target-feature=+simd128` added (wasm SIMD, so glam's Vec3A, Vec4,
#     Quat, Mat4 and Affine3A use its simd128 paths, as native uses SSE2).
#     Only wasm32 builds see it: native builds and build scripts do not, and
#     the top level has no .cargo/config.toml. A RUSTFLAGS set in the
#     environment overrides it (cargo's rule), so don't set one.
#     Exports CARGO_TARGET_DIR=$WASM_TARGET_DIR (target/wasm, or
#     SELFTOUCH_WASM_TARGET_DIR): the wasm builds have a cargo build directory
#     of their own, so they do not wait on the native builds' lock and
#     `npm test` runs them while the Rust tests run. Call native cargo
#     commands (e.g. `cargo run --bin selftouch`) with `env -u
#     CARGO_TARGET_DIR` or before sourcing this file.
#   wasm_opt_oz IN.wasm [FLAG...]
#     wasm-opt -Oz in place with the wasm features rustc's wasm32 target emits
#     (with +simd128 above), plus FLAGs (e.g. --strip-producers).

wasm_tools_setup() {
  local name=$1
  shift
  case " ${CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS:-} " in
    *" target-feature=+simd128 "*) ;;
    *) export CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS="${CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS:+$CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS }-C target-feature=+simd128" ;;
  esac
  WASM_TARGET_DIR="${SELFTOUCH_WASM_TARGET_DIR:-$(pwd)/target/wasm}"
  export CARGO_TARGET_DIR="$WASM_TARGET_DIR"
  if [ -n "${RUSTFLAGS:-}" ]; then
    echo "$name: RUSTFLAGS is set, so cargo ignores the wasm32 flags (-C target-feature=+simd128)" >&2
  fi
  if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    rustup target add wasm32-unknown-unknown
  fi
  local version
  version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
  if [ -z "$version" ]; then
    echo "$name: no wasm-bindgen in Cargo.lock (run: cargo generate-lockfile)" >&2
    return 1
  fi
  local cache="${SELFTOUCH_CACHE:-$HOME/.cache/selftouch}"
  local root="$cache/wasm-bindgen-$version"
  WB="$root/bin/wasm-bindgen"
  mkdir -p "$root"
  (
    flock 9
    if ! "$WB" --version 2>/dev/null | grep -q " $version\$"; then
      echo "$name: installing wasm-bindgen-cli $version into $root (about 2 minutes, once)" >&2
      # Not --locked: a locked webpki-roots version is missing from the registry.
      env -u CARGO_TARGET_DIR cargo install wasm-bindgen-cli --version "=$version" --root "$root"
    fi
  ) 9>"$cache/wasm-bindgen-$version.lock"
  WASM_OPT="$(pwd)/node_modules/.bin/wasm-opt"
  local missing=0 p
  [ -x "$WASM_OPT" ] || missing=1
  for p in "$@"; do
    [ -e "$p" ] || missing=1
  done
  if [ "$missing" = 1 ]; then
    npm install --no-audit --no-fund >&2
  fi
}

wasm_opt_oz() {
  local wasm=$1
  shift
  "$WASM_OPT" -Oz "$@" \
    --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
    --enable-mutable-globals --enable-reference-types --enable-multivalue \
    --enable-simd \
    "$wasm" -o "$wasm.opt"
  mv "$wasm.opt" "$wasm"
}
