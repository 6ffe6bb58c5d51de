"""Times for readings of a link format read from a file.

A link decoder stamps a reading with the message's own full time (RMC, ZDA, a frame's time)
or its time of day alone (GGA); a log line may also begin with the logger's own date and
time. Sentence times win: a logger's prefix clock is often local time, so its offset to
the sentences' UTC is taken from the first line that has both, and applied to lines that
have only the prefix. A reading with no time at all takes the last time known; readings
before any time is known wait for the first one.
"""

import math
import re
from collections.abc import Iterator
from datetime import UTC, datetime

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.imports.report import Report
from uuvtwin.imports.topics import Timed
from uuvtwin.live.reading import Reading

DAY = 86_400.0
_PREFIX_DATETIME = re.compile(
    rb"(\d{4})-(\d{2})-(\d{2})[ T_](\d{2}):(\d{2}):(\d{2}(?:[.,]\d+)?)(Z|[+-]\d{2}:?\d{2})?"
)
_PREFIX_EPOCH = re.compile(rb"^\s*(\d{9,10}(?:\.\d+)?)\b")
MAX_WAITING = 100_000
"""readings held before any time is known; past that they are dropped (and counted)"""


def prefix_time(prefix: bytes) -> float | None:
    """s since the epoch of a date-time (or an epoch number) at the start of a log line."""
    m = _PREFIX_DATETIME.search(prefix)
    if m is not None:
        year, month, day, hour, minute = (int(g) for g in m.groups()[:5])
        second = float(m.group(6).replace(b",", b"."))
        try:
            t = datetime(year, month, day, hour, minute, tzinfo=UTC).timestamp() + second
        except ValueError:
            return None
        zone = m.group(7)
        if zone and zone != b"Z":
            sign = -1 if zone[:1] == b"-" else 1
            digits = zone[1:].replace(b":", b"")
            t -= sign * (int(digits[:2]) * 3600 + int(digits[2:]) * 60)
        return t
    e = _PREFIX_EPOCH.match(prefix)
    return float(e.group(1)) if e is not None else None


DATE, LAST, PREFIX_OFFSET = range(3)
"""A clock's state, NaN where not known yet: s since the epoch of the last full time's
midnight UTC, the last time given, sentence UTC minus the prefix clock."""


@jit
def _times(
    time: np.ndarray, time_of_day: np.ndarray, prefix: np.ndarray, state: np.ndarray
) -> np.ndarray:
    """Each reading's time (NaN: none yet), from its own (NaN: none) and the state."""
    out = np.empty(len(time))
    date, last, offset = state[DATE], state[LAST], state[PREFIX_OFFSET]
    for i in range(len(time)):
        t, tod, p = time[i], time_of_day[i], prefix[i]
        if math.isfinite(t):
            date = t - t % DAY
            if p == p and offset != offset:
                offset = t - p
        elif tod == tod and date == date:
            t = date + tod
            if last == last and t < last - DAY / 2:
                t += DAY  # past midnight since the last dated sentence
                date += DAY
        elif p == p:
            if offset != offset and tod == tod:
                # a GGA and a prefix: the prefix's date, the sentence's time of day
                t = p - p % DAY + tod
                # the prefix may be local time: the nearest day to it
                t += DAY * np.rint((p - t) / DAY)
                offset = t - p
            else:
                t = p + (offset if offset == offset else 0.0)
        else:
            t = last
        out[i] = t
        if t == t:
            last = t
    state[DATE], state[LAST], state[PREFIX_OFFSET] = date, last, offset
    return out


class Clock:
    """Times for a stream's readings, in its order; the readings before any time wait for
    the first one."""

    def __init__(self, report: Report) -> None:
        self.report = report
        self.state = np.full(3, math.nan)
        self._waiting: list[Reading] = []

    def times(self, time: np.ndarray, time_of_day: np.ndarray, prefix: np.ndarray) -> np.ndarray:
        """Readings' times (NaN: no time known yet) from their own times, times of day and
        line prefixes' times (NaN: none)."""
        return _times(time, time_of_day, prefix, self.state)

    def place(self, readings: list[Reading], prefixes: list[float | None]) -> Iterator[Timed]:
        """The readings (in the stream's order) with their times; those before any time
        wait for the first one. ``prefixes``: each one's line prefix's time."""
        nan = math.nan
        times = self.times(
            np.array([nan if r.time is None else r.time for r in readings]),
            np.array([nan if r.time_of_day is None else r.time_of_day for r in readings]),
            np.array([nan if p is None else p for p in prefixes]),
        ).tolist()
        for t, reading in zip(times, readings, strict=True):
            if t != t:
                if len(self._waiting) < MAX_WAITING:
                    self._waiting.append(reading)
                else:
                    self.report.problem("start", "a reading before any time in the log: dropped")
                continue
            if self._waiting:
                self.report.note("readings before the log's first time take that time")
                for r in self._waiting:
                    yield t, r
                self._waiting.clear()
            yield t, reading

    def close(self) -> None:
        if self._waiting:
            self.report.problem("end", f"{len(self._waiting)} readings with no time in the log")
            self._waiting.clear()
