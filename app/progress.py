"""Progress on the terminal (tqdm, on stderr): runs, verifications, reports.

Every helper is a no-op when quiet or when stderr is not a terminal, so logs
and pipes get no bar characters.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager

__all__ = ["progress_bar", "leaf_bar", "Steps"]


def _tty(stream) -> bool:
    return bool(getattr(stream, "isatty", None) and stream.isatty())


@contextmanager
def progress_bar(enabled: bool = True, label: str = "", stream=None):
    """A callback ``progress(work)`` drawing a run's bar: volume of X0 finished, subtrees, boxes, time left."""
    stream = stream or sys.stderr
    if not enabled or not _tty(stream):
        yield None
        return
    # {detail} is ours: tqdm's {postfix} brings its own leading comma
    bar = _detailed_tqdm()(total=100.0, unit="%", desc=label or "certifying", file=stream, dynamic_ncols=True,
                           bar_format="{desc}: {percentage:3.0f}%|{bar}| {detail} [{elapsed}<{remaining}]")

    def progress(run) -> None:
        bar.n = 100.0 * run.volume_done()
        bar.detail = f"{run.done}/{run.total} subtrees, {run.boxes} boxes"
        bar.refresh()

    try:
        yield progress
    finally:
        bar.close()


def _detailed_tqdm():
    """tqdm whose bar format may name ``{detail}``: the bar's ``detail`` text."""
    from tqdm import tqdm

    class Bar(tqdm):
        detail = ""

        @property
        def format_dict(self):
            return {**super().format_dict, "detail": self.detail}

    return Bar


@contextmanager
def leaf_bar(total: int | None, label: str, enabled: bool = True, stream=None):
    """A callback ``progress(leaf)`` counting leaves checked (``verify``, ``report``); no-op when not a terminal."""
    stream = stream or sys.stderr
    if not enabled or not _tty(stream):
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total if total and total > 0 else None, unit=" leaves", desc=label, file=stream,
               dynamic_ncols=True, mininterval=0.2)
    try:
        yield lambda leaf=None: bar.update(1)
    finally:
        bar.close()


class Steps:
    """Named steps of a long job on one terminal line each ("report: home aspect and zones ... 3.2 s")."""

    def __init__(self, label: str, enabled: bool = True, stream=None):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled and _tty(self.stream)

    @contextmanager
    def step(self, what: str):
        import time

        if not self.enabled:
            yield
            return
        start = time.monotonic()
        print(f"{self.label}: {what} ...", end="", file=self.stream, flush=True)
        try:
            yield
        finally:
            print(f" {time.monotonic() - start:.1f} s", file=self.stream, flush=True)
