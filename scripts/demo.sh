#!/usr/bin/env bash
# The main job on the embedded default model: fetch the Anny data (once), build the standard reference
# body (once, cached), describe it, pose the right knee to 40 deg with soft-tissue smoothing, and
# report the quality as the positioning paper's Table I. Output goes to ./out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/fetch-anny.sh >/dev/null
cargo build --release --quiet
bin=target/release/repose
mkdir -p out
$bin body --level standard -o out/body.glb
$bin info out/body.glb
$bin pose --set knee_r.flexion=40 -o out/knee40.glb
$bin pose --set knee_r.flexion=40 -o out/knee40.k
$bin sweep --motion knee_r.flexion --from 0 --to 40 --step 10
echo "out/body.glb and out/knee40.glb open in any glTF viewer; out/knee40.k is the *NODE include of the posed body"
