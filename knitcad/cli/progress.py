"""Progress on stderr: an in-place bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: API progress stage -> label shown to the user.
STAGE_LABELS = {
    "cells": "cells",
    "relax": "relax",
    "certificate": "interference: centrelines",
    "booleans": "interference: booleans",
    "export": "export",
    "glb": "export: glb meshes",
    "solids": "solids",
    "interference": "interference",
    "mesh": "mesh",
    "calculix": "calculix",
    "preview": "preview",
}


class ProgressPrinter:
    """``progress(stage, k, n)`` callback writing to ``stream`` (stderr).

    On a TTY: one in-place bar per stage. Otherwise plain lines: the start and
    end of every stage, and each step of short stages (up to 8 steps, e.g.
    ``solids 2/4``); long stages print about every 10 %.
    """

    BAR = 28

    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False, tty: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        if tty is None:
            try:
                tty = bool(self.stream.isatty())
            except (AttributeError, ValueError):
                tty = False
        self.tty = tty
        self._open = False  # an unfinished in-place bar is on the line
        self._stage: str | None = None
        self._t0 = time.perf_counter()
        self._last_tenth = -1

    def __call__(self, stage: str, k: int, n: int, note: str = "") -> None:
        """Report that ``k`` of the ``n`` items of ``stage`` are done (``note``: shown after the count)."""
        if self.quiet:
            return
        label = STAGE_LABELS.get(stage, stage)
        if stage != self._stage or k == 0:
            self._stage = stage
            self._t0 = time.perf_counter()
            self._last_tenth = -1
        if self.tty:
            self._bar(label, k, n, note)
        else:
            self._line(label, k, n, note)

    @property
    def stage(self) -> str | None:
        """The stage last reported (what was running when a run failed)."""
        return self._stage

    def message(self, text: str) -> None:
        """Print one line (after closing an open bar)."""
        if self.quiet:
            return
        self._close()
        print(text, file=self.stream, flush=True)

    def _close(self) -> None:
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False

    def _elapsed(self) -> str:
        return f"{time.perf_counter() - self._t0:.1f} s"

    def _bar(self, label: str, k: int, n: int, note: str = "") -> None:
        frac = 1.0 if n <= 0 else min(1.0, max(0.0, k / n))
        fill = int(round(frac * self.BAR))
        count = f"{k}/{n}" if n > 1 else ("done" if k >= n else "...")
        text = f"\r{label:<24} [{'#' * fill}{'.' * (self.BAR - fill)}] {count:>9} {self._elapsed():>8}"
        text += f"  {note}" if note else ""
        self.stream.write(text + "\x1b[K")
        self._open = True
        if k >= n:
            self._close()
        else:
            self.stream.flush()

    def _line(self, label: str, k: int, n: int, note: str = "") -> None:
        tail = f" ({note})" if note else ""
        if n <= 1:
            if k == 0:
                print(f"{label} ...{tail}", file=self.stream, flush=True)
            else:
                print(f"{label} done ({self._elapsed()}){tail}", file=self.stream, flush=True)
            return
        if k == 0:
            print(f"{label} 0/{n}{tail}", file=self.stream, flush=True)
            return
        if k == n:
            print(f"{label} {k}/{n} ({self._elapsed()}{', ' + note if note else ''})", file=self.stream, flush=True)
            return
        if n <= 8:
            print(f"{label} {k}/{n}{tail}", file=self.stream, flush=True)
            return
        tenth = (10 * k) // n
        if tenth > self._last_tenth:
            self._last_tenth = tenth
            print(f"{label} {k}/{n}{tail}", file=self.stream, flush=True)
