"""The knee of fit-pdc on probe sessions whose saturation is known: a hard one, the default
forward model's, and a soft one that bends from 1.8 N toward 2.3 N."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def generator_knee(saturation_n: float, knee_per_n: float, spread: float = 0.05) -> float:
    """Where the generator's pdc falls ``spread`` (its press-to-press pdc gain spread) below
    its line: the force above which saturation costs more than the presses differ."""
    from biotac_calib.sim.model import DEFAULT_CONSTANTS, pdc_force_term

    c = replace(DEFAULT_CONSTANTS, pdc_saturation_n=saturation_n, pdc_knee_per_n=knee_per_n)
    f = np.linspace(0.05, 5.0, 4951)
    return float(f[np.argmax(1.0 - pdc_force_term(f, c) / f > spread)])


@pytest.mark.parametrize(("saturation_n", "knee_per_n"), [(1.6, 50.0), (2.2, 8.0), (2.3, 4.0)])
def test_the_knee_is_where_the_generator_bends(saturation_n: float, knee_per_n: float,
                                               tmp_path: Path) -> None:
    from biotac_calib.fit.pdc_fit import fit_pdc
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.groundtruth.rig import load_rig
    from biotac_calib.ingest.reader import read_recording
    from biotac_calib.sim.probe import ProbeParams
    from biotac_calib.sim.probe import probe as write_probe

    path = tmp_path / "probe.bag"
    write_probe(path, params=ProbeParams(seed=11, presses=320, pdc_saturation_n=saturation_n,
                                         pdc_knee_per_n=knee_per_n))
    samples = probe_samples(read_recording([path]), load_rig(tmp_path / "probe.rig.yaml"),
                            sensor_id="ff", min_force_n=0.1)
    fit = fit_pdc(samples)
    assert fit.knee_source == "data"
    assert abs(fit.linear_max_newton - generator_knee(saturation_n, knee_per_n)) <= 0.3
    # the lines are fitted on the linear range only
    assert fit.fit_max_newton == pytest.approx(0.9 * fit.linear_max_newton)
