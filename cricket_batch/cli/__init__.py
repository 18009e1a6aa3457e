"""The ``cricket`` command (:func:`main`): thin commands over :mod:`cricket_batch.study`.

Kept light on purpose: the console script imports this first, and a Ctrl-C while the
commands (pandas, pybullet, ...) are still being imported must end with one line and
status 130 like a Ctrl-C at any later moment, not with an import traceback.
"""

from __future__ import annotations

import importlib
import sys


def main(argv: list[str] | None = None):
    """The ``cricket`` command: :func:`cricket_batch.cli.entry.main`, imported here."""
    try:
        entry = importlib.import_module(".entry", __name__)
    except KeyboardInterrupt:
        print("interrupted before the command started: nothing was written", file=sys.stderr)
        sys.exit(130)
    return entry.main(argv)


def __getattr__(name: str):
    if name == "app":
        from .common import app

        return app
    raise AttributeError(name)


__all__ = ["app", "main"]
