#!/usr/bin/env bash
# The main job, until the reference body exists: the VIVA+ shoe deck from ../shared/data converted to
# FE-glTF, described, judged for quality, and written back as a deck. Output goes to ./out/.
set -euo pipefail
cd "$(dirname "$0")/.."
deck=${1:-../shared/data/vivaplus/vivaplus-shoes-standing.k}
cargo build --release --quiet
bin=target/release/repose
mkdir -p out
$bin convert "$deck" -o out/model.glb
$bin info out/model.glb
$bin quality out/model.glb
$bin convert out/model.glb -o out/model.k
echo "open out/model.glb in any glTF viewer; out/model.k is the same model as one deck"
