#!/usr/bin/env bash
# `npm run lint`: formatting and clippy (warnings are errors) on the default
# features and on the feature set the tests use (.ci/config.sh). Not part of
# `npm test`: the lints are kept clean before each commit, and their check
# builds would add minutes to every clean CI run.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source .ci/lib.sh
cargo fmt --all -- --check
cargo clippy --all-targets -- -D warnings
for set in "${TEST_FEATURE_SETS[@]}"; do
    cargo clippy --all-targets --features "$set" -- -D warnings
done
echo "lint: cargo fmt and clippy are clean"
