"""Entry point: registers the commands and maps errors to exit codes.

Exit codes: 0 success, 1 bad data (``BiotacCalibError``), 2 usage (click's usage errors and
``biotac_calib.core.errors.UsageError``). No traceback unless ``--debug``.
"""

from __future__ import annotations

import importlib
import sys

import typer

from biotac_calib_cli._app import STATE, app, flags_in

COMMAND_MODULES = ("cmd_inspect", "cmd_synth", "cmd_replay", "cmd_fit_temperature", "cmd_sweep",
                   "cmd_fit_electrodes", "cmd_fit_pdc", "cmd_fit_sensor_model", "cmd_fit_learned",
                   "cmd_evaluate",
                   "cmd_simulate_grasp", "cmd_replay_grasp", "cmd_report", "cmd_compare")
"""Imported in the order of the workflow: ``--help`` lists the commands in registration order
(inspect and export live in ``cmd_inspect``)."""
for _name in COMMAND_MODULES:
    importlib.import_module(f"biotac_calib_cli.{_name}")


def _usage_line(exc: typer.TyperException, args: list[str]) -> str:
    """One line for a usage error, with where to look for the right usage."""
    command = next((a for a in args if not a.startswith("-")), "")
    ctx = getattr(exc, "ctx", None)
    path = ctx.command_path if ctx is not None else f"biotac-calib {command}".strip()
    return f"error: {exc.format_message()} (see {path} --help)"


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns (and, called without argv, exits with) the exit code."""
    from biotac_calib.core.errors import BiotacCalibError

    args = sys.argv[1:] if argv is None else list(argv)
    STATE["argv"] = args
    STATE["after"] = []
    STATE["messages"] = []  # the counts of every recording the command reads (--json)
    STATE["report_messages"] = {}
    STATE["saved"] = None  # the options --options gave back (the command's decorator reads them)
    debug = STATE["debug"] or "--debug" in args
    command = typer.main.get_command(app)
    try:
        result = command.main(args=args, prog_name="biotac-calib", standalone_mode=False)
        code = result if isinstance(result, int) else 0
    except typer.Exit as exc:
        code = exc.exit_code
    except typer.TyperException as exc:  # click's usage errors: bad option, missing argument
        if type(exc).__name__ == "NoArgsIsHelpError":  # the help text, not an error line
            print(exc.format_message(), file=sys.stderr)
            code = 2
        else:
            print(_usage_line(exc, args), file=sys.stderr)
            code = exc.exit_code
    except typer.Abort:
        print("error: aborted", file=sys.stderr)
        code = 1
    except BiotacCalibError as exc:
        if debug:
            raise
        print(f"error: {flags_in(str(exc))}", file=sys.stderr)
        code = exc.exit_code
    except OSError as exc:  # cannot write an output, disk full, permission denied
        if debug:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}; check the path and its permissions", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        code = 130
    if code == 0:
        for line in STATE.get("after") or []:
            print(line, file=sys.stderr)
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
