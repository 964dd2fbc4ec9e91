#!/usr/bin/env bash
# Runs every check CI runs: formatting, clippy with warnings denied, all native tests, the wasm32
# build of the library. Installs what it needs when it is missing (the wasm32 target, scipy for the
# kriging oracle, the Node packages of package-lock.json).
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
step "cargo test"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --locked 2>&1 | tee "$log"
counts=$(awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } } END { print p + 0, f + 0 }' "$log")
passed=${counts% *}
failed=${counts#* }
step "wasm32 build of the library"
cargo build --lib --locked --target wasm32-unknown-unknown
step "all checks passed"
echo "tests: ${passed:-0} passed, ${failed:-0} failed"
