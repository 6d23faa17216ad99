"""Progress output that suits where stderr goes.

On a terminal: tqdm's bars. Written to a file or a pipe (CI logs, ``2> log.txt``, ``| tee``): one
plain line every ``interval`` seconds and one at the end, with no carriage returns or cursor
codes; a bar redrawn ten times a second otherwise fills a log with ~100 KB of them.

- :func:`progress_bar` counts units (trials) of one job: ``update(n)``, ``set_postfix_str``,
  ``close()``, and a context manager, like tqdm's.
- :class:`PartsProgress` is the outer bar of a job made of parts of very different sizes (the
  parts of ``grasp-cell reproduce``): each part carries a weight (its expected cost in seconds on
  a reference machine, say), and the fraction done and the ETA are by weight, not by the count of
  parts; the ETA scales the weight left by how fast this machine did the weight done so far.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping
from typing import Any, Protocol, TextIO

from tqdm import tqdm

__all__ = ["Bar", "PartsProgress", "PlainBar", "progress_bar", "format_seconds"]

#: seconds between two plain lines (a CI log of a 20-minute run gets ~240 lines)
DEFAULT_INTERVAL_S = 5.0


class Bar(Protocol):
    """What the callers use of a progress bar (tqdm's names)."""

    def update(self, n: float = 1) -> Any: ...
    def set_postfix_str(self, s: str = "", refresh: bool = True) -> Any: ...
    def close(self) -> Any: ...


def format_seconds(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``; ``?`` when unknown."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a file
        return False


class PlainBar:
    """A progress bar for logs: ``desc: done/total unit (pct), rate, ETA, postfix`` lines.

    A line is printed by :meth:`update` when ``interval`` seconds have passed since the last one,
    and by :meth:`close`. The rate counts only the units done since the bar was created (a
    resumed run's ``initial`` units took no time now). ``clock`` is for tests.
    """

    def __init__(self, total: float, desc: str, *, initial: float = 0, unit: str = "trial",
                 stream: TextIO | None = None, interval: float = DEFAULT_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.n = self.initial = initial
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.clock = clock
        self.start = self.last = clock()
        self.postfix = ""
        self.closed = False
        self.suffix: Callable[[], str] | None = None  # the outer job's status, appended to each line

    # -- tqdm's surface
    def update(self, n: float = 1) -> None:
        """Count ``n`` more units; print a line if ``interval`` seconds have passed."""
        self.n += n
        if self.clock() - self.last >= self.interval:
            self._print()

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """Text appended to the next lines (what is running now)."""
        self.postfix = s

    def close(self) -> None:
        """Print the final line (once)."""
        if not self.closed:
            self.closed = True
            self._print(final=True)

    def __enter__(self) -> PlainBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the line
    def rate(self) -> float:
        """Units per second since the bar was created (0 before the first)."""
        elapsed = self.clock() - self.start
        return (self.n - self.initial) / elapsed if elapsed > 0 else 0.0

    def eta(self) -> float:
        """Seconds left at the current rate (inf when unknown)."""
        rate = self.rate()
        return (self.total - self.n) / rate if rate > 0 else math.inf

    def line(self, final: bool = False) -> str:
        """The text of one progress line."""
        elapsed = self.clock() - self.start
        pct = f" ({100.0 * self.n / self.total:.0f}%)" if self.total else ""
        head = f"{self.desc}: {_num(self.n)}/{_num(self.total)} {self.unit}s{pct}"
        if final:  # the rate too: a part shorter than the interval prints only this line
            rate = f", {self.rate():.2f} {self.unit}s/s" if self.n > self.initial and elapsed > 0 else ""
            text = f"{head}, {format_seconds(elapsed)}{rate}"
        else:
            text = f"{head}, {self.rate():.2f} {self.unit}s/s, ETA {format_seconds(self.eta())}"
        text = f"{text} [{self.postfix}]" if self.postfix else text
        return f"{text} | {self.suffix()}" if self.suffix is not None else text

    def _print(self, final: bool = False) -> None:
        self.last = self.clock()
        print(self.line(final), file=self.stream, flush=True)


def _num(x: float) -> str:
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.1f}"


class _NoBar:
    """``enabled=False``: the same surface, no output."""

    def update(self, n: float = 1) -> None:
        """Nothing."""

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """Nothing."""

    def close(self) -> None:
        """Nothing."""

    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def progress_bar(total: float, desc: str, *, initial: float = 0, enabled: bool = True,
                 unit: str = "trial", stream: TextIO | None = None,
                 interval: float = DEFAULT_INTERVAL_S, position: int | None = None) -> Any:
    """A tqdm bar when ``stream`` (default stderr) is a terminal, else a :class:`PlainBar`;
    nothing at all when not ``enabled``. Use ``update(n)``, ``set_postfix_str``, ``close()``
    or ``with``."""
    if not enabled:
        return _NoBar()
    stream = stream if stream is not None else sys.stderr
    outer = _ACTIVE[-1] if _ACTIVE else None
    if _is_terminal(stream):
        bar: Any = tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream,
                        dynamic_ncols=True, position=position if position is not None else (1 if outer else None))
    else:
        bar = PlainBar(total, desc, initial=initial, unit=unit, stream=stream, interval=interval)
        if outer is not None:
            bar.suffix = outer.status
    return bar if outer is None else _Reporting(bar, outer, initial)


class _Reporting:
    """An inner bar whose units also advance the outer :class:`PartsProgress` (its ETA)."""

    def __init__(self, bar: Any, outer: PartsProgress, initial: float) -> None:
        self.bar, self.outer = bar, outer
        outer.advance(initial, timed=False)  # a resumed run's rows took no time now

    def update(self, n: float = 1) -> None:
        """Count ``n`` units here and in the outer bar."""
        self.outer.advance(n)
        self.bar.update(n)

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """The inner bar's postfix."""
        self.bar.set_postfix_str(s, refresh=refresh)

    def close(self) -> None:
        """Close the inner bar."""
        self.bar.close()

    def __enter__(self) -> _Reporting:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: the outer bars inner bars report to (reproduce's parts), innermost last
_ACTIVE: list[PartsProgress] = []
#: the fraction of the weight to run that must be done before an ETA is given: before that the
#: rate is the set-up's and the study tables', not the trials' (a first ETA of 1 h 02 min for 16 min)
MIN_ETA_FRACTION = 0.03


class PartsProgress:
    """The outer bar of a job made of weighted parts, done in the order of ``weights``.

    ``update(n)`` marks the next ``n`` parts done; ``set_postfix_str(label)`` names the part that
    starts. The fraction done and the ETA are by weight: with weights in expected seconds, a part
    of 10 s counts for a hundredth of one of 1000 s. On a terminal a tqdm bar over the total
    weight; otherwise one plain line when a part starts and one at the end (the parts' own bars
    print their lines in between). Parts that finish at once (reused from an earlier run) do not
    count towards the rate. ``unit`` names the weight in the lines (``% done by cost``).
    """

    def __init__(self, weights: Mapping[str, float], desc: str = "reproduce", *,
                 enabled: bool = True, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic, unit: str = "cost") -> None:
        self.weights = {k: max(0.0, float(v)) for k, v in weights.items()}
        self.names = list(self.weights)
        self.total = sum(self.weights.values())
        self.desc, self.enabled, self.unit = desc, enabled, unit
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.index = 0  # parts done
        self.done_weight = 0.0  # finished parts, and the units done of the running part
        self.skipped_weight = 0.0  # done without taking time (reused parts, resumed rows)
        self.part_weight_done = 0.0  # of the running part, from its inner bars
        self.unit_weight = 0.0  # weight of one unit of the running part's inner bars
        self.start = self.part_start = clock()
        self._part_skipped = 0.0  # of the running part's inner weight, done without taking time
        self._segments: list[tuple[float, float]] = []  # (seconds, weight) of each finished, timed part
        self.label = ""
        self.closed = False
        self._tqdm = None
        if enabled and _is_terminal(self.stream):
            self._tqdm = tqdm(total=self.total, desc=desc, unit="s", file=self.stream,
                              dynamic_ncols=True, position=0,
                              bar_format="{l_bar}{bar}| {percentage:3.0f}% [{elapsed}{postfix}]")
        if enabled:
            _ACTIVE.append(self)

    def speed(self) -> float:
        """Seconds per unit of weight on this machine: the weighted median, by weight, of the
        finished parts' and the running part's (from its inner bars) time per weight. A small part
        that ran slowly (a moment of load, its libraries' start-up) moves it little, where a ratio
        of sums would carry it to the end of the run. nan before any weight was timed."""
        segments = list(self._segments)
        inner = self.part_weight_done - self._part_skipped
        if inner > 0:
            segments.append((self.clock() - self.part_start, inner))
        segments = [(t / w, w) for t, w in segments if w > 0 and t > 0]
        if not segments:
            return math.nan
        segments.sort()
        half, acc = 0.5 * sum(w for _, w in segments), 0.0
        for ratio, w in segments:
            acc += w
            if acc >= half:
                return ratio
        return segments[-1][0]

    def eta(self) -> float:
        """Seconds left, once :data:`MIN_ETA_FRACTION` of the weight to run is done (inf before):
        the weight left at :meth:`speed`. A running part whose inner bars count nothing (yet) is
        assumed to take its weight's time from its start, so the ETA counts down through it."""
        to_run = self.total - self.skipped_weight
        speed = self.speed()
        if not math.isfinite(speed) or self.done_weight - self.skipped_weight < MIN_ETA_FRACTION * to_run:
            return math.inf
        running = self.weights[self.names[self.index]] if self.index < len(self.names) else 0.0
        later = max(0.0, self.total - (self.done_weight - self.part_weight_done) - running)
        in_part = self.clock() - self.part_start
        if self.part_weight_done - self._part_skipped > 0:  # the inner bars say how far it is
            now = max(0.0, running - self.part_weight_done) * speed
        else:
            now = max(0.0, (running - self.part_weight_done) * speed - in_part)
        return later * speed + now

    def status(self) -> str:
        """``reproduce: 23% by cost, ETA 12 min 10 s`` (appended to the inner bars' lines)."""
        pct = 100.0 * self.done_weight / self.total if self.total else 0.0
        return f"{self.desc}: {pct:.0f}% by {self.unit}, ETA {format_seconds(self.eta())}"

    def _part_name(self, count: int) -> str:
        k = min(self.index + 1, len(self.names))
        last = min(self.index + count, len(self.names))
        return f"part {k}/{len(self.names)}" if last <= k else f"parts {k}-{last}/{len(self.names)}"

    def start_part(self, label: str, *, unit_weight: float = 0.0, count: int = 1) -> None:
        """The next ``count`` parts, named ``label``, start; each unit its inner bars count
        (:func:`progress_bar` while this bar is open) weighs ``unit_weight``."""
        self.part_start = self.clock()
        self.label, self.unit_weight, self.part_weight_done = label, float(unit_weight), 0.0
        self._part_skipped = 0.0
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(f"{self._part_name(count)} {label}, ETA {format_seconds(self.eta())}")
        elif self.enabled:
            pct = 100.0 * self.done_weight / self.total if self.total else 0.0
            print(f"{self.desc}: {self._part_name(count)} {label}: {pct:.0f}% done by {self.unit}, "
                  f"{format_seconds(self.clock() - self.start)} so far, ETA {format_seconds(self.eta())}",
                  file=self.stream, flush=True)

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """The part named ``s`` starts (:meth:`start_part` with no inner weight)."""
        self.start_part(s)

    def advance(self, units: float, timed: bool = True) -> None:
        """``units`` of the running part's inner bars are done (``timed`` False: without taking
        time now, e.g. rows of a resumed run); never past the part's weight."""
        if self.index >= len(self.names) or self.unit_weight <= 0:
            return
        room = self.weights[self.names[self.index]] - self.part_weight_done
        w = max(0.0, min(units * self.unit_weight, room))
        self.part_weight_done += w
        self.done_weight += w
        if not timed:
            self.skipped_weight += w
            self._part_skipped += w
        if self._tqdm is not None and w > 0:
            self._tqdm.update(w)
            self._tqdm.set_postfix_str(f"{self.label}, ETA {format_seconds(self.eta())}", refresh=False)

    def update(self, n: int = 1) -> None:
        """The next ``n`` parts are done."""
        seconds = self.clock() - self.part_start
        weight = 0.0
        for _ in range(n):
            if self.index < len(self.names):
                weight += self.weights[self.names[self.index]]
                self.index += 1
        rest = max(0.0, weight - self.part_weight_done)  # what the inner bars did not count
        self.done_weight += rest
        if seconds <= 0.5 and self.part_weight_done == 0:  # reused: says nothing of the rate
            self.skipped_weight += rest
        elif weight - self._part_skipped > 0:
            self._segments.append((seconds, weight - self._part_skipped))
        self.part_weight_done, self.unit_weight, self._part_skipped = 0.0, 0.0, 0.0
        self.part_start = self.clock()
        if self._tqdm is not None:
            self._tqdm.update(rest)

    def close(self) -> None:
        """The final line (once)."""
        if self.closed:
            return
        self.closed = True
        if self in _ACTIVE:
            _ACTIVE.remove(self)
        if self._tqdm is not None:
            self._tqdm.close()
        elif self.enabled:
            print(f"{self.desc}: {self.index}/{len(self.names)} parts in "
                  f"{format_seconds(self.clock() - self.start)}", file=self.stream, flush=True)

    def __enter__(self) -> PartsProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
