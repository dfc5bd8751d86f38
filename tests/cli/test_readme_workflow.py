"""The README's "Calibrate step by step" block, run line by line as a user would paste it: the
command lines come from the README itself, so the two cannot drift apart (issue 20)."""

from __future__ import annotations

import contextlib
import io
import json
import shlex
from pathlib import Path

import pytest
import yaml

from biotac_calib_cli.app import main

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_workflow() -> list[list[str]]:
    """The ``biotac-calib`` command lines of the README's step-by-step block (comments and
    the program name taken off)."""
    text = README.read_text(encoding="utf-8")
    section = text.split("### Calibrate step by step", 1)[1]
    block = section.split("```sh\n", 1)[1].split("```", 1)[0]
    lines = [shlex.split(line, comments=True) for line in block.splitlines() if line.strip()]
    assert all(argv[0] == "biotac-calib" for argv in lines), block
    return [argv[1:] for argv in lines]


def test_the_block_is_the_whole_chain() -> None:
    commands = [argv[0] for argv in readme_workflow()]
    assert commands == ["synth", "synth", "fit-temperature", "sweep-exponent", "fit-electrodes",
                        "fit-pdc", "fit-learned", "evaluate", "fit-sensor-model",
                        "simulate-grasp"]


def test_the_readme_workflow_runs_and_builds_one_calibration(tmp_path: Path) -> None:
    said: list[str] = []
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        for argv in readme_workflow():
            err = io.StringIO()
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                code = main(argv)
            assert code == 0, f"biotac-calib {shlex.join(argv)}: {err.getvalue()}"
            said.append(err.getvalue())
    cal = yaml.safe_load((tmp_path / "calibration.yaml").read_text())
    assert set(cal["sensors"]) == {"ff", "mf", "rf", "lf", "th"}
    assert set(cal["sensors"]["ff"]) == {"temperature", "contact", "pdc", "learned"}
    assert [h["command_line"][1] for h in cal["provenance"]["history"]] == [
        "fit-temperature", "sweep-exponent", "fit-pdc"]
    electrodes = yaml.safe_load((tmp_path / "electrodes.yaml").read_text())["sensors"]["ff"]
    assert set(electrodes) == {"temperature", "contact", "electrodes"}
    # with the cold start fitted, no step passes the temperature stage through
    assert not any("no temperature alpha" in e for e in said)
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert metrics["held_out"] is True
    assert (tmp_path / "grasp" / "metrics.json").is_file()
