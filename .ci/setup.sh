#!/usr/bin/env bash
# Installs what building and testing selftouch needs; safe to run again (each
# step checks first and is skipped when already done). `npm run setup` runs it;
# .ci/test.sh and .ci/main.sh run the steps they need themselves.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source .ci/lib.sh

ensure_wasm_target
ensure_wasm_bindgen
ensure_node_modules
ensure_chromium
report_shared_data
say "setup: done"
