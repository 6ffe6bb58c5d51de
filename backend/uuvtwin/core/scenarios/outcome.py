"""How a run ended, and why: one word for a campaign to count, one sentence for a person.

Docking: ``docked``; ``missed_funnel`` (crossed the entry plane off the funnel), ``heading``
(in the funnel, too crooked), ``left_area`` (outside the box around the start and the dock
grown by the mission's area margin: the run stops there), ``timeout`` (still flying when the
time ran out), ``diverged`` (the state stopped being finite). A spiral is ``completed`` or
``diverged``.

What a funnel dock accepts. The cone guides a nose that arrives inside its mouth on a course
close to the axis; what it cannot take is a hull that hits the mouth's rim. A vehicle that
crabs into a cross-current at an angle beta to its course has its hull swept sideways: the
section a distance x aft of the nose passes the entry plane x sin(beta) off the nose's track,
with its radius r(x) (the Myring profile) foreshortened to r(x) cos(beta). So it docks when
the nose is within the funnel radius, its course within ``max_heading_error`` of the axis, and
the nose's radial error plus max_x (x sin(beta) + r(x) cos(beta)) fits inside the dock's
mouth (``environment.dock.funnel_radius``; the nose's offset and the crab's counted on the
same side, the worst case). For the REMUS (1.33 m, 0.19 m) in the 0.5 m mouth that allows
a crab of 17 deg on the axis, 13 deg at 0.1 m off it.
"""

import math

import numpy as np

from uuvtwin.core.scenarios.mission import G_COURSE, G_CROSSED, G_HEADING, G_RADIAL
from uuvtwin.core.scenarios.models import DockingMission, Scenario
from uuvtwin.core.scenarios.tally import Tally
from uuvtwin.core.vehicle.hull import myring_radius
from uuvtwin.core.vehicle.remus100 import VehicleSettings

Area = tuple[float, float, float, float]
"""m, north_min, north_max, east_min, east_max."""

OUTCOMES = ("docked", "missed_funnel", "heading", "left_area", "timeout", "diverged", "completed")


def operating_area(scenario: Scenario) -> Area | None:
    """The docking's operating area (None for other missions)."""
    mission = scenario.mission
    if not isinstance(mission, DockingMission):
        return None
    (n0, e0, _), (n1, e1, _) = scenario.initial.position, mission.dock_position
    margin = mission.area_margin
    return (min(n0, n1) - margin, max(n0, n1) + margin, min(e0, e1) - margin, max(e0, e1) + margin)


def outside(area: Area | None, north: float, east: float) -> bool:
    if area is None:
        return False
    return not (area[0] <= north <= area[1] and area[2] <= east <= area[3])


def hull_sweep(vehicle: VehicleSettings, crab: float) -> float:
    """m, how far off the nose's track the hull reaches as it passes a plane square to the
    track, the hull yawed by ``crab`` (rad) to it: max_x (x sin(crab) + r(x) cos(crab))."""
    x = np.linspace(0.0, vehicle.length, 1001)
    r = myring_radius(vehicle, x)
    return float(np.max(x * abs(math.sin(crab)) + r * math.cos(crab)))


def outcome(scenario: Scenario, g: np.ndarray, tally: Tally) -> tuple[str, str]:
    """(outcome, reason) of a run from its guidance memory g and its trace's tally."""
    mission = scenario.mission
    if not tally.finite:
        when = tally.t_last if tally.t_unfinite is None else tally.t_unfinite
        return "diverged", f"the vehicle's state stopped being finite at t = {when:.1f} s"
    if not isinstance(mission, DockingMission):
        return "completed", f"flew the {scenario.duration:g} s"
    if g[G_CROSSED]:
        radial, heading = float(g[G_RADIAL]), math.degrees(g[G_HEADING])
        course = math.degrees(g[G_COURSE])
        limit = math.degrees(mission.max_heading_error)
        if radial > mission.funnel_radius:
            return "missed_funnel", (
                f"the nose crossed the entry plane {radial:.2f} m off the axis (funnel "
                f"{mission.funnel_radius:g} m), heading {heading:.1f} deg off"
            )
        if course > limit:
            return "heading", (
                f"the nose entered the funnel {radial:.2f} m off the axis but on a course "
                f"{course:.1f} deg off the dock's axis (at most {limit:g} deg)"
            )
        mouth = scenario.environment.dock.funnel_radius
        reach = radial + hull_sweep(scenario.vehicle, float(g[G_HEADING]))
        if reach > mouth:
            return "heading", (
                f"the hull, {heading:.1f} deg off the dock's heading and {radial:.2f} m off the "
                f"axis, reaches {reach:.2f} m from it: it hits the {mouth:g} m mouth's rim"
            )
        return "docked", (
            f"entered {radial:.2f} m off the axis, heading {heading:.1f} deg and course "
            f"{course:.1f} deg off it"
        )
    distance, when = tally.closest
    nearest = f"closest {distance:.1f} m from the entry at t = {when:.0f} s"
    area = operating_area(scenario)
    if outside(area, float(tally.eta_last[0]), float(tally.eta_last[1])):
        return "left_area", (
            f"left the operating area (the start and the dock +- {mission.area_margin:g} m) "
            f"at t = {tally.t_last:.0f} s; {nearest}"
        )
    return "timeout", (f"no entry into the dock within the {scenario.duration:g} s; {nearest}")
