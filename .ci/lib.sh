# Shared helpers for .ci/setup.sh, .ci/test.sh and .ci/main.sh.
# Source it from a script that has already run `cd` to the repository root.
# Every ensure_* function is idempotent: it checks first and returns quickly
# when there is nothing to do, so the scripts can call them on every run.

# shellcheck source=.ci/config.sh
source "$(dirname "${BASH_SOURCE[0]}")/config.sh"

say() { printf '[selftouch] %s\n' "$*"; }
warn() { printf '[selftouch] warning: %s\n' "$*" >&2; }

# Runs a command as root: directly when we are root, else through sudo.
as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"
    elif command -v sudo >/dev/null 2>&1; then sudo "$@"
    else warn "not root and no sudo: cannot run $*"; return 1
    fi
}

# The rustc target for the browser build (rustup target add, once).
ensure_wasm_target() {
    local sysroot
    sysroot="$(rustc --print sysroot)"
    if [ -d "$sysroot/lib/rustlib/$WASM_TARGET" ]; then
        say "rust target $WASM_TARGET: already installed"
        return 0
    fi
    if ! command -v rustup >/dev/null 2>&1; then
        warn "rust target $WASM_TARGET is missing and rustup is not on PATH"
        return 1
    fi
    say "rust target $WASM_TARGET: installing (rustup target add)"
    rustup target add "$WASM_TARGET"
}

# Version of the `wasm-bindgen` crate pinned in Cargo.lock (empty when absent).
wasm_bindgen_lock_version() {
    [ -f Cargo.lock ] || return 0
    awk '
        /^\[\[package\]\]/ { in_pkg = 0 }
        /^name = "wasm-bindgen"$/ { in_pkg = 1; next }
        in_pkg && /^version = / { gsub(/"/, "", $3); print $3; exit }
    ' Cargo.lock
}

# wasm-bindgen-cli at exactly Cargo.lock's wasm-bindgen version, in a cached
# root; its bin/ is put on PATH and WASM_BINDGEN_BIN_DIR names it (for
# CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=$WASM_BINDGEN_BIN_DIR/wasm-bindgen-test-runner).
ensure_wasm_bindgen() {
    local ver root
    ver="$(wasm_bindgen_lock_version)"
    if [ -z "$ver" ]; then
        say "wasm-bindgen-cli: skipped (Cargo.lock has no wasm-bindgen package yet)"
        return 0
    fi
    root="$SELFTOUCH_CACHE/wasm-bindgen-$ver"
    export WASM_BINDGEN_BIN_DIR="$root/bin"
    export PATH="$root/bin:$PATH"
    if [ -x "$root/bin/wasm-bindgen" ] &&
        [ "$("$root/bin/wasm-bindgen" --version 2>/dev/null)" = "wasm-bindgen $ver" ]; then
        say "wasm-bindgen-cli $ver: already installed in $root"
        return 0
    fi
    say "wasm-bindgen-cli $ver: installing into $root (takes about 2 minutes)"
    # No --locked: a locked dependency of wasm-bindgen-cli is missing from the
    # registry here. CARGO_TARGET_DIR is dropped so the install builds in its
    # own temporary folder, not in the project's target.
    env -u CARGO_TARGET_DIR cargo install wasm-bindgen-cli --version "=$ver" --root "$root"
}

# node_modules as package-lock.json says (npm ci), skipped when the stamp left
# by the last npm ci matches the lock file and Node version.
ensure_node_modules() {
    if [ ! -f package-lock.json ]; then
        say "npm ci: skipped (no package-lock.json)"
        return 0
    fi
    local want stamp=node_modules/.selftouch-npm-ci.stamp
    want="$( { cat package-lock.json; node --version; } | sha256sum | cut -d' ' -f1)"
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
        say "npm ci: node_modules already matches package-lock.json"
        return 0
    fi
    say "npm ci: installing node_modules from package-lock.json"
    # playwright-core downloads no browser, but make sure nothing tries.
    PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund || return 1
    printf '%s\n' "$want" >"$stamp"
}

# Debian's chromium and chromium-driver, only when the repository has browser
# tests (the folder $BROWSER_TEST_DIR).
ensure_chromium() {
    if [ ! -d "$BROWSER_TEST_DIR" ]; then
        say "chromium: skipped (no $BROWSER_TEST_DIR/ yet)"
        return 0
    fi
    if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then
        say "chromium: already installed ($(/usr/bin/chromium --version 2>/dev/null || echo '?'))"
        return 0
    fi
    say "chromium: installing Debian's chromium and chromium-driver"
    export DEBIAN_FRONTEND=noninteractive
    # Try with the package lists the machine has; refresh them once if that fails.
    if ! as_root apt-get -o DPkg::Lock::Timeout=600 install -y chromium chromium-driver; then
        say "chromium: refreshing package lists (apt-get update) and retrying"
        as_root apt-get -o DPkg::Lock::Timeout=600 update
        as_root apt-get -o DPkg::Lock::Timeout=600 install -y chromium chromium-driver
    fi
}

# Debian's software Vulkan (lavapipe) for the renderer's native golden-image
# test: wgpu finds it as a CPU adapter on a machine without a GPU.
ensure_software_vulkan() {
    if dpkg -s mesa-vulkan-drivers libvulkan1 >/dev/null 2>&1; then
        say "software vulkan: already installed (mesa-vulkan-drivers, libvulkan1)"
        return 0
    fi
    say "software vulkan: installing Debian's mesa-vulkan-drivers and libvulkan1"
    export DEBIAN_FRONTEND=noninteractive
    if ! as_root apt-get -o DPkg::Lock::Timeout=600 install -y mesa-vulkan-drivers libvulkan1; then
        as_root apt-get -o DPkg::Lock::Timeout=600 update
        as_root apt-get -o DPkg::Lock::Timeout=600 install -y mesa-vulkan-drivers libvulkan1
    fi
}

# Where the shared conformance data is expected (see selftouch::shared_data_dir).
report_shared_data() {
    if [ -d ../shared/data ]; then
        say "shared data: found at $(cd ../shared/data && pwd)"
    else
        say "shared data: ../shared/data not found beside the repository; tests that need it will skip"
    fi
}
