#!/usr/bin/env bash
# The main job (`npm start`): builds the selftouch CLI and runs it, with the
# arguments given (`npm start -- ARGS`) or else MAIN_DEFAULT_ARGS from
# .ci/config.sh. When the browser app lands, this is where it is built and
# served.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source .ci/lib.sh

# Set-up the main job will need once the browser app exists (each step is
# skipped when already done). Chromium is only for tests, so not here.
ensure_wasm_target
ensure_wasm_bindgen
ensure_node_modules

if [ "$#" -gt 0 ]; then args=("$@"); else args=("${MAIN_DEFAULT_ARGS[@]}"); fi
say "building and running: selftouch ${args[*]}"
cargo build --bin selftouch
exec cargo run --quiet --bin selftouch -- "${args[@]}"
