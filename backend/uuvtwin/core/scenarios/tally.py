"""What a run's summary needs from its trace, taken block by block as the flight's window
hands its rows on (:data:`uuvtwin.core.scenarios.flight.Taker`): a few numbers, whatever
the run's duration. The summary (:mod:`.summary`, :mod:`.outcome`) reads only these, so a
run flown in a moving window and a whole trace give the same summary, bit for bit.

Every figure is the one the whole trace gave: maxima and the first or last row are the same
numbers taken in blocks; the spiral's tracking RMS is numpy's mean of the squared errors,
whose pairwise order :class:`PairwiseSum` repeats for the rows it knows will come.
"""

import math
from collections.abc import Generator
from dataclasses import dataclass, field

import numpy as np

from uuvtwin.core.scenarios.flight import Flight
from uuvtwin.core.scenarios.models import DockingMission, Scenario, SpiralMission
from uuvtwin.core.scenarios.trace import Trace, rows_of
from uuvtwin.core.sensors import image_nav

BLOCK = 128
"""numpy's PW_BLOCKSIZE: add.reduce adds up to this many values in one loop of its own."""


class PairwiseSum:
    """The sum ``np.add.reduce`` makes of n float64 values, given a few at a time: numpy halves
    the values (at a multiple of 8) until at most :data:`BLOCK` are left, adds those with its
    own loop (done here by numpy itself) and the halves' sums pairwise. Holds one block and
    the tree's path, O(log n)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.fed = 0
        self.total: float | None = 0.0 if n == 0 else None
        """The sum once all n values are in."""
        self._leaf = np.empty(min(n, BLOCK))
        self._filled = 0
        self._tree = self._node(n)
        self._want = next(self._tree) if n else 0

    def _node(self, n: int) -> Generator[int, float, float]:
        if n <= BLOCK:
            return (yield n)
        half = n // 2
        half -= half % 8
        left = yield from self._node(half)
        right = yield from self._node(n - half)
        return left + right

    def add(self, values: np.ndarray) -> None:
        if self.fed + values.shape[0] > self.n:
            raise ValueError(f"{self.fed + values.shape[0]} values for a sum of {self.n}")
        self.fed += values.shape[0]
        i = 0
        while i < values.shape[0]:
            take = min(self._want - self._filled, values.shape[0] - i)
            self._leaf[self._filled : self._filled + take] = values[i : i + take]
            self._filled += take
            i += take
            if self._filled == self._want:
                leaf = float(np.add.reduce(self._leaf[: self._want]))
                self._filled = 0
                try:
                    self._want = self._tree.send(leaf)
                except StopIteration as done:
                    self.total = done.value


@dataclass
class Tracking:
    """A spiral's tracking error from ``settle_time`` after its start to the run's end."""

    settle_time: float
    last_step: int
    """The run's last step: the rows the RMS will be over are known once the first comes."""
    t_start: float | None = None
    count: int = 0
    worst: float = -math.inf
    sum: PairwiseSum | None = None
    plain: float = 0.0
    """The same squares added block by block: the RMS of a run cut short (diverged), whose
    rows are fewer than planned (numpy's order is then unknown: the last bits may differ)."""

    def take(self, block: Trace, k_from: int) -> None:
        started = np.flatnonzero(np.isfinite(block.desired[:, 0]))
        if not started.size:
            return
        if self.t_start is None:
            self.t_start = float(block.t[started[0]])
        window = started[block.t[started] >= self.t_start + self.settle_time]
        if not window.size:
            return
        if self.sum is None:
            self.sum = PairwiseSum(self.last_step - (k_from + int(window[0])) + 1)
        err = np.linalg.norm(block.eta[window, 0:3] - block.desired[window], axis=1)
        squares = err**2
        if self.sum.fed + squares.shape[0] <= self.sum.n:
            self.sum.add(squares)
        self.plain += float(np.add.reduce(squares))
        self.count += squares.shape[0]
        self.worst = float(np.maximum(self.worst, np.max(err)))  # NaN stays, as in np.max

    def rms(self) -> float | None:
        if not self.count:
            return None
        assert self.sum is not None
        exact = self.sum.total is not None and self.sum.n == self.count
        total = self.sum.total if exact and self.sum.total is not None else self.plain
        return math.sqrt(total / self.count)


@dataclass
class Tally:
    """The summary's figures of the rows handed on so far (a flight's taker: :meth:`take`)."""

    entry: np.ndarray | None
    """The dock's entry (NED), for a docking's closest approach."""
    tracking: Tracking | None
    t_last: float = 0.0
    eta_last: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    finite: bool = True
    t_unfinite: float | None = None
    """When eta first stopped being finite."""
    max_depth: float = math.nan
    closest: tuple[float, float] = (math.inf, 0.0)
    """A docking's least distance to the entry (m) and when (s): the first of equals."""
    error_max: dict[int, float] = field(default_factory=dict)
    """Per navigation mode, the largest estimate position error (m)."""
    error_last: float = math.nan
    camera_messages: int = 0
    camera_detections: int = 0
    _camera_seen: int = 0

    def take(self, flight: Flight, k_from: int, k_to: int) -> None:
        block = rows_of(flight, k_from, k_to)
        eta = block.eta
        self.t_last = float(block.t[-1])
        self.eta_last = eta[-1].copy()
        finite_eta = np.all(np.isfinite(eta), axis=1)
        if self.t_unfinite is None and not finite_eta.all():
            self.t_unfinite = float(block.t[np.flatnonzero(~finite_eta)[0]])
        self.finite = bool(
            self.finite
            and finite_eta.all()
            and np.all(np.isfinite(block.nu))
            and np.all(np.isfinite(block.u))
        )
        depth = eta[:, 2]
        if not np.isnan(depth).all():
            deepest = float(np.nanmax(depth))
            self.max_depth = deepest if math.isnan(self.max_depth) else max(self.max_depth, deepest)
        if self.entry is not None:
            distance = np.linalg.norm(eta[:, 0:3] - self.entry, axis=1)
            i = int(np.argmin(distance))
            if distance[i] < self.closest[0]:
                self.closest = (float(distance[i]), float(block.t[i]))
        if self.tracking is not None:
            self.tracking.take(block, k_from)
        nav = flight.navigation
        if nav is None:
            return
        error = np.linalg.norm(block.estimate[:, 0:3] - eta[:, 0:3], axis=1)
        for mode in np.unique(block.mode).tolist():
            worst = np.max(error[block.mode == mode])
            before = self.error_max.get(int(mode), worst)
            self.error_max[int(mode)] = float(np.maximum(before, worst))
        self.error_last = float(error[-1])
        new = nav.camera_messages[self._camera_seen - nav.camera_first :]
        self.camera_messages += len(new)
        self.camera_detections += sum(int(m[image_nav.VALID]) for m in new)
        self._camera_seen += len(new)


def tally_for(scenario: Scenario, flight: Flight) -> Tally:
    """An empty tally for the flight of ``scenario``, its taker."""
    mission = scenario.mission
    entry = np.array(mission.dock_position) if isinstance(mission, DockingMission) else None
    tracking = (
        Tracking(mission.settle_time, flight.n) if isinstance(mission, SpiralMission) else None
    )
    tally = Tally(entry=entry, tracking=tracking)
    flight.takers.append(tally.take)
    return tally
