"""Entry point: registers the commands and maps errors to exit codes.

Exit codes: 0 success, 1 bad data (``BiotacCalibError``), 2 usage (click's usage errors and
``biotac_calib.errors.UsageError``). No traceback unless ``--debug``.
"""

from __future__ import annotations

import sys

import typer  # noqa: F401  (the app's framework; commands are imported below)

from biotac_calib_cli import (  # noqa: F401
    cmd_fit_temperature,
    cmd_inspect,
    cmd_replay,
    cmd_report,
    cmd_sweep,
    cmd_synth,
)
from biotac_calib_cli._app import STATE, app


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns (and, called without argv, exits with) the exit code."""
    from biotac_calib.errors import BiotacCalibError

    args = sys.argv[1:] if argv is None else list(argv)
    try:
        app(args=args, prog_name="biotac-calib")
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BiotacCalibError as exc:
        if STATE["debug"] or "--debug" in args:
            raise
        print(f"error: {exc}", file=sys.stderr)
        code = exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        code = 130
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
