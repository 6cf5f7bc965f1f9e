"""Progress of a run on the terminal (tqdm): volume of X0 finished, boxes, rate, time left."""

from __future__ import annotations

import sys
from contextlib import contextmanager


@contextmanager
def progress_bar(enabled: bool = True, label: str = "", stream=None):
    """A callback ``progress(work)`` drawing a bar on stderr; a no-op when quiet or not a terminal."""
    stream = stream or sys.stderr
    if not enabled or not stream.isatty():
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=100.0, unit="%", desc=label or "certifying", file=stream, dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}<{remaining}]")

    def progress(run) -> None:
        bar.n = 100.0 * run.volume_done()
        bar.set_postfix_str(f"{run.done}/{run.total} subtrees, {run.boxes} boxes", refresh=False)
        bar.refresh()

    try:
        yield progress
    finally:
        bar.close()
