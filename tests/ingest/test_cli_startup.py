"""``biotac-calib --help`` and ``--version``: in-process, and as the installed command in a fresh
process that must not import the heavy libraries."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from builders import run_cli

COMMANDS = ("inspect", "export", "synth", "replay", "fit-temperature", "sweep-exponent", "report")
HEAVY = ("numpy", "rosbags", "matplotlib", "pandas", "scipy")


def test_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and out.startswith("biotac-calib ")
    code, out, _ = run_cli(["--help"], capsys)
    assert code == 0 and "inspect" in out and "export" in out


def _command() -> list[str]:
    script = Path(sys.executable).with_name("biotac-calib")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "biotac_calib_cli.app"]


def test_help_subprocess_lists_commands_and_imports_nothing_heavy() -> None:
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1", "COLUMNS": "120"}
    proc = subprocess.run([*_command(), "--help"], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in COMMANDS:
        assert f" {name} " in proc.stdout, name
    # -X importtime lines: "import time: self [us] | cumulative | imported package"
    imported = {line.rsplit("|", 1)[1].strip().split(".")[0]
                for line in proc.stderr.splitlines() if line.startswith("import time:") and "|" in line}
    assert {"typer", "biotac_calib_cli"} <= imported  # the profile is there: the check can fail
    assert sorted(imported.intersection(HEAVY)) == []
