"""grasp_cell.progress: plain lines (no carriage returns, no escape codes) when stderr is no terminal."""

from __future__ import annotations

import io

import pytest

from grasp_cell.progress import PartsProgress, PlainBar, format_seconds, progress_bar


class Clock:
    """A settable clock for the bars."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _clean(text: str) -> None:
    assert "\r" not in text and "\x1b" not in text


def test_a_non_terminal_stream_gets_plain_lines_every_interval() -> None:
    out, clock = io.StringIO(), Clock()
    bar = PlainBar(100, "experiment1", initial=20, stream=out, interval=5.0, clock=clock)
    for _ in range(40):  # 40 trials, 0.5 s each
        clock.t += 0.5
        bar.update(1)
    bar.set_postfix_str("session 2")
    bar.close()
    bar.close()  # idempotent
    lines = out.getvalue().splitlines()
    _clean(out.getvalue())
    assert len(lines) == 5  # at 5, 10, 15 and 20 s, and the close
    assert lines[0] == "experiment1: 30/100 trials (30%), 2.00 trials/s, ETA 35 s"
    assert lines[-1] == "experiment1: 60/100 trials (60%), 20 s [session 2]"


def test_progress_bar_picks_by_stream(monkeypatch: pytest.MonkeyPatch) -> None:
    out = io.StringIO()
    with progress_bar(10, "x", stream=out) as bar:
        assert isinstance(bar, PlainBar)
        bar.update(10)
    assert out.getvalue().startswith("x: 10/10 trials (100%)")
    quiet = io.StringIO()
    with progress_bar(10, "x", stream=quiet, enabled=False) as bar:
        bar.update(3)
        bar.set_postfix_str("y")
    assert quiet.getvalue() == ""

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    from tqdm import tqdm

    tty = Terminal()
    bar = progress_bar(10, "x", stream=tty)
    assert isinstance(bar, tqdm)
    bar.close()


def test_parts_eta_is_weighted_by_trials() -> None:
    out, clock = io.StringIO(), Clock()
    parts = PartsProgress({"table1": 10, "experiment1": 1000, "report": 0}, stream=out, clock=clock)
    parts.set_postfix_str("Table 1")
    clock.t = 7.0  # Table 1: 10 trials' worth in 7 s
    parts.update(1)
    parts.set_postfix_str("Experiment 1")
    # 1000 trials at Table 1's rate (0.7 s each): 700 s, not one part's 7 s
    assert parts.eta() == pytest.approx(700.0)
    clock.t = 607.0
    parts.update(1)
    parts.set_postfix_str("report")
    parts.update(1)
    parts.close()
    text = out.getvalue()
    _clean(text)
    assert text.splitlines() == [
        "reproduce: part 1/3 Table 1: 0% done by trials, 0 s so far, ETA ?",
        "reproduce: part 2/3 Experiment 1: 1% done by trials, 7 s so far, ETA 11 min 40 s",
        "reproduce: part 3/3 report: 100% done by trials, 10 min 07 s so far, ETA 0 s",
        "reproduce: 3/3 parts in 10 min 07 s",
    ]


def test_reused_parts_do_not_set_the_rate() -> None:
    clock = Clock()
    parts = PartsProgress({"a": 100, "b": 100}, stream=io.StringIO(), clock=clock)
    parts.update(1)  # reused: no time passed
    assert parts.eta() == float("inf")


def test_format_seconds() -> None:
    assert [format_seconds(s) for s in (3.4, 65, 3725, float("inf"))] == ["3 s", "1 min 05 s", "1 h 02 min", "?"]
