#!/usr/bin/env bash
# The main job (`npm start`): builds the browser app and serves it.
#
#   npm start                      set-up (wasm target, wasm-bindgen-cli, node_modules),
#                                  www/pkg (npm run build:web: skipped when up to date),
#                                  `selftouch serve` (feature server), then serves www/
#                                  on http://127.0.0.1:8080/ with the default avatar
#                                  (ogre) and take (hand_on_belly); Ctrl-C stops it.
#   npm start -- serve --port 9000 the same with other `serve` options
#   npm start -- retarget ...      any other CLI subcommand: built and run as is
#                                  (no wasm build), e.g.
#                                  npm start -- retarget -o target/hand_on_belly-ogre.glb
#
# Defaults are MAIN_DEFAULT_ARGS in .ci/config.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source .ci/lib.sh

if [ "$#" -gt 0 ]; then args=("$@"); else args=("${MAIN_DEFAULT_ARGS[@]}"); fi

# One feature set for every use of the binary (the same as .ci/test.sh
# builds), so switching between serving and the CLI never rebuilds it.
build_cli() {
    say "building the selftouch CLI (cargo build --features $SERVE_FEATURES --bin selftouch)"
    cargo build --features "$SERVE_FEATURES" --bin selftouch
}

if [ "${args[0]}" = serve ]; then
    # Set-up the page's build needs (each step is skipped when already done).
    ensure_wasm_target
    ensure_wasm_bindgen
    ensure_node_modules
    # The page (wasm, its own build directory target/wasm) and the CLI
    # (native) build side by side.
    say "building the page (npm run build:web; skipped when www/pkg is up to date) and the CLI"
    bash www/scripts/build-web.sh &
    web=$!
    cli_rc=0
    build_cli || cli_rc=$?
    web_rc=0
    wait "$web" || web_rc=$?
    [ "$web_rc" -eq 0 ] || { warn "building the page failed (exit $web_rc)"; exit "$web_rc"; }
    [ "$cli_rc" -eq 0 ] || exit "$cli_rc"
    say "serving www/ (default avatar: ogre, take: hand_on_belly); open the URL below, Ctrl-C stops"
else
    build_cli
fi
say "running: selftouch ${args[*]}"
exec cargo run --quiet --features "$SERVE_FEATURES" --bin selftouch -- "${args[@]}"
