"""The Rich console reports print to."""

from __future__ import annotations

import sys

from rich.console import Console


def report_console() -> Console:
    """A terminal gets its own width; logs and pipes a fixed 110 columns
    (Rich would otherwise squeeze tables into 80)."""
    return Console() if sys.stdout.isatty() else Console(width=110)
