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
    # the final line gives the rate too: a part shorter than the interval prints only this one
    assert lines[-1] == "experiment1: 60/100 trials (60%), 20 s, 2.00 trials/s [session 2]"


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


def test_parts_eta_is_weighted_by_cost() -> None:
    out, clock = io.StringIO(), Clock()
    parts = PartsProgress({"table1": 100, "experiment1": 1000, "report": 0}, stream=out, clock=clock)
    parts.set_postfix_str("Table 1")
    clock.t = 70.0  # Table 1: 100 trials' worth in 70 s
    parts.update(1)
    parts.set_postfix_str("Experiment 1")
    # 1000 trials at Table 1's rate (0.7 s each): 700 s, not one part's 70 s
    assert parts.eta() == pytest.approx(700.0)
    clock.t = 607.0
    parts.update(1)
    parts.set_postfix_str("report")
    parts.update(1)
    parts.close()
    text = out.getvalue()
    _clean(text)
    assert text.splitlines() == [
        "reproduce: part 1/3 Table 1: 0% done by cost, 0 s so far, ETA ?",
        "reproduce: part 2/3 Experiment 1: 9% done by cost, 1 min 10 s so far, ETA 11 min 40 s",
        "reproduce: part 3/3 report: 100% done by cost, 10 min 07 s so far, ETA 0 s",
        "reproduce: 3/3 parts in 10 min 07 s",
    ]


def test_no_eta_from_a_sliver_of_the_run() -> None:
    """Regression: the first ETA (from the study tables' 1 %) said 1 h 02 min when 16 min remained."""
    clock = Clock()
    with PartsProgress({"table1": 10, "experiment1": 1000}, stream=io.StringIO(), clock=clock) as parts:
        parts.set_postfix_str("Table 1")
        clock.t = 30.0  # slow for its weight
        parts.update(1)
        assert parts.eta() == float("inf")


def test_reused_parts_do_not_set_the_rate() -> None:
    clock = Clock()
    with PartsProgress({"a": 100, "b": 100}, stream=io.StringIO(), clock=clock) as parts:
        parts.update(1)  # reused: no time passed
        assert parts.eta() == float("inf")


def test_inner_bars_drive_the_eta_within_2x_from_5_percent() -> None:
    """A reproduce-like run: a set-up, cheap tables, an experiment of 1000 cell trials (0.4 s each,
    its first 50 twice as slow while cells compile), a comparison of 4000 mechanical trials (1/14 of a
    cell trial each, measured elsewhere at 1/10 here), the report. From 5 % of the trials on every
    ETA the inner bars' lines show is within 2x of the time really left."""
    from grasp_cell.progress import _ACTIVE

    out, clock = io.StringIO(), Clock()
    mech = 1.0 / 14
    weights = {"table1": 2.0, "tables45": 1.0, "experiment1": 1000.0, "comparison": 4000 * mech, "report": 0.001}
    seen: list[tuple[float, float, float]] = []  # (time, fraction done, ETA)
    with PartsProgress(weights, stream=out, clock=clock) as parts:
        clock.t = 3.0  # imports, calibration
        parts.set_postfix_str("Table 1")
        clock.t += 2.0
        parts.update(1)
        parts.set_postfix_str("Tables 4, 5")
        clock.t += 1.0
        parts.update(1)
        for label, n, cost, unit in (("Experiment 1", 1000, 0.4, 1.0), ("comparison", 4000, 0.04, mech)):
            parts.start_part(label, unit_weight=unit)
            bar = progress_bar(n, label, stream=out)
            bar.bar.clock = clock
            bar.bar.start = bar.bar.last = clock.t
            for i in range(n):
                clock.t += cost * (2 if label == "Experiment 1" and i < 50 else 1)
                bar.update(1)
                seen.append((clock.t, parts.done_weight / parts.total, parts.eta()))
            bar.close()
            parts.update(1)
        parts.set_postfix_str("report")
        parts.update(1)
        end = clock.t
    assert _ACTIVE == []
    checked = [(eta, end - t) for t, frac, eta in seen if frac >= 0.05 and end - t > 1.0]
    assert len(checked) > 1000
    assert all(0.5 <= eta / left <= 2.0 for eta, left in checked), max(checked, key=lambda x: abs(x[0] / x[1] - 1))
    lines = out.getvalue().splitlines()
    assert any("| reproduce: " in line and "% by cost, ETA " in line for line in lines)
    assert [line.split(":")[1].split()[1] for line in lines if ": part" in line or ": parts" in line] == [
        "1/5", "2/5", "3/5", "4/5", "5/5"]


def test_format_seconds() -> None:
    assert [format_seconds(s) for s in (3.4, 65, 3725, float("inf"))] == ["3 s", "1 min 05 s", "1 h 02 min", "?"]


def test_a_part_without_inner_bars_counts_down() -> None:
    """The generalisation and report parts count no units: their ETA falls with the clock."""
    clock = Clock()
    with PartsProgress({"a": 100.0, "b": 100.0, "c": 100.0}, stream=io.StringIO(), clock=clock) as parts:
        parts.set_postfix_str("a")
        clock.t = 200.0  # this machine takes 2 s per unit of weight
        parts.update(1)
        parts.set_postfix_str("b")
        assert parts.eta() == pytest.approx(400.0)
        clock.t = 260.0
        assert parts.eta() == pytest.approx(340.0)  # 140 s of b left, then c's 200 s
        clock.t = 500.0  # b overran: only c is left to estimate
        assert parts.eta() == pytest.approx(200.0)


def test_eta_stays_within_a_quarter_on_a_machine_of_other_speed() -> None:
    """The default reproduce's parts at their measured costs, on a machine 1.6x slower: from 10 %
    on, every ETA is within ±25 % of the time really left (the report part included)."""
    from grasp_cell.report import reproduce as R
    from grasp_cell.report.markdown import part_names

    exps, cexps = R.experiment_configs(R.REPRODUCE_FULL, "cell"), R.experiment_configs(R.REPRODUCE_FULL, "mechanical")
    weights = R.reproduce_weights(part_names(exps, vision=True), exps, R.FULL_SEEDS,
                                  R.study_config(R.REPRODUCE_FULL, 0), "cell", cexps)
    units = {"experiment1": (1875, R.CELL_TRIAL_S), "experiment2": (1500, R.CELL_TRIAL_S),
             "vision": (1500, R.REALISM_TRIAL_S), "comparison": (12750, R.COMPARISON_TRIAL_S)}
    out, clock, slow = io.StringIO(), Clock(), 1.6
    seen: list[tuple[float, float, float]] = []
    with PartsProgress(weights, stream=out, clock=clock) as parts:
        for name in weights:
            n, unit = units.get(name, (0, 0.0))
            parts.start_part(name, unit_weight=unit)
            if n:
                bar = progress_bar(n, name, stream=out)
                for _ in range(n):
                    clock.t += slow * unit
                    bar.update(1)
                    seen.append((clock.t, parts.done_weight / parts.total, parts.eta()))
                bar.close()
                clock.t += slow * (weights[name] - n * unit)
            else:
                for _ in range(100):
                    clock.t += slow * weights[name] / 100
                    seen.append((clock.t, parts.done_weight / parts.total, parts.eta()))
            parts.update(1)
        end = clock.t
    checked = [(eta, end - t) for t, frac, eta in seen if frac >= 0.10 and end - t > 1.0]
    assert len(checked) > 10000
    worst = max(checked, key=lambda x: abs(x[0] / x[1] - 1))
    assert all(0.75 <= eta / left <= 1.25 for eta, left in checked), worst


def test_a_small_slow_part_does_not_carry_the_eta() -> None:
    """A study table that took 60 s for 2 s of weight (a moment of load) moved the ETA of the
    whole run by a factor of two when the speed was a ratio of sums."""
    out, clock = io.StringIO(), Clock()
    with PartsProgress({"tables45": 2.0, "experiment1": 100.0, "comparison": 100.0}, stream=out, clock=clock) as parts:
        parts.start_part("Tables 4, 5")
        clock.t = 60.0
        parts.update(1)
        parts.start_part("Experiment 1", unit_weight=1.0)
        bar = progress_bar(100, "experiment1", stream=out)
        for _ in range(50):
            clock.t += 1.0
            bar.update(1)
        assert parts.eta() == pytest.approx(150.0)  # 50 trials and the comparison's 100 s at 1 s each
