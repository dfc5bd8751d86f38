#!/usr/bin/env bash
# Generate the default synthetic recordings (make recordings). Deterministic: the same seed
# gives the same bytes, so these need not be committed (they are ~300 MB in total).
#   coldstart.bag  45-minute five-finger cold start (thesis 3.2.1), 150 MB
#   probe.bag      200-press ground-truth session (thesis 3.3), 82 MB; probe.mcap the same as ROS 2
#   grasp.bag      12 two-finger grasps, 6 MB
# Each comes with <stem>.rig.yaml and <stem>.truth.yaml (see docs/model.md).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cli="${BIOTAC_CALIB:-$here/../.venv/bin/biotac-calib}"
seed="${SEED:-0}"
"$cli" synth coldstart -o "$here/coldstart.bag" --seed "$seed" --minutes 45
"$cli" synth probe -o "$here/probe.bag" --seed "$seed" --presses 200
"$cli" synth probe -o "$here/probe.mcap" --seed "$seed" --presses 200
"$cli" synth grasp -o "$here/grasp.bag" --seed "$seed" --presses 12
ls -l "$here"
