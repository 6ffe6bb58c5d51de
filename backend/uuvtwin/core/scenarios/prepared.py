"""A scenario turned into the compiled kernels' inputs, once per run.

A run is a pure function of (scenario, seed): the seed is split into independent streams
for the current, the waves, the seabed, the sensors, the camera, the navigation and the
faults, so adding a random component elsewhere never changes these.
"""

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from uuvtwin.core.control.autopilot import Autopilot, autopilot
from uuvtwin.core.control.guidance import Path
from uuvtwin.core.environment.current import CurrentProcess, CurrentSettings
from uuvtwin.core.environment.sea import Sea, sea
from uuvtwin.core.environment.seabed import Seabed, seabed_from_settings
from uuvtwin.core.environment.waves import wave_field
from uuvtwin.core.scenarios.clearance import check_clearance
from uuvtwin.core.scenarios.mission import MissionLaw, plan
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.vehicle.dynamics import STATE_SIZE, VehicleModel, vehicle_model


@dataclass
class Prepared:
    """A scenario turned into the compiled kernels' inputs."""

    model: VehicleModel
    ocean: Sea
    path: Path
    autopilot: Autopilot
    law: MissionLaw
    current: CurrentProcess
    """The current at t = 0 (a flight draws its steps' from a copy)."""
    dt: float
    steps: int
    x0: np.ndarray
    seabed: Seabed

    @cached_property
    def currents(self) -> np.ndarray:
        """(steps + 1, 3) the current at every step of the run, drawn whole (a flight draws
        only its window's: :func:`draw_current`)."""
        return draw_current(copy.deepcopy(self.current), (), 0, self.steps + 1, self.dt)


def draw_current(
    process: CurrentProcess,
    changes: Sequence[tuple[int, CurrentSettings]],
    k_from: int,
    k_to: int,
    dt: float,
) -> np.ndarray:
    """(k_to - k_from, 3) the current at steps k_from..k_to-1 from ``process`` standing at
    step k_from (moved on to k_to), its settings changed at the steps of ``changes``
    (ascending) that fall in that span. The current is the same drawn in any spans: each
    step draws its own two normals."""
    out = np.empty((k_to - k_from, 3))
    k = k_from
    for k_change, settings in [*changes, (k_to, None)]:
        if not k_from <= k_change < k_to and settings is not None:
            continue
        out[k - k_from : k_change - k_from] = process.sample(dt, k_change - k)
        if settings is not None:
            process.update_settings(settings)
        k = k_change
    return out


def streams(seed: int) -> dict[str, np.random.Generator]:
    names = ("current", "waves", "seabed", "sensors", "camera", "navigation", "faults")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {n: np.random.default_rng(c) for n, c in zip(names, children, strict=True)}


def initial_state(scenario: Scenario) -> np.ndarray:
    x = np.zeros(STATE_SIZE)
    x[0:3] = scenario.initial.position
    x[3:6] = scenario.initial.attitude
    x[6:12] = scenario.initial.velocity
    x[12] = scenario.initial.propeller
    return x


def prepare(scenario: Scenario, seed: int) -> Prepared:
    # model_copy(update=...) skips the validators: a duration set that way is checked here
    Scenario.model_validate(scenario.model_dump())
    rng = streams(seed)
    x0 = initial_state(scenario)
    n_steps = round(scenario.duration / scenario.dt)
    vehicle = scenario.vehicle
    path, law = plan(scenario, x0)
    environment = scenario.environment
    seabed = seabed_from_settings(environment.seabed, rng["seabed"])
    check_clearance(scenario, seabed)
    return Prepared(
        model=vehicle_model(vehicle),
        ocean=sea(wave_field(environment.waves, rng["waves"])),
        path=path,
        autopilot=autopilot(scenario.autopilot, vehicle, scenario.dt),
        law=law,
        current=CurrentProcess(environment.current, rng["current"]),
        dt=scenario.dt,
        steps=n_steps,
        x0=x0,
        seabed=seabed,
    )
