"""Progress output that suits where stderr goes.

On a terminal: tqdm's bars. Written to a file or a pipe (CI logs, ``2> log.txt``, ``| tee``): one
plain line every ``interval`` seconds and one at the end, with no carriage returns or cursor
codes; a bar redrawn ten times a second otherwise fills a log with ~100 KB of them.

- :func:`progress_bar` counts units (trials) of one job: ``update(n)``, ``set_postfix_str``,
  ``close()``, and a context manager, like tqdm's.
- :class:`PartsProgress` is the outer bar of a job made of parts of very different sizes (the
  parts of ``grasp-cell reproduce``): each part carries a weight (its number of trials, say), and
  the fraction done and the ETA are by weight, not by the count of parts.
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
        if final:
            text = f"{head}, {format_seconds(elapsed)}"
        else:
            text = f"{head}, {self.rate():.2f} {self.unit}s/s, ETA {format_seconds(self.eta())}"
        return f"{text} [{self.postfix}]" if self.postfix else text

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
    if _is_terminal(stream):
        return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream,
                    dynamic_ncols=True, position=position)
    return PlainBar(total, desc, initial=initial, unit=unit, stream=stream, interval=interval)


class PartsProgress:
    """The outer bar of a job made of weighted parts, done in the order of ``weights``.

    ``update(n)`` marks the next ``n`` parts done; ``set_postfix_str(label)`` names the part that
    starts. The fraction done and the ETA are by weight: with weights in trials, a part of 10
    trials counts for a hundredth of one of 1000. On a terminal a tqdm bar over the total weight;
    otherwise one plain line when a part starts and one at the end (the parts' own bars print
    their lines in between). Parts that finish at once (reused from an earlier run) do not
    count towards the rate.
    """

    def __init__(self, weights: Mapping[str, float], desc: str = "reproduce", *,
                 enabled: bool = True, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.weights = {k: max(0.0, float(v)) for k, v in weights.items()}
        self.names = list(self.weights)
        self.total = sum(self.weights.values())
        self.desc, self.enabled = desc, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.index = 0  # parts done
        self.done_weight = 0.0
        self.timed_weight = 0.0  # weight of the parts that took time, for the rate
        self.timed_seconds = 0.0
        self.start = self.part_start = clock()
        self.closed = False
        self._tqdm = None
        if enabled and _is_terminal(self.stream):
                self._tqdm = tqdm(total=self.total, desc=desc, unit="trial", file=self.stream,
                              dynamic_ncols=True, position=0,
                              bar_format="{l_bar}{bar}| {percentage:3.0f}% [{elapsed}<{remaining}{postfix}]")

    def eta(self) -> float:
        """Seconds left: the remaining weight at the rate of the parts that took time."""
        if self.timed_weight <= 0:
            return math.inf
        return (self.total - self.done_weight) * self.timed_seconds / self.timed_weight

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """The part named ``s`` starts."""
        self.part_start = self.clock()
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(s, refresh=refresh)
        elif self.enabled:
            k = min(self.index + 1, len(self.names))
            pct = 100.0 * self.done_weight / self.total if self.total else 0.0
            print(f"{self.desc}: part {k}/{len(self.names)} {s}: {pct:.0f}% done by trials, "
                  f"{format_seconds(self.clock() - self.start)} so far, ETA {format_seconds(self.eta())}",
                  file=self.stream, flush=True)

    def update(self, n: int = 1) -> None:
        """The next ``n`` parts are done."""
        seconds = self.clock() - self.part_start
        weight = 0.0
        for _ in range(n):
            if self.index < len(self.names):
                weight += self.weights[self.names[self.index]]
                self.index += 1
        self.done_weight += weight
        if seconds > 0.5 and weight > 0:  # a reused part takes no time: it says nothing of the rate
            self.timed_weight += weight
            self.timed_seconds += seconds
        self.part_start = self.clock()
        if self._tqdm is not None:
            self._tqdm.update(weight)

    def close(self) -> None:
        """The final line (once)."""
        if self.closed:
            return
        self.closed = True
        if self._tqdm is not None:
            self._tqdm.close()
        elif self.enabled:
            print(f"{self.desc}: {self.index}/{len(self.names)} parts in "
                  f"{format_seconds(self.clock() - self.start)}", file=self.stream, flush=True)

    def __enter__(self) -> PartsProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
