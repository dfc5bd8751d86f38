"""``biotac-calib synth``: write a synthetic recording with its rig and truth files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib_cli._app import METHOD, OUTPUT, JsonOpt, app, examples, info

ScenarioArg = Annotated[str, typer.Argument(help="coldstart, probe or grasp.", metavar="SCENARIO")]
RecordingOutOpt = Annotated[Path, typer.Option(
    "-o", "--output", help="Recording to write (.bag or .mcap).", metavar="FILE",
    rich_help_panel=OUTPUT)]
FormatOpt = Annotated[str | None, typer.Option(
    "--format", help="bag (ROS1) or mcap (ROS 2); default from the -o suffix.",
    metavar="bag|mcap", rich_help_panel=OUTPUT)]
SeedOpt = Annotated[int, typer.Option("--seed", help="Hand and session seed.", metavar="INT",
                                      rich_help_panel=METHOD)]
MinutesOpt = Annotated[float | None, typer.Option(
    "--minutes", help="coldstart length in minutes (default 45).", metavar="FLOAT",
    rich_help_panel=METHOD)]
PressesOpt = Annotated[int | None, typer.Option(
    "--presses", help="probe presses (default 200) or grasp grasps (default 12).",
    metavar="INT", rich_help_panel=METHOD)]
WrenchOpt = Annotated[bool, typer.Option(
    "--wrench", help="grasp: also record an instrumented object (an F/T inside it, 250 Hz, "
                     "measuring the grip).", metavar="", rich_help_panel=METHOD)]
NoiseScaleOpt = Annotated[float | None, typer.Option(
    "--noise-scale", help="grasp: the sensors' noise times this (1: the built-in sensor; "
                          "0.5 quieter, 2 noisier).", metavar="FLOAT", rich_help_panel=METHOD)]
UnpluggedOpt = Annotated[list[str] | None, typer.Option(
    "--unplugged", help="Finger that reads as unplugged (repeatable).", metavar="ID",
    rich_help_panel=METHOD)]


@app.command("synth", short_help="Write a synthetic recording with known truth (cold start, "
             "probe session or grasps).", epilog=examples(
                 "biotac-calib synth probe -o probe.bag --presses 50 --seed 1",
                 "biotac-calib synth coldstart -o cold.mcap --minutes 10 --unplugged lf",
                 "biotac-calib synth grasp -o grasp.bag --wrench --noise-scale 2 --seed 4"))
def synth_cmd(
    scenario: ScenarioArg,
    output: RecordingOutOpt,
    fmt: FormatOpt = None,
    seed: SeedOpt = 0,
    minutes: MinutesOpt = None,
    presses: PressesOpt = None,
    unplugged: UnpluggedOpt = None,
    wrench: WrenchOpt = False,
    noise_scale: NoiseScaleOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Write a synthetic recording, <stem>.rig.yaml and <stem>.truth.yaml (known truth)."""
    from biotac_calib.sim.scenarios import synthesize
    from biotac_calib.sim.synth_format import synth_format

    fmt = synth_format(scenario, output, fmt)
    res = synthesize(scenario, output, fmt=fmt, seed=seed, minutes=minutes, presses=presses,
                     unplugged=tuple(unplugged or ()), wrench=wrench, noise_scale=noise_scale)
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
