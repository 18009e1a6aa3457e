"""The ``cricket`` command (:func:`main`): thin commands over :mod:`cricket_batch.study`.

Kept light on purpose: the console script imports this first, and a Ctrl-C while the
commands (pandas, pybullet, ...) are still being imported must end with one line and
status 130 like a Ctrl-C at any later moment, not with an import traceback.
"""

from __future__ import annotations

import importlib
import os
import sys

STOPPED = []  # the signals received (SIGTERM is turned into KeyboardInterrupt)


def _sigterm_as_interrupt() -> None:
    """SIGTERM (a scheduler's stop, `kill`) ends a command like Ctrl-C: finished work is
    kept and the manifest says interrupted.  Installed first, before any heavy import, so a
    SIGTERM in the first second ends in one line too."""
    import signal

    def handler(signum, frame):
        STOPPED.append(signum)
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # pragma: no cover - not the main thread
        pass


def main(argv: list[str] | None = None):
    """The ``cricket`` command: :func:`cricket_batch.cli.entry.main`, imported here."""
    _sigterm_as_interrupt()
    try:
        entry = importlib.import_module(".entry", __name__)
    except (KeyboardInterrupt, ImportError) as exc:
        # an interrupt inside a lazy import (scipy's) may surface as an ImportError
        if isinstance(exc, ImportError) and not STOPPED:
            raise
        print("interrupted before the command started: nothing was written", file=sys.stderr)
        sys.stderr.flush()
        # nothing to clean up yet; and an interrupt inside an import makes a plain exit end
        # by SIGINT (Python's unhandled-interrupt flag), not with status 130
        os._exit(130)
    return entry.main(argv)


def __getattr__(name: str):
    if name == "app":
        from .common import app

        return app
    raise AttributeError(name)


__all__ = ["app", "main"]
