#!/usr/bin/env bash
# Runs every check CI runs: formatting, clippy with warnings denied, all native tests, the wasm32
# build of the library and the browser tests of the viewer (headless Debian Chromium). Installs what
# it needs when it is missing (the wasm32 target, scipy for the kriging oracle, the Node packages of
# package-lock.json; scripts/web.sh installs wasm-bindgen-cli 0.2.130 and Debian chromium).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
    step "installing the wasm32-unknown-unknown target"
    rustup target add wasm32-unknown-unknown
fi
if ! python3 -c 'import scipy' >/dev/null 2>&1; then
    step "installing scipy (the independent kriging implementation the tests compare with)"
    python3 -m pip install --quiet scipy
fi
if [ -f package-lock.json ] && ! npm ls --depth=0 >/dev/null 2>&1; then
    step "installing Node packages (package-lock.json)"
    npm ci --no-audit --no-fund
fi

step "cargo fmt --check"
cargo fmt --all -- --check
step "cargo clippy (warnings denied)"
cargo clippy --all-targets --locked -- -D warnings
step "cargo clippy, wasm32 (the browser boundary and renderer; warnings denied)"
cargo clippy --lib --locked --target wasm32-unknown-unknown -- -D warnings
step "cargo test"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --locked 2>&1 | tee "$log"
counts=$(awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } } END { print p + 0, f + 0 }' "$log")
passed=${counts% *}
failed=${counts#* }
step "wasm32 build of the library"
cargo build --lib --locked --target wasm32-unknown-unknown
step "browser tests (scripts/web.sh test)"
blog=$(mktemp)
trap 'rm -f "$log" "$blog"' EXIT
scripts/web.sh test 2>&1 | tee "$blog"
bpassed=$(awk '/^# pass / { print $3 }' "$blog" | tail -1)
bfailed=$(awk '/^# fail / { print $3 }' "$blog" | tail -1)
step "all checks passed"
echo "tests: $(( ${passed:-0} + ${bpassed:-0} )) passed, $(( ${failed:-0} + ${bfailed:-0} )) failed (native ${passed:-0}, browser ${bpassed:-0})"
