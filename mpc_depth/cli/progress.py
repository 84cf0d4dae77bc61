"""Progress bars of the long commands (sweep, reproduce) with a steady ETA.

Rich's own remaining-time column divides by the speed of the last few updates; rows of a sweep
arrive in bursts (a batch of closed-form runs finishes at once), so that estimate jumps. Here the
ETA is the work left over the mean rate since this command started (rows resumed from an earlier
run left out), shown once a little of the work is done.
"""

from __future__ import annotations

import time

from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn
from rich.text import Text

MIN_FRACTION = 0.02  # of the work to run, before an ETA is shown
MIN_SECONDS = 1.0


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


class SteadyETA(ProgressColumn):
    """ETA h:mm:ss from the mean rate since the start; `task.fields["resumed"]` rows don't count."""

    max_refresh = 1.0  # redraw the estimate at most once a second

    def render(self, task) -> Text:
        resumed = task.fields.get("resumed", 0)
        done = task.completed - resumed
        todo = (task.total or 0) - task.completed
        elapsed = task.elapsed or 0.0
        if task.finished or todo <= 0:
            return Text("ETA 0:00:00", style="progress.remaining")
        run = (task.total or 0) - resumed
        if done <= 0 or elapsed < MIN_SECONDS or done < MIN_FRACTION * run:
            return Text("ETA -:--:--", style="progress.remaining")
        return Text(f"ETA {_clock(todo * elapsed / done)}", style="progress.remaining")


def make_progress(console, rate: bool = False) -> Progress:
    """The bar: description, bar, done/total, (runs/s), elapsed, steady ETA."""
    columns = [TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn()]
    if rate:
        columns.append(TextColumn("{task.fields[rate]} runs/s"))
    columns += [TimeElapsedColumn(), SteadyETA()]
    return Progress(*columns, console=console, transient=False)


class RateMeter:
    """Runs per second since the start, for the bar's `rate` field."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.done = 0

    def tick(self) -> str:
        self.done += 1
        return f"{self.done / max(time.perf_counter() - self.t0, 1e-9):.1f}"
