"""Entry point: registers the commands and maps errors to exit codes.

Exit codes: 0 success, 1 bad data (``BiotacCalibError``), 2 usage (click's usage errors and
``biotac_calib.errors.UsageError``). No traceback unless ``--debug``.
"""

from __future__ import annotations

import sys

import typer

from biotac_calib_cli import (  # noqa: F401
    cmd_fit_temperature,
    cmd_inspect,
    cmd_replay,
    cmd_report,
    cmd_sweep,
    cmd_synth,
)
from biotac_calib_cli._app import STATE, app


def _usage_line(exc: typer.TyperException, args: list[str]) -> str:
    """One line for a usage error, with where to look for the right usage."""
    command = next((a for a in args if not a.startswith("-")), "")
    ctx = getattr(exc, "ctx", None)
    path = ctx.command_path if ctx is not None else f"biotac-calib {command}".strip()
    return f"error: {exc.format_message()} (see {path} --help)"


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns (and, called without argv, exits with) the exit code."""
    from typer._click.exceptions import NoArgsIsHelpError

    from biotac_calib.errors import BiotacCalibError

    args = sys.argv[1:] if argv is None else list(argv)
    debug = STATE["debug"] or "--debug" in args
    command = typer.main.get_command(app)
    try:
        result = command.main(args=args, prog_name="biotac-calib", standalone_mode=False)
        code = result if isinstance(result, int) else 0
    except typer.Exit as exc:
        code = exc.exit_code
    except NoArgsIsHelpError as exc:
        print(exc.format_message(), file=sys.stderr)
        code = 2
    except typer.TyperException as exc:  # click's usage errors: bad option, missing argument
        print(_usage_line(exc, args), file=sys.stderr)
        code = exc.exit_code
    except typer.Abort:
        print("error: aborted", file=sys.stderr)
        code = 1
    except BiotacCalibError as exc:
        if debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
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
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
