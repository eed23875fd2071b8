"""The compile notice (granmd/engine/compile_notice.py): on a terminal its redrawn line fits the
terminal's width, so redraws stay on one row; off a terminal one plain line a compiling phase."""

from __future__ import annotations

import re
import threading

import pytest

from granmd.engine import compile_notice
from granmd.engine.compile_notice import Notice, fit

LONG = ("the step kernel for this kind of scene (lj, damping, friction, silo, kicks, gravity; "
        "closed box, parallel, sorted by cell)")


class Screen:
    """A stream that counts its writes and tells when ``wanted`` of them arrived."""

    def __init__(self, wanted: int):
        self.parts, self.wanted, self.enough = [], wanted, threading.Event()

    def write(self, text):
        self.parts.append(text)
        if len(self.parts) >= self.wanted:
            self.enough.set()

    def flush(self):
        pass


UNKNOWN = [(object(), ())]  # not a dispatcher: "cannot tell", announced after UNKNOWN_AFTER


@pytest.fixture(autouse=True)
def quick(monkeypatch):
    """Announce an unpredictable compile at once and redraw every 10 ms: the same code paths,
    in a fraction of the time."""
    monkeypatch.setattr(compile_notice, "UNKNOWN_AFTER", 0.0)
    monkeypatch.setattr(compile_notice, "SPIN_EVERY", 0.01)


def test_fit_cuts_to_one_row_leaving_the_cursor_column():
    assert fit("abc", 80) == "abc"
    cut = fit("x" * 200, 80)
    assert len(cut) == 79 and cut.endswith("…")
    assert fit("x" * 79, 80) == "x" * 79


def test_the_spinner_line_fits_the_terminal(monkeypatch):
    for columns in (40, 80, 120):
        monkeypatch.setenv("COLUMNS", str(columns))
        screen = Screen(wanted=4)
        notice = Notice(tty=True, stream=screen)
        with notice.compiling(LONG, UNKNOWN):
            assert screen.enough.wait(30), "the spinner never drew"
        redraws, final = screen.parts[:-1], screen.parts[-1]
        assert len(redraws) >= 3
        for text in redraws:
            shown = re.sub(r"\r|\033\[K", "", text)
            assert text.startswith("\r") and "\n" not in text
            assert len(shown) < columns, (columns, shown)
            assert re.match(r"[|/\\-] \d+ s compiling the step kernel", shown), shown
        assert final.endswith(" s\n") and "compiled " + LONG in final  # the last line whole


def test_off_a_terminal_one_plain_line_a_phase():
    said, heard = [], threading.Event()
    notice = Notice(say=lambda line: (said.append(line), heard.set()))
    for _ in range(2):
        heard.clear()
        with notice.compiling(LONG, UNKNOWN):
            assert heard.wait(30), "the line was never said"
    assert said == [f"compiling {LONG} — once per kind of scene, cached on disk"] * 2
