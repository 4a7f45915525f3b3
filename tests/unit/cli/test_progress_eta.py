"""The progress line's time estimate: where a command knows its total, the line says
how long is left, from the rate so far; checked with a fake clock (no timing of this machine)."""

import io
import re

import pytest

from hbm_core.cli import progress as cli_progress
from hbm_core.cli.progress import Progress


class Clock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _terminal(monkeypatch):
    """stderr as a terminal (set in the test's body: pytest's capture resets sys.stderr after fixtures)."""
    t = Terminal()
    monkeypatch.setattr(cli_progress.sys, "stderr", t)
    return t


def _line(term):
    return term.getvalue().split("\r")[-1]


def test_eta_from_the_rate_since_the_total_was_announced(monkeypatch):
    term = _terminal(monkeypatch)
    clk = Clock()
    p = Progress(False, "sweep", tick=1e6, clock=clk)
    try:
        clk.t += 50.0                     # work before the count (a branch, a compilation) is not counted
        p("time integration", 0, 10)
        assert p.eta() is None and "left" not in _line(term)
        clk.t += 8.0
        p("2/10", 2, 10)                  # 4 s per point, 8 points left
        assert p.eta() == pytest.approx(32.0)
        assert re.search(r"\(58\.0 s, 32 s left\)", _line(term)), _line(term)
        clk.t += 5.0                      # between counts the estimate counts down (the ticker redraws)
        assert p.eta() == pytest.approx(27.0)
        clk.t += 30.0                     # late: never negative
        assert p.eta() == 0.0
        clk.t += 2.0
        p("10/10", 10, 10)
        assert p.eta() == 0.0
    finally:
        p.done()


def test_eta_without_an_announced_total_counts_from_the_start(monkeypatch):
    term = _terminal(monkeypatch)
    clk = Clock()
    p = Progress(False, "study fig4", tick=1e6, clock=clk)
    try:
        p("computing the curves")         # no total: no estimate
        assert p.eta() is None
        clk.t += 30.0
        p("1/5 curves done", 1, 5)        # the first count already has one done: the rate since the start
        assert p.eta() == pytest.approx(120.0)
        assert "2 min 00 s left" in _line(term)
        clk.t += 10.0
        p("3/5 curves done", 3, 5)        # 40 s for 3: 13.3 s each
        assert p.eta() == pytest.approx(40.0 / 3 * 2)
    finally:
        p.done()


def test_a_new_total_or_a_count_that_goes_back_starts_the_estimate_again(monkeypatch):
    term = _terminal(monkeypatch)
    clk = Clock()
    p = Progress(False, "x", tick=1e6, clock=clk)
    try:
        p("a", 0, 4)
        clk.t += 4.0
        p("a", 1, 4)
        assert p.eta() == pytest.approx(12.0)
        p("b", 0, 100)                    # a new total: no rate yet
        assert p.eta() is None
        clk.t += 1.0
        p("b", 10, 100)
        assert p.eta() == pytest.approx(9.0)
        p("c", 0, 100)                    # back to 0 (the next sweep direction with the same total)
        assert p.eta() is None
    finally:
        p.done()


def test_no_total_no_estimate_and_quiet_writes_nothing(monkeypatch):
    term = _terminal(monkeypatch)
    clk = Clock()
    p = Progress(True, "frf", tick=1e6, clock=clk)
    p("omega = 0.5, 12 points")
    clk.t += 3.0
    assert p.eta() is None
    p.done()
    assert term.getvalue() == ""


@pytest.mark.parametrize("seconds, text", [(0.4, "0 s"), (59.4, "59 s"), (61, "1 min 01 s"),
                                           (3599, "59 min 59 s"), (3600 * 2 + 65, "2 h 01 min")])
def test_duration_text(seconds, text):
    assert cli_progress._duration(seconds) == text
