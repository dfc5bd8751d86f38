#!/usr/bin/env bash
# make demo: the main job on the built-in sample recordings (generated on first use,
# deterministically, into reports/.cache), leaving a run folder under reports/ and
# reports/latest pointing to it; prints how long the report took.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cli=.venv/bin/biotac-calib
export BIOTAC_CALIB_CACHE="${BIOTAC_CALIB_CACHE:-$PWD/reports/.cache}"
echo "== the built-in sample recordings (made once, on first use) =="
t0=$(date +%s%N)
# one process; the samples still missing are made side by side (one lock each)
.venv/bin/python - <<'PY'
from concurrent.futures import ProcessPoolExecutor
from biotac_calib.sim.builtin import SAMPLE_KINDS, sample_paths, sample_recording
missing = [k for k in SAMPLE_KINDS if not sample_paths(k)[0].is_file()]
if missing:
    with ProcessPoolExecutor(max_workers=len(missing)) as pool:
        list(pool.map(sample_recording, missing))
for kind in SAMPLE_KINDS:
    print(sample_recording(kind))
PY
t1=$(date +%s%N)
printf 'samples ready in %d ms\n' $(( (t1 - t0) / 1000000 ))
echo
echo "== biotac-calib report: every fit, the grasp verification, the report =="
start=$(date +%s%N)
"$cli" report --force -o reports/demo
end=$(date +%s%N)
# reports/latest is the tool's link; a file or folder of the user's by that name stays
{ [ -L reports/latest ] || [ ! -e reports/latest ]; } && ln -sfn demo reports/latest
ms=$(( (end - start) / 1000000 ))
printf '\nreport took %d.%d s\n' $(( ms / 1000 )) $(( ms % 1000 / 100 ))
echo "open reports/demo/report.html (or report.pdf); calibration: reports/demo/calibration.yaml"
