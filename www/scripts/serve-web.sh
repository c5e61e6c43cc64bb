#!/usr/bin/env bash
# Serves www/ on http://127.0.0.1:8080 with `selftouch serve` (feature server).
set -euo pipefail
cd "$(dirname "$0")/../.."
exec cargo run --features server -- serve "$@"
