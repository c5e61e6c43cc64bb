# The one place that says what the scripts in .ci/ test and install.
# Sourced by .ci/lib.sh; plain bash assignments only.

# Feature sets that `cargo test` runs with, one array entry per run.
#   "default"      -> cargo test                      (the crate's default features)
#   "none"         -> cargo test --no-default-features
#   "all"          -> cargo test --all-features
#   anything else  -> cargo test --features "<entry>" (comma-separated list)
# Add an entry here when a feature with its own tests lands in Cargo.toml.
TEST_FEATURE_SETS=("default")

# The core library must keep building for the browser: this runs
#   cargo build --lib --target "$WASM_TARGET" "${WASM_BUILD_FLAGS[@]}"
# With feature `embed` (the solver-only wasm API of the npm package and
# `npm run bench:wasm`), so its bindings are checked too. It only proves the library compiles, so dependencies are built unoptimised
# here (measured on a clean build: 46 CPU-s instead of about 180 CPU-s with the
# opt-level = 2 that Cargo.toml's dev profile gives them). Drop the --config
# pair once a wasm build that is run (tests in a browser, the app) shares it.
WASM_TARGET="wasm32-unknown-unknown"
WASM_BUILD_FLAGS=(--no-default-features --features embed --config 'profile.dev.package."*".opt-level=0')

# Browser tests run (and Debian's chromium + chromium-driver are installed)
# only when this folder exists in the repository.
BROWSER_TEST_DIR="tests/browser"

# Formatting and lints are reported in the summary but do not fail the run
# unless these are set to 1.
STRICT_FMT=0
STRICT_CLIPPY=0

# What `npm start` runs: the selftouch CLI with these arguments when none are
# given on the command line (empty for now: it prints its banner and usage;
# point it at the built-in demo once the CLI has one).
MAIN_DEFAULT_ARGS=(retarget -o target/hand_on_belly-ogre.glb)

# Where tools installed by the scripts are cached between runs.
SELFTOUCH_CACHE="${SELFTOUCH_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/selftouch}"
