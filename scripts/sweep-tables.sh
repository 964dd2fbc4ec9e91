#!/usr/bin/env bash
# The quality tables of the positioner on the standard reference body (the positioning paper's
# Table I and the ranges the positioner issue asks for). For every sweep: one table comparing the
# modes (plain kriging, rotation-aware blend, stepped, stepped + untangled: inverted hexes / min
# scaled Jacobian over the elements the motion deforms), then the full Table I of plain kriging and of
# the stepped + untangled pose, one try (`--tries 1`: the tries in more steps that `--untangle`
# makes by default where hexes stay bad would multiply the cost past each motion's limit, and
# examples/motion_limits measures them). Prints Markdown. Run after scripts/fetch-anny.sh; builds and caches
# the body on first use. Takes a while: the stepped modes solve the region again at every step.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/repose
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
modes=("" "--rotation-aware" "--stepped 10" "--stepped 10 --untangle --tries 1")
names=("plain" "rotation-aware" "stepped 10 deg" "stepped 10 deg + untangled, one try")
full() {
    echo
    echo "\`repose sweep --motion $1 --from $2 --to $3 --step $4 $5\`"
    echo
    echo "| angle | warpage max | aspect max | Jacobian min | time step min (ms) | skew max | inverted | scaled J min |"
    echo "|---|---|---|---|---|---|---|---|"
    awk 'NR > 2 && $1 ~ /^[0-9-]/ { printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8 }' "$6"
}
table() {
    local motion=$1 from=$2 to=$3 step=$4
    for k in "${!modes[@]}"; do
        # shellcheck disable=SC2086
        $bin sweep --motion "$motion" --from "$from" --to "$to" --step "$step" ${modes[$k]} >"$out/$k"
    done
    echo
    echo "**$motion**, $from to $to deg: inverted hexes / min scaled Jacobian of the deformed elements"
    echo
    echo "| angle | ${names[0]} | ${names[1]} | ${names[2]} | ${names[3]} |"
    echo "|---|---|---|---|---|"
    paste "$out/0" "$out/1" "$out/2" "$out/3" |
        awk 'NR > 2 && $1 ~ /^[0-9-]/ { printf "| %s | %s / %s | %s / %s | %s / %s | %s / %s |\n", $1, $7, $8, $15, $16, $23, $24, $31, $32 }'
    full "$motion" "$from" "$to" "$step" "" "$out/0"
    full "$motion" "$from" "$to" "$step" "--stepped 10 --untangle --tries 1" "$out/3"
}
table knee_r.flexion 0 40 10
table knee_r.flexion 0 130 10
table hip_r.flexion 0 120 20
table shoulder_r.abduction 0 150 30
table elbow_r.flexion 0 140 20
table neck.axial_rotation 0 70 10
