"""Progress on stderr (knitcad.cli.progress): plain lines, the in-place bar, quiet, and lines with a note (``knitcad sweep``'s failed, running and ETA)."""

from __future__ import annotations

import io

from knitcad.cli.progress import ProgressPrinter


def test_progress_plain_lines():
    s = io.StringIO()
    p = ProgressPrinter(s, tty=False)
    p("cells", 0, 1)
    p("cells", 1, 1)
    for k in range(5):
        p("solids", k, 4)
    for k in range(101):
        p("booleans", k, 100)
    lines = s.getvalue().splitlines()
    assert lines[0] == "cells ..."
    assert lines[1].startswith("cells done")
    assert "solids 2/4" in lines
    assert lines[-1].startswith("interference: booleans 100/100")
    assert sum(ln.startswith("interference: booleans") for ln in lines) <= 12
    assert "\r" not in s.getvalue()


def test_progress_tty_bar_and_quiet():
    s = io.StringIO()
    p = ProgressPrinter(s, tty=True)
    for k in range(5):
        p("solids", k, 4)
    text = s.getvalue()
    assert text.count("\r") == 5 and text.endswith("\n") and text.count("\n") == 1
    q = io.StringIO()
    pq = ProgressPrinter(q, quiet=True, tty=True)
    pq("solids", 0, 4)
    pq.message("x")
    assert q.getvalue() == ""


def test_plain_lines_carry_the_note() -> None:
    s = io.StringIO()
    p = ProgressPrinter(s, tty=False)
    p("cases", 0, 3, note="2 running")
    p("cases", 1, 3, note="1 failed, 2 running, ETA 40 s")
    p("cases", 3, 3, note="1 failed")
    lines = s.getvalue().splitlines()
    assert lines[0] == "cases 0/3 (2 running)"
    assert lines[1] == "cases 1/3 (1 failed, 2 running, ETA 40 s)"
    assert lines[2].startswith("cases 3/3 (") and lines[2].endswith(" s, 1 failed)")


def test_the_bar_shows_the_note_after_the_count() -> None:
    s = io.StringIO()
    p = ProgressPrinter(s, tty=True)
    p("cases", 1, 4, note="ETA 3 s")
    assert s.getvalue().startswith("\rcases ") and "1/4" in s.getvalue() and s.getvalue().endswith("  ETA 3 s\x1b[K")
