"""The one progress bar of the command line (rich): what, bar, details, elapsed, ETA."""

from __future__ import annotations

from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


def bar(what: str, disable: bool = False) -> Progress:
    """A progress bar whose first column is ``what`` (a rich format string of the task, e.g.
    ``"t {task.completed:.3f}/{task.total:.2f} D/U"``); tasks carry an ``info`` field."""
    return Progress(TextColumn(what), BarColumn(), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                    disable=disable)
