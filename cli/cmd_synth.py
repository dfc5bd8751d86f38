"""``biotac-calib synth``: write a synthetic recording with its rig and truth files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib_cli._app import METHOD, OUTPUT, JsonOpt, app, examples, info


@app.command("synth", short_help="Write a synthetic recording with known truth (cold start, "
             "probe session or grasps).", epilog=examples(
                 "biotac-calib synth probe -o probe.bag --presses 50 --seed 1",
                 "biotac-calib synth coldstart -o cold.mcap --minutes 10 --unplugged lf"))
def synth_cmd(
    scenario: Annotated[str, typer.Argument(help="coldstart, probe or grasp.", metavar="SCENARIO")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Recording to write (.bag or .mcap).",
                                         metavar="FILE", rich_help_panel=OUTPUT)],
    fmt: Annotated[str | None, typer.Option(
        "--format", help="bag (ROS1) or mcap (ROS 2); default from the -o suffix.",
        metavar="bag|mcap", rich_help_panel=OUTPUT)] = None,
    seed: Annotated[int, typer.Option("--seed", help="Hand and session seed.", metavar="INT",
                                      rich_help_panel=METHOD)] = 0,
    minutes: Annotated[float | None, typer.Option(
        "--minutes", help="coldstart length in minutes (default 45).", metavar="FLOAT",
        rich_help_panel=METHOD)] = None,
    presses: Annotated[int | None, typer.Option(
        "--presses", help="probe presses (default 200) or grasp grasps (default 12).",
        metavar="INT", rich_help_panel=METHOD)] = None,
    unplugged: Annotated[list[str] | None, typer.Option(
        "--unplugged", help="Finger that reads as unplugged (repeatable).", metavar="ID",
        rich_help_panel=METHOD)] = None,
    json_out: JsonOpt = False,
) -> None:
    """Write a synthetic recording, <stem>.rig.yaml and <stem>.truth.yaml (known truth)."""
    from biotac_calib.core.errors import UsageError
    from biotac_calib.sim.scenarios import SCENARIOS, SYNTH_FORMATS, synthesize

    if scenario not in SCENARIOS:
        raise UsageError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    suffix = output.suffix.lower()
    by_suffix = {".bag": "bag", ".mcap": "mcap"}.get(suffix)
    if by_suffix is None:
        # The tool reads recordings by suffix: a file named otherwise could not be read back.
        raise UsageError(f"-o {output}: name the recording .bag (ROS1) or .mcap (ROS 2)")
    if fmt is None:
        fmt = by_suffix
    if fmt not in SYNTH_FORMATS:
        raise UsageError(f"unknown --format {fmt!r}; choose bag or mcap")
    if by_suffix is not None and by_suffix != fmt:
        raise UsageError(f"-o {output} has suffix {suffix} but --format is {fmt}; "
                         f"name the file .{fmt} or drop --format")
    if output.exists() and output.is_dir():
        raise UsageError(f"-o {output} is a folder; give a file name ending in .{fmt}")
    res = synthesize(scenario, output, fmt=fmt, seed=seed, minutes=minutes, presses=presses,
                     unplugged=tuple(unplugged or ()))
    if json_out:
        print(json.dumps({"recording": str(res.recording), "rig": str(res.rig),
                          "truth": str(res.truth), "messages": res.messages,
                          "scenario": scenario, "format": fmt, "seed": seed},
                         indent=2, sort_keys=True))
        return
    total = sum(res.messages.values())
    info(f"{scenario}: {total} messages ({', '.join(f'{t} {n}' for t, n in res.messages.items())})")
    print(f"recording: {res.recording}")
    print(f"rig: {res.rig}")
    print(f"truth: {res.truth}")
