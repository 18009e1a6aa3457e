"""``python -m cricket_batch.cli``."""

from . import main

main()
