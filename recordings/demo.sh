#!/usr/bin/env bash
# make demo: the main job on the built-in sample recordings (generated on first use,
# deterministically, into reports/.cache), leaving a report under reports/demo/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cli=.venv/bin/biotac-calib
export BIOTAC_CALIB_CACHE="${BIOTAC_CALIB_CACHE:-$PWD/reports/.cache}"
probe="$(.venv/bin/python -c 'from biotac_calib.sim.builtin import sample_recording; print(sample_recording("probe"))')"
echo "== the built-in probe session =="
"$cli" inspect "$probe"
echo
echo "== calibration: temperature (cold start) + contact exponent (probe session) =="
"$cli" report -o reports/demo
echo
echo "open reports/demo/report.html (calibration: reports/demo/calibration.yaml)"
