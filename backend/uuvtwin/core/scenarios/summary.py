"""What a run's summary says: the mission's figures, the outcome, the navigation's; made from
the run's tally (:mod:`.tally`), whether its rows were flown in a moving window or kept."""

import math
from typing import Any

import numpy as np

from uuvtwin.core.faults import fault_events
from uuvtwin.core.navigation.modes import NAMES
from uuvtwin.core.scenarios.flight import Flight
from uuvtwin.core.scenarios.mission import G_COURSE, G_CROSSED, G_HEADING, G_RADIAL, G_T_CROSS
from uuvtwin.core.scenarios.models import DockingMission, Scenario, SpiralMission
from uuvtwin.core.scenarios.navigated import S_EVENTS
from uuvtwin.core.scenarios.outcome import outcome
from uuvtwin.core.scenarios.tally import Tally


def navigation_summary(flight: Flight, tally: Tally) -> dict[str, Any]:
    """Mode hand-overs and estimate errors (null when the run flew on the true state)."""
    nav = flight.navigation
    events = fault_events(flight.faults)
    if nav is None:
        return {
            "nav_mode_transitions": None,
            "max_position_error_m": None,
            "final_estimate_error_m": None,
            "fault_events": events,
        }
    n = int(nav.mem.status[S_EVENTS])
    transitions = [
        {"t_s": float(t), "mode": NAMES[int(mode)], "distance_m": float(d)}
        for t, mode, d in nav.mem.events[:n]
    ]
    per_mode = {NAMES[mode]: tally.error_max[mode] for mode in NAMES if mode in tally.error_max}
    return {
        "nav_mode_transitions": transitions,
        "max_position_error_m": per_mode,
        "final_estimate_error_m": tally.error_last,
        "camera_messages": tally.camera_messages,
        "camera_detections": tally.camera_detections,
        "fault_events": events,
    }


def summarise(
    scenario: Scenario, seed: int, tally: Tally, g: np.ndarray, wall: float
) -> dict[str, Any]:
    mission = scenario.mission
    t_end = tally.t_last
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": seed,
        "sim_time_s": t_end,
        "wall_time_s": wall,
        "real_time_factor": t_end / wall if wall > 0 else None,
        "finite": tally.finite,
        "docked": None,
        "time_to_dock_s": None,
        "terminal_radial_error_m": None,
        "terminal_heading_error_deg": None,
        "tracking_rms_m": None,
        "tracking_max_m": None,
        "max_depth_m": tally.max_depth,
    }
    summary["outcome"], summary["outcome_reason"] = outcome(scenario, g, tally)
    if isinstance(mission, DockingMission):
        crossed = bool(g[G_CROSSED])
        docked = summary["outcome"] == "docked"
        summary["docked"] = docked
        summary["terminal_course_error_deg"] = None
        if crossed:
            summary["time_to_dock_s"] = float(g[G_T_CROSS]) if docked else None
            summary["terminal_radial_error_m"] = float(g[G_RADIAL])
            summary["terminal_heading_error_deg"] = math.degrees(g[G_HEADING])
            summary["terminal_course_error_deg"] = math.degrees(g[G_COURSE])
    else:
        assert isinstance(mission, SpiralMission)
        tracking = tally.tracking
        assert tracking is not None
        if tracking.t_start is not None:
            if tracking.count:
                summary["tracking_rms_m"] = tracking.rms()
                summary["tracking_max_m"] = tracking.worst
            summary["spiral_start_s"] = tracking.t_start
    return summary
