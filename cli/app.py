"""Entry point: registers the commands and maps errors to exit codes.

Exit codes: 0 success, 1 bad data (``BiotacCalibError``), 2 usage (click's usage errors and
``biotac_calib.errors.UsageError``). No traceback unless ``--debug``.
"""

from __future__ import annotations

import sys

import click
import typer

from biotac_calib_cli import cmd_inspect  # noqa: F401  (registers commands)
from biotac_calib_cli._app import STATE, app


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns (and exits with) the exit code."""
    from biotac_calib.errors import BiotacCalibError

    args = sys.argv[1:] if argv is None else argv
    command = typer.main.get_command(app)
    try:
        command.main(args=args, prog_name="biotac-calib", standalone_mode=False)
        code = 0
    except click.exceptions.Exit as exc:
        code = exc.exit_code
    except click.ClickException as exc:
        exc.show()
        code = exc.exit_code
    except click.exceptions.Abort:
        print("aborted", file=sys.stderr)
        code = 1
    except BiotacCalibError as exc:
        if STATE["debug"] or "--debug" in args:
            raise
        print(f"error: {exc}", file=sys.stderr)
        code = exc.exit_code
    except KeyboardInterrupt:
        code = 130
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
