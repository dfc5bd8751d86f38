"""``biotac-calib compare``: the metrics of report runs against the last run (the baseline)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from biotac_calib.options import CompareOptions
from biotac_calib_cli._app import (
    METHOD,
    OUTPUT,
    JsonOpt,
    app,
    examples,
    info,
    print_table,
)
from biotac_calib_cli._flags import options

RunDirsArg = Annotated[list[Path] | None, typer.Argument(
    help="Run folders `biotac-calib report` wrote (each holds metrics.json); the last one is "
         "the baseline.", metavar="RUN_DIR...")]
PlotOpt = Annotated[Path | None, typer.Option(
    "--plot", help="Also draw each run's metrics over the baseline's into this PNG.",
    metavar="FILE", rich_help_panel=OUTPUT)]
FailOpt = Annotated[bool, typer.Option(
    "--fail-if-worse", help="Exit 1 (after printing) when any metric got worse, or was lost "
                            "(finite in the baseline; missing, null, NaN or inf now) or changed "
                            "its unit.", metavar="",
    rich_help_panel=OUTPUT)]
SigmaOpt = Annotated[float, typer.Option(
    "--sigma", help="Worse: moved the wrong way by more than this many combined noises.",
    metavar="FLOAT", rich_help_panel=METHOD)]


@app.command("compare", short_help="Compare the metrics of report runs with the last run's "
             "(the baseline); name what got worse.", epilog=examples(
                 "biotac-calib compare reports/ff-new reports/ff-old",
                 "biotac-calib compare new/ old/ --plot compare.png --fail-if-worse"))
def compare_cmd(
    run_dirs: RunDirsArg = None,
    json_out: JsonOpt = False,
    plot: PlotOpt = None,
    fail_if_worse: FailOpt = False,
    sigma: SigmaOpt = CompareOptions.sigma,
) -> None:
    """Compare every metric of each run's metrics.json with the last run's: a metric got worse
    when it moved in its worse direction by more than sigma * sqrt(noise_a^2 + noise_b^2), or
    when a run lost it or gave it in another unit."""
    from biotac_calib.core.errors import UsageError
    from biotac_calib.core.files import check_targets
    from biotac_calib.report.compare_runs import compare_job, write_compare_plot

    opts = options(CompareOptions, sigma=sigma)
    if len(run_dirs or []) < 2:
        raise UsageError("give at least 2 run folders (the last is the baseline)")
    check_targets(("--plot", plot, "compare.png"), inputs=[run_dirs])
    result = compare_job(run_dirs or [], opts)
    written = [] if plot is None else [write_compare_plot(result, plot)]
    if json_out:
        print(json.dumps(result.json_summary(), indent=2, sort_keys=True))
    else:
        print_table(result.table_header(), result.table_rows())
        print(result.worse_line())
    if written:
        info(f"wrote: {', '.join(map(str, written))}")
    if fail_if_worse and result.worse():
        raise typer.Exit(1)
