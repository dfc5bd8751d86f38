"""The grasp commands' writers: a simulated or a replayed grasp's run folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from biotac_calib.grasp.closed_loop import GraspSimRun
    from biotac_calib.grasp.grasp_replay import GraspReplayRun


def write_simulated_grasp_outputs(run: GraspSimRun, folder: Path) -> list[Path]:
    """``metrics.json``, ``results.npz`` + ``options.yaml`` and ``grasp.png`` into ``folder``."""
    import json

    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.plots.grasp_figures import plot_simulated_grasp

    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "metrics.json",
                      json.dumps(run.json_summary(), indent=2, sort_keys=True) + "\n")
    return [folder / "metrics.json", *run.save(folder),
            *plot_simulated_grasp(run, folder).values()]


def write_grasp_replay_outputs(run: GraspReplayRun, folder: Path) -> list[Path]:
    """``summary.json``, ``results.npz`` + ``options.yaml`` and ``grasp_replay.png``."""
    import json

    from biotac_calib.core.files import atomic_write_text
    from biotac_calib.plots.grasp_figures import plot_grasp_replay

    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "summary.json",
                      json.dumps(run.summary, indent=2, sort_keys=True) + "\n")
    return [folder / "summary.json", *run.save(folder), *plot_grasp_replay(run, folder).values()]
