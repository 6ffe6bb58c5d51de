"""What may change while a flight is under way: the current's bounds and the autopilot.

A change acts from the flight's next step on. The run stays a pure function of its inputs:
(scenario, seed, and the list of changes with the step each acts from) reproduces it, because
the current's random draws are the same ones, only bounded differently from that step.
"""

from collections.abc import Sequence

from uuvtwin.core.control.autopilot import AutopilotSettings, autopilot
from uuvtwin.core.environment.current import CurrentSettings
from uuvtwin.core.scenarios.flight import Flight, draw_window_current
from uuvtwin.core.scenarios.models import Scenario


def change_current(flight: Flight, changes: Sequence[tuple[int, CurrentSettings]]) -> int:
    """Redraw the current from the flight's next sample on, with every change so far
    (the last one new); returns the step it acts from."""
    flight.current_changes = list(changes)
    draw_window_current(flight)
    return changes[-1][0]


def change_autopilot(flight: Flight, scenario: Scenario, settings: AutopilotSettings) -> None:
    """New rules, ranges and gains from the next step; the PID memory (integrals, last
    errors, gains) carries on so the change is bumpless where the gains allow."""
    flight.prep.autopilot = autopilot(settings, scenario.vehicle, scenario.dt)


def next_sample(flight: Flight) -> int:
    """The first current sample a change may alter between two calls of :func:`flight.advance`:
    sample k already ended the last step, so the water would jump if it changed."""
    return flight.k + 1
