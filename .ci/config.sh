# The one place that says what the scripts in .ci/ test and install.
# Sourced by .ci/lib.sh; plain bash assignments only.

# Feature sets that `cargo test` runs with, one array entry per run.
#   "default"      -> cargo test                      (the crate's default features)
#   "none"         -> cargo test --no-default-features
#   "all"          -> cargo test --all-features
#   anything else  -> cargo test --features "<entry>" (comma-separated list)
# Add an entry here when a feature with its own tests lands in Cargo.toml.
# One run with `render` (wgpu renderer, its unit tests and the native golden
# image) and `server` (relay and VMC loopback tests) covers the default set's
# tests too, and compiles the crate once instead of three times (about 12
# minutes saved on the 2-core CI machine); `selftouch serve` for the browser
# tests is then built with the same features, sharing the build.
TEST_FEATURE_SETS=("render,server")
# The feature set of the `selftouch` binary the browser tests serve the page with.
SERVE_FEATURES="render,server"

# The browser target; the solver-only wasm (feature `embed`) is built for it
# as the npm package by www/scripts/build-embed.sh, the page by build-web.sh.
WASM_TARGET="wasm32-unknown-unknown"

# Browser tests run (and Debian's chromium + chromium-driver are installed)
# only when this folder exists in the repository.
BROWSER_TEST_DIR="tests/browser"

# Formatting and lints are reported in the summary but do not fail the run
# unless these are set to 1.
STRICT_FMT=0
STRICT_CLIPPY=0

# What `npm start` runs when no arguments are given (`npm start -- ARGS`
# replaces them): serve the browser app, built first, on 127.0.0.1:8080.
# Any other subcommand (`npm start -- retarget -o out.glb`) runs the CLI
# without building the page. See .ci/main.sh.
MAIN_DEFAULT_ARGS=(serve --bind 127.0.0.1 --port 8080)

# Where tools installed by the scripts are cached between runs.
SELFTOUCH_CACHE="${SELFTOUCH_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/selftouch}"
