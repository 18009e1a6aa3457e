"""The ``cricket`` command: a thin layer over the library.

Each command parses its options, validates them (bad input: exit status 2, one line, no
traceback, nothing written), calls one library function and prints where results went.
"""

from __future__ import annotations

import errno
import sys

import typer

try:  # typer >= 0.20 vendors click
    from typer import _click as click
except ImportError:  # pragma: no cover
    import click

from ..study.row import SchemaError
from . import replay, study, timestep, trials, tune, tuned  # noqa: F401 - register their commands on the app
from .common import BadInput, app, check_path_args

# errors of a path's form or place: bad input (2), when they reach main at all
PATH_ERRNOS = {errno.ENAMETOOLONG, errno.ENOTDIR, errno.EISDIR, errno.ELOOP, errno.EACCES}


def main(argv: list[str] | None = None) -> None:
    """Entry point: one-line errors with exit status 2 for bad input; 130 and one line
    when interrupted."""
    from . import STOPPED, _sigterm_as_interrupt

    _sigterm_as_interrupt()  # again: a caller of entry.main may not have come through cli.main
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        check_path_args(args)
        rv = app(args=args, standalone_mode=False)
    except (BadInput, SchemaError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:  # the last guard: the system refused a file operation
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        sys.exit(2 if exc.errno in PATH_ERRNOS else 1)
    except click.exceptions.UsageError as exc:
        if type(exc).__name__.startswith("NoArgsIsHelp"):
            print(exc.ctx.get_help() if exc.ctx else exc.format_message())
            sys.exit(0)
        print(f"error: {exc.format_message()}", file=sys.stderr)
        sys.exit(2)
    except click.exceptions.ClickException as exc:
        print(f"error: {exc.format_message()}", file=sys.stderr)
        sys.exit(2)
    except (typer.Abort, KeyboardInterrupt):
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except Exception:  # noqa: BLE001 - an interrupt inside an import may surface as anything
        # (scipy's lazy import: ImportError; pydantic building a schema: SchemaError)
        if not STOPPED:
            raise
        print(
            "interrupted: finished work is kept; run the command again to resume", file=sys.stderr
        )
        sys.exit(130)
    # click turns Ctrl-C into Exit(130) and, not standalone, returns it; and a SIGTERM whose
    # interrupt some library swallowed (seen once, in a suite run under load) still ends
    # the command as interrupted
    if rv == 130 or STOPPED:
        print(
            "interrupted: finished work is kept; run the command again to resume", file=sys.stderr
        )
        sys.exit(130)
