"""The ``cricket`` command (:func:`main`): thin commands over :mod:`cricket_batch.study`."""

from .main import app, main

__all__ = ["app", "main"]
