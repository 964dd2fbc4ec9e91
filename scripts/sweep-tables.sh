#!/usr/bin/env bash
# The quality tables of the positioner on the standard reference body (the positioning paper's
# Table I and the ranges the positioner issue asks for), plain kriging and rotation-aware side by side.
# Prints Markdown. Run after scripts/fetch-anny.sh; builds and caches the body on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/repose
table() {
    local motion=$1 from=$2 to=$3 step=$4
    for mode in "" "--rotation-aware"; do
        echo
        echo "\`repose sweep --motion $motion --from $from --to $to --step $step $mode\`"
        echo
        echo "| angle | warpage max | aspect max | Jacobian min | time step min (ms) | skew max | inverted | scaled J min |"
        echo "|---|---|---|---|---|---|---|---|"
        $bin sweep --motion "$motion" --from "$from" --to "$to" --step "$step" $mode \
            | awk 'NR > 2 && $1 ~ /^[0-9-]/ { printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8 }'
    done
}
table knee_r.flexion 0 40 10
table knee_r.flexion 0 130 10
table hip_r.flexion 0 120 20
table shoulder_r.abduction 0 150 30
table elbow_r.flexion 0 140 20
table neck.axial_rotation 0 70 10
