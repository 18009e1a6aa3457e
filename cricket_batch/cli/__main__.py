"""``python -m cricket_batch.cli``."""

from .main import main

main()
