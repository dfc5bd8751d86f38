"""Synthetic presses with known contacts, for tests of the exponent sweep and for ``make bench``."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from biotac_calib.geometry import ELECTRODE_SURFACE_MM, project_to_surface


def synthetic_presses(n: int = 100_000, *, seed: int = 0, presses: int = 500
                      ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64],
                                 npt.NDArray[np.int64]]:
    """Electrodes, true contacts and press ids of ``n`` samples in ``presses`` presses.

    Each press touches near a random electrode; electrodes drop with a Gaussian of the
    distance on the skin (sigma 3 mm, depth 40-400 counts), bulge by up to 20 counts elsewhere,
    and carry 2 counts of noise.
    """
    rng = np.random.default_rng(seed)
    press = np.sort(rng.integers(0, presses, n))
    centre = ELECTRODE_SURFACE_MM[rng.integers(0, 19, presses)] + rng.normal(0, 1.5, (presses, 3))
    contact = project_to_surface(centre)[press]
    d = np.linalg.norm(contact[:, None, :] - ELECTRODE_SURFACE_MM[None], axis=2)
    depth = rng.uniform(40, 400, presses)[press][:, None]
    e = -depth * np.exp(-(d / 3.0) ** 2) + rng.uniform(0, 20, presses)[press][:, None] * (d > 6)
    e += rng.normal(0, 2.0, e.shape)
    return e, contact, press
