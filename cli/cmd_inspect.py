"""``biotac-calib inspect`` and ``biotac-calib export``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from biotac_calib.options import ReadingOptions
from biotac_calib_cli._app import JsonOpt, RecordingArg, app, examples, info, message_counts, read
from biotac_calib_cli._batch import batch_recordings
from biotac_calib_cli._flags import reading_options


@app.command("inspect", short_help="Show container, topics, BioTac sensors, wrench and tag "
             "streams and gaps of a recording.", epilog=examples(
                 "biotac-calib inspect session.bag", "biotac-calib inspect rosbag2_folder/ --json",
                 "biotac-calib inspect archive/ --jobs 4"))
@reading_options()
@batch_recordings("")
def inspect_cmd(
    reading: ReadingOptions,
    recordings: RecordingArg = None,
    json_out: JsonOpt = False,
) -> None:
    """Show container, topics, BioTac sensors, wrench and tag streams and gaps."""
    from biotac_calib.core.errors import UsageError
    from biotac_calib.ingest.quality import saturation_summary
    from biotac_calib.ingest.summary import summarize

    if not recordings:
        raise UsageError("inspect needs a recording: biotac-calib inspect RECORDING")
    rec = read(recordings, reading, require_tactile=False)
    summary = {**summarize(rec), "saturated": saturation_summary(rec)}
    if json_out:
        print(json.dumps(summary, indent=2, sort_keys=True))
        return
    _print_summary(summary)


def _print_summary(summary: dict[str, Any]) -> None:
    """The summary as lines: sources, duration, topics, sensors, wrench, tags, gaps."""
    for src in summary["sources"]:
        print(f"recording: {src['path']} ({src['container']}, {src['size_bytes'] / 1e6:.1f} MB)")
    fallback = sorted(t for t, used in summary["time_sources"].items()
                      if used != summary["time_source_requested"])
    # zero header stamps fall back to the receive time: say where, not only what was asked for
    why = f" (header stamps zero, receive time on {', '.join(fallback)})" if fallback else ""
    print(f"duration: {summary['duration_s']:.2f} s   time source: {summary['time_source']}{why}")
    print("topics:")
    for t in summary["topics"]:
        print(f"  {t['name']:<28} {t['type']:<44} {t['count']:>8} msgs {t['rate_hz']:>8.1f} Hz")
    print("sensors:" if summary["sensors"] else "sensors: none")
    for s in summary["sensors"]:
        serial = f"  serial {s['serial']}" if s["serial"] else ""
        print(f"  {s['id']:<6} {s['topic']:<20} {s['count']:>8} samples {s['rate_hz']:>7.1f} Hz "
              f"{s['electrodes']:>3} electrodes{serial}")
    print(f"unplugged: {', '.join(summary['unplugged']) or 'none'}")
    w = summary["wrench"]
    print(f"wrench: {w['topic']} ({w['count']} samples, {w['rate_hz']:.1f} Hz, frame {w['frame_id']!r})"
          if w else "wrench: none")
    tags = summary["tags"]
    print("tags: " + (", ".join(f"id {k} ({v['count']} poses, {v['rate_hz']:.1f} Hz)"
                                for k, v in tags.items()) or "none"))
    gaps = summary["gaps"]
    if gaps:
        for g in gaps:
            print(f"gap: {g['topic']} {g['duration_s']:.3f} s at {g['at_s']:.3f} s")
    else:
        print("gaps: none")
    _print_saturated(summary["saturated"])


def _print_saturated(rows: list[dict[str, Any]]) -> None:
    """One line per saturated channel: sensor, channel, rail, samples, the first spans."""
    print("saturated:" if rows else "saturated: none")
    for r in rows:
        spans = ", ".join(f"{a:.3f}..{b:.3f} s" for a, b in r["spans_s"][:3])
        more = f" and {len(r['spans_s']) - 3} more spans" if len(r["spans_s"]) > 3 else ""
        print(f"  {r['sensor']:<6} {r['channel']:<4} at {r['level']:<4} {r['samples']:>8} of "
              f"{r['of']} samples in {len(r['spans_s'])} span{'s' * (len(r['spans_s']) > 1)}: "
              f"{spans}{more}")


ExportRecordingsArg = Annotated[list[Path], typer.Argument(
    help="Recording to export (several: split ROS1 bags, merged in time order).",
    metavar="RECORDING...")]
TableOpt = Annotated[Path, typer.Option("-o", "--output", help="FILE.csv or FILE.parquet.",
                                        metavar="FILE", rich_help_panel="Output")]
UnitsOpt = Annotated[bool, typer.Option("--units", help="Add physical-unit columns.", metavar="",
                                        rich_help_panel="Output")]


@app.command("export", short_help="Write one tidy table (time, sensor, channels) as CSV or "
             "Parquet.", epilog=examples(
                 "biotac-calib export session.bag -o session.parquet",
                 "biotac-calib export part_0.bag part_1.bag -o session.csv --units",
                 "biotac-calib export archive/ -o tables/ --jobs 4"))
@reading_options(wrench=False)
@batch_recordings(".parquet")
def export_cmd(
    reading: ReadingOptions,
    recordings: ExportRecordingsArg,
    output: TableOpt,
    units: UnitsOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Write one tidy table (time, sensor, channels) as CSV or Parquet."""
    from biotac_calib.core.files import check_file_target
    from biotac_calib.ingest.export import export_table, table_format

    fmt = table_format(output)  # checked before reading: a usage error costs no decoding
    check_file_target(output, option="-o", example="table.csv")
    rec = read(recordings, reading)
    rows = export_table(rec, output, units=units, fmt=fmt)
    info(f"wrote {output} ({rows} rows, {len(rec.sensors)} sensors)")
    if json_out:
        print(json.dumps({"output": str(output), "rows": rows, "sensors": list(rec.sensors),
                          "messages": message_counts(rec)}, indent=2, sort_keys=True))
