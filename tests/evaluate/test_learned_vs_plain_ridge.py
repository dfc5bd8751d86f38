"""The learned force held against the plain quadratic ridge on the same held-out samples
(``evaluate``'s ``plain_ridge`` row), on the built-in probe session and on a 320-press session
of another hand."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("session", ["builtin", "hand7"])
def test_the_learned_force_is_at_least_the_plain_ridge(session: str,
                                                        tmp_path_factory: pytest.TempPathFactory
                                                        ) -> None:
    from biotac_calib.groundtruth.rig import load_rig
    from biotac_calib.ingest.reader import read_recording
    from biotac_calib.jobs.evaluate_job import evaluate_job
    from biotac_calib.options import EvaluateOptions

    if session == "builtin":
        from biotac_calib.sim.builtin import sample_recording

        path = sample_recording("probe")
    else:
        from biotac_calib.sim.probe import ProbeParams
        from biotac_calib.sim.probe import probe as write_probe

        path = tmp_path_factory.mktemp("hand7") / "probe.bag"
        write_probe(path, params=ProbeParams(seed=7, presses=320))
    rig = load_rig(Path(str(path).rsplit(".", 1)[0] + ".rig.yaml"))
    run = evaluate_job(read_recording([path]), rig, None,
                       EvaluateOptions(compare_electrode_methods=False))
    force = run.metrics["force"]
    learned, plain = force["learned"], force["plain_ridge"]
    assert plain["samples"] == learned["samples"] > 1000  # the same held-out samples
    assert learned["mean_abs_error_n"] <= plain["mean_abs_error_n"]
    assert learned["median_abs_error_n"] <= plain["median_abs_error_n"]
