#!/usr/bin/env bash
# The browser viewer: build it, serve it, test it.
#   scripts/web.sh build          wasm32 release build of the library, wasm-bindgen into www/pkg/, the CLI,
#                                 and the reference bodies www/models/{coarse,standard}.glb when missing or older
#                                 than the CLI
#   scripts/web.sh serve [PORT]   build, then serve www/ on http://127.0.0.1:PORT/ (default 8080; the URL is printed)
#   scripts/web.sh test           build, then the browser tests (headless Debian chromium via playwright-core);
#                                 screenshots in target/browser-artifacts/
#   scripts/web.sh perf           build, then the browser timings (prepare, pose, frame; coarse and standard,
#                                 WebGPU and WebGL2) into target/browser-artifacts/perf.json
# Installs what is missing: the wasm32 target, wasm-bindgen-cli 0.2.130, Debian chromium, the npm packages.
set -euo pipefail
cd "$(dirname "$0")/.."

WASM_BINDGEN_VERSION=0.2.130
step() { printf '\n== %s\n' "$*" >&2; }

ensure_tools() {
    if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
        step "installing the wasm32-unknown-unknown target"
        rustup target add wasm32-unknown-unknown
    fi
    export PATH="$HOME/.cargo/bin:$PATH"
    if [ "$(wasm-bindgen --version 2>/dev/null || true)" != "wasm-bindgen $WASM_BINDGEN_VERSION" ]; then
        step "installing wasm-bindgen-cli $WASM_BINDGEN_VERSION (a few minutes)"
        # No --locked: its lockfile names a crate version the registry here lacks.
        cargo install wasm-bindgen-cli --version "$WASM_BINDGEN_VERSION"
    fi
}

ensure_browser() {
    if [ ! -x /usr/bin/chromium ]; then
        step "installing Debian chromium"
        if ! DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; then
            apt-get update
            DEBIAN_FRONTEND=noninteractive apt-get install -y chromium
        fi
    fi
    if ! node -e "import('playwright-core').then(() => process.exit(0), () => process.exit(1))" 2>/dev/null; then
        step "installing Node packages (package-lock.json)"
        npm ci --no-audit --no-fund
    fi
}

build() {
    ensure_tools
    step "wasm32 release build of the library"
    cargo build --release --lib --locked --target wasm32-unknown-unknown
    step "wasm-bindgen into www/pkg/"
    wasm-bindgen --target web --no-typescript --out-dir www/pkg \
        target/wasm32-unknown-unknown/release/repose.wasm
    step "the CLI"
    cargo build --release --locked --bin repose
    mkdir -p www/models
    for level in coarse standard; do
        out=www/models/$level.glb
        if [ ! -f "$out" ] || [ target/release/repose -nt "$out" ]; then
            if [ -z "${anny_ready:-}" ]; then
                step "the Anny source data of the reference body (scripts/fetch-anny.sh; cached)"
                scripts/fetch-anny.sh >/dev/null
                anny_ready=1
            fi
            step "reference body, $level level -> $out"
            target/release/repose body --level "$level" -o "$out.tmp.glb"
            mv "$out.tmp.glb" "$out"
        fi
    done
    ls -l www/pkg/repose_bg.wasm www/models/*.glb >&2
}

cmd=${1:-build}
shift || true
case "$cmd" in
    build)
        build
        ;;
    serve)
        build
        step "serving www/"
        exec node scripts/serve.mjs "${1:-8080}" www
        ;;
    test)
        build
        ensure_browser
        step "browser tests (headless chromium, coarse body)"
        node --test --test-concurrency=1 tests/browser/viewer.test.mjs
        ;;
    perf)
        build
        ensure_browser
        step "browser timings"
        node tests/browser/perf.mjs "$@"
        ;;
    *)
        echo "usage: scripts/web.sh build | serve [PORT] | test | perf" >&2
        exit 2
        ;;
esac
