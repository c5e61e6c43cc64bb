#!/usr/bin/env bash
# Every test (`npm test`, and CI through .ci/run): set-up, cargo test for each
# feature set in .ci/config.sh with the wasm builds (npm package, page) running
# beside it, and the browser tests once tests/browser/ exists. Every step runs even when an
# earlier one failed; the summary at the end lists each step, and the script
# exits non-zero if any required step failed.
#
# Environment knobs: SELFTOUCH_CLIPPY=1 adds the (informational) clippy run
# that `npm run lint` does.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source .ci/lib.sh

LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/selftouch-test.XXXXXX")"
trap 'rm -rf "$LOG_DIR"' EXIT
RESULTS=()   # one "status|seconds|name" per step
FAILED=0
N_PASSED=0 N_FAILED=0 N_SKIPPED=0

# step required|info NAME COMMAND...: runs COMMAND with its output shown and
# kept for counting; records status and time. An "info" step never fails the run.
step() {
    local kind=$1 name=$2 start rc status log
    shift 2
    log="$LOG_DIR/step-${#RESULTS[@]}.log"
    printf '\n==== %s\n' "$name"
    start=$(date +%s)
    # Runs in this shell (not a pipe's subshell) so set-up steps can export
    # PATH. The tee's pid is taken from `exec`: after `CMD > >(tee)` with an
    # external CMD, `$!` can still be the last background job (the wasm
    # builds), and waiting on it would hold this step until they end.
    local fd tee_pid
    exec {fd}> >(tee "$log")
    tee_pid=$!
    "$@" >&"$fd" 2>&1
    rc=$?
    exec {fd}>&-
    wait "$tee_pid" 2>/dev/null || true   # let tee finish writing
    if [ "$rc" -eq 0 ]; then status=ok
    elif [ "$kind" = info ]; then status=warn
    else status=FAIL; FAILED=1
    fi
    RESULTS+=("$status|$(($(date +%s) - start))|$name")
    count_tests "$log"
    return 0
}

skip_step() { RESULTS+=("skip|0|$1 ($2)"); printf '\n==== %s: skipped (%s)\n' "$1" "$2"; }

# Background steps: `bg_steps NAME CMD [NAME CMD ...]` runs each CMD (a
# string for bash -c) in turn in the background, keeping its output, exit
# status and time under $LOG_DIR/bg-*; `bg_collect` waits for them, shows
# each one's output and records it as a required step. The wasm builds run
# this way while the Rust tests run: they have a cargo build directory of
# their own (target/wasm, see www/scripts/wasm-tools.sh), so neither waits on
# the other's lock, and the two cores stay busy through the serial parts of
# each (link-time optimisation, single-threaded tests).
BG_NAMES=()
BG_PID=
bg_steps() {
    local i=0 args=("$@")
    while [ "$i" -lt "${#args[@]}" ]; do
        BG_NAMES+=("${args[$i]}")
        i=$((i + 2))
    done
    (
        local k=0 n=0 start rc
        while [ "$k" -lt "${#args[@]}" ]; do
            start=$(date +%s)
            bash -c "${args[$((k + 1))]}" > "$LOG_DIR/bg-$n.log" 2>&1
            rc=$?
            echo "$rc $(($(date +%s) - start))" > "$LOG_DIR/bg-$n.status"
            [ "$rc" -eq 0 ] || break
            k=$((k + 2)); n=$((n + 1))
        done
    ) &
    BG_PID=$!
}
bg_collect() {
    local n=0 name rc secs status
    [ -n "$BG_PID" ] && wait "$BG_PID" 2>/dev/null
    for name in "${BG_NAMES[@]}"; do
        printf '\n==== %s (ran in the background)\n' "$name"
        if [ -f "$LOG_DIR/bg-$n.status" ]; then
            cat "$LOG_DIR/bg-$n.log"
            read -r rc secs < "$LOG_DIR/bg-$n.status"
            if [ "$rc" -eq 0 ]; then status=ok; else status=FAIL; FAILED=1; fi
            RESULTS+=("$status|$secs|$name (background)")
            count_tests "$LOG_DIR/bg-$n.log"
        else
            printf 'not run: an earlier background step failed\n'
            RESULTS+=("FAIL|0|$name (not run)")
            FAILED=1
        fi
        n=$((n + 1))
    done
    BG_NAMES=()
    BG_PID=
}

# Adds the test counts that cargo test and node --test print to the totals.
count_tests() {
    local p f s
    read -r p f s < <(awk '
        /^test result: / {
            for (i = 1; i <= NF; i++) {
                if ($(i+1) ~ /^passed;?$/) p += $i
                if ($(i+1) ~ /^failed;?$/) f += $i
                if ($(i+1) ~ /^ignored;?$/) s += $i
            }
        }
        /^# pass [0-9]+$/ { p += $3 }
        /^# fail [0-9]+$/ { f += $3 }
        /^# (skipped|todo) [0-9]+$/ { s += $3 }
        END { print p + 0, f + 0, s + 0 }
    ' "$1")
    N_PASSED=$((N_PASSED + p)); N_FAILED=$((N_FAILED + f)); N_SKIPPED=$((N_SKIPPED + s))
}

feature_flags() {
    case "$1" in
        default) ;;
        none) echo "--no-default-features" ;;
        all) echo "--all-features" ;;
        *) echo "--features $1" ;;
    esac
}

report_shared_data

# ---- set-up (idempotent: each is skipped quickly when already done)
step required "setup: rust target $WASM_TARGET" ensure_wasm_target
step required "setup: wasm-bindgen-cli" ensure_wasm_bindgen
step required "setup: npm ci" ensure_node_modules
step required "setup: chromium" ensure_chromium
step required "setup: software vulkan" ensure_software_vulkan

# ---- the wasm builds, started now, collected before the browser tests:
# the solver-only wasm (feature embed) as the npm package
# target/npm/selftouch-solver/ (profile `embed`, wasm-bindgen, wasm-opt;
# prints its gzip size) and the check of its typed API (the package's
# browser test, tests/browser/embed.test.mjs, loads it); then the page's
# wasm in www/pkg (release, LTO; build-web.sh skips what is up to date) and
# the check of its TypeScript API.
bg_steps \
    "npm package selftouch-solver (npm run build:embed)" "bash www/scripts/build-embed.sh" \
    "TypeScript check of the package API (npm run check:types:embed)" "npx --no-install tsc --noEmit -p www/embed/tsconfig.json" \
    "build www/pkg (npm run build:web)" "bash www/scripts/build-web.sh" \
    "TypeScript check of the wasm API (npm run check:types)" "npx --no-install tsc --noEmit -p www/tsconfig.json"

# ---- Rust tests, once per feature set
# CI=1: the native golden image test (feature render) fails instead of
# skipping when wgpu finds no software Vulkan adapter. Relay and VMC tests
# (feature server) use loopback (127.0.0.1) only, each bounded in time.
XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"; chmod 700 "$XDG_RUNTIME_DIR"; export XDG_RUNTIME_DIR
for set in "${TEST_FEATURE_SETS[@]}"; do
    # shellcheck disable=SC2046
    # --show-output: the reason a data test printed when it skipped stays visible.
    step required "cargo test (features: $set)" env CI=1 cargo test $(feature_flags "$set") -- --show-output
done
if [ -d benches ]; then
    step required "benches compile (cargo test --benches --no-run)" cargo test $(feature_flags "${TEST_FEATURE_SETS[0]}") --benches --no-run
fi

# ---- the wasm builds started above
bg_collect

# ---- BROWSER TESTS: run when tests/browser/ exists (see BROWSER_TEST_DIR).
# Tests there use playwright-core (node_modules) with executablePath
# '/usr/bin/chromium'; the wasm-bindgen runner is in $WASM_BINDGEN_BIN_DIR.
if [ -d "$BROWSER_TEST_DIR" ]; then
    # What the browser tests need: the page's wasm in www/pkg (collected
    # above) and `selftouch serve` (feature server; the tests fall back to a
    # node static server when the binary cannot serve). Screenshots of
    # failing tests are kept in target/browser-artifacts/.
    # `cargo test --no-run` leaves target/debug/selftouch as the test step
    # built it (with the dev-dependencies' features, e.g. gltf/extensions); a
    # `cargo build` here would compile gltf and this crate a second time with
    # the plain features (about 3 minutes on a clean 2-core machine).
    # shellcheck disable=SC2046
    step required "selftouch serve (target/debug/selftouch from cargo test --no-run)" \
        cargo test $(feature_flags "$SERVE_FEATURES") --no-run
    # Two test files at a time: most of their time is spent waiting on
    # pages playing takes in real time, not on the CPU, and every server
    # they start listens on a port of its own (port 0).
    step required "browser tests (node --test --test-concurrency=2 $BROWSER_TEST_DIR/)" \
        node --test --test-concurrency=2 "$BROWSER_TEST_DIR/"
else
    skip_step "browser tests" "no $BROWSER_TEST_DIR/ yet"
fi

# ---- style, reported but not fatal unless STRICT_* in .ci/config.sh
if cargo fmt --version >/dev/null 2>&1; then
    kind=info; [ "$STRICT_FMT" = 1 ] && kind=required
    step "$kind" "cargo fmt --check" cargo fmt --all -- --check
else
    skip_step "cargo fmt --check" "rustfmt not installed"
fi
# clippy is not a test: `npm run lint` (.ci/lint.sh) runs it; on a clean
# 2-core machine it adds a check build of every dependency (minutes).
if [ "${SELFTOUCH_CLIPPY:-0}" = 1 ]; then
    kind=info; [ "$STRICT_CLIPPY" = 1 ] && kind=required
    step "$kind" "cargo clippy --all-targets" cargo clippy --all-targets -- -D warnings
fi

# ---- summary
printf '\n==== summary\n'
for r in "${RESULTS[@]}"; do
    IFS='|' read -r status secs name <<<"$r"
    printf '  %-5s %5ss  %s\n' "$status" "$secs" "$name"
done
case " ${RESULTS[*]} " in
    *" warn|"*) printf '  (warn: an informational check found something; it does not fail the run)\n' ;;
esac
# Tests that skipped print a line starting "skipped: <reason>" (see README).
skips="$(grep -h '^skipped: ' "$LOG_DIR"/*.log 2>/dev/null | sort | uniq -c)"
[ -z "$skips" ] || printf 'tests that skipped (count, reason):\n%s\n' "$skips"
if [ "$FAILED" -ne 0 ]; then
    printf 'RESULT: FAILED (a required step above is marked FAIL)\n'
else
    printf 'RESULT: all required steps passed\n'
fi
printf 'tests: %d passed, %d failed, %d skipped\n' "$N_PASSED" "$N_FAILED" "$N_SKIPPED"
exit "$FAILED"
