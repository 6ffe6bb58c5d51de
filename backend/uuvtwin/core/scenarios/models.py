"""The scenario: everything a run needs besides its seed, as one JSON-editable model.

Scenario = vehicle + environment + autopilot + initial state + mission. The same models
validate REST bodies and the web forms, and export JSON Schema into ``protocol/``.
"""

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core.control.autopilot import AutopilotSettings
from uuvtwin.core.environment.current import CurrentSettings
from uuvtwin.core.environment.seabed import SeabedSettings
from uuvtwin.core.environment.waves import WaveSettings
from uuvtwin.core.faults import Fault
from uuvtwin.core.navigation.eskf import FilterSettings
from uuvtwin.core.navigation.modes import ModeSettings
from uuvtwin.core.sensors.camera import CameraSettings
from uuvtwin.core.sensors.depth import DepthSettings
from uuvtwin.core.sensors.dock import DockSettings
from uuvtwin.core.sensors.dvl import DvlSettings
from uuvtwin.core.sensors.gps import GpsSettings
from uuvtwin.core.sensors.imu import ImuSettings
from uuvtwin.core.sensors.optics import DockLight, WaterOptics
from uuvtwin.core.sensors.photodetector import PhotodetectorSettings
from uuvtwin.core.sensors.usbl import UsblSettings
from uuvtwin.core.vehicle.remus100 import VehicleSettings

Vec3 = tuple[float, float, float]


MAX_DURATION = 3600.0
"""s, the longest run: a docking from 5 km at 1.5 m/s, with room to spare."""
MAX_FAULTS = 16
MAX_STEPS = 360_000
"""duration / dt at most. A session's flight holds a window of its rows whatever its
duration; :func:`uuvtwin.core.scenarios.run.simulate` (the CLI, a campaign's runs) still
puts the whole trace together for its caller: ~0.4 kB a step, ~150 MB at the bound."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class EnvironmentSettings(Strict):
    current: CurrentSettings = CurrentSettings()
    waves: WaveSettings = WaveSettings()
    seabed: SeabedSettings = SeabedSettings()
    water: WaterOptics = WaterOptics()
    dock: DockSettings = Field(
        DockSettings(),
        description="the dock's sway and light offset; its position and heading are the "
        "docking mission's dock_position and dock_heading",
    )
    light: DockLight = DockLight()


class SensorSettings(Strict):
    imu: ImuSettings = ImuSettings()
    dvl: DvlSettings = DvlSettings()
    depth: DepthSettings = DepthSettings()
    gps: GpsSettings = GpsSettings()
    usbl: UsblSettings = UsblSettings()
    camera: CameraSettings = CameraSettings()
    photodetector: PhotodetectorSettings = PhotodetectorSettings()


class NavigationSettings(Strict):
    enabled: bool = Field(
        False, description="fly on the navigation's estimate (true) or on the true state"
    )
    filter: FilterSettings = FilterSettings()
    modes: ModeSettings = ModeSettings()
    camera_noise: float = Field(0.002, gt=0, description="rad, bearing noise the filter assumes")
    photodetector_noise: float = Field(
        0.003, gt=0, description="rad, bearing noise the filter assumes"
    )


class InitialState(Strict):
    position: Vec3 = Field((0.0, 0.0, 0.0), description="m, NED [north, east, down]")
    attitude: Vec3 = Field((0.0, 0.0, 0.0), description="rad, [roll phi, pitch theta, yaw psi]")
    velocity: tuple[float, float, float, float, float, float] = Field(
        (0.0,) * 6, description="body velocity nu = [u, v, w] m/s, [p, q, r] rad/s"
    )
    propeller: float = Field(0.0, description="rad/s, initial propeller speed")

    @model_validator(mode="after")
    def _pitch_away_from_gimbal_lock(self) -> "InitialState":
        if abs(self.attitude[1]) >= math.radians(80):
            raise ValueError("initial pitch attitude[1] must be within +-80 deg (Euler angles)")
        return self


class SpiralMission(Strict):
    """Paper Sec. 4.1: a straight run to the spiral's start, then eqs. 44-46."""

    kind: Literal["spiral"] = "spiral"
    center: tuple[float, float] = Field((48.0, 15.0), description="m, [north, east] (eqs. 44-45)")
    radius: float = Field(13.5, gt=0, description="m (eqs. 44-45)")
    angular_rate: float = Field(math.pi / 33, description="rad/s, pi/33 (eqs. 44-45)")
    descent_rate: float = Field(13.5 / 66, description="m/s, depth increase (eq. 46)")
    depth0: float = Field(0.0, description="m, depth at the spiral's start")
    lead_in: float = Field(30.0, gt=0, description="m, straight leg along the tangent before it")
    settle_time: float = Field(30.0, ge=0, description="s after the start excluded from the RMS")


class DockingMission(Strict):
    """Paper Sec. 4.2: from the surface at the origin into a dock at 25 m depth."""

    kind: Literal["docking"] = "docking"
    dock_position: Vec3 = Field(
        (1000.0, 1000.0, 25.0), description="m, NED centre of the dock's entry plane"
    )
    dock_heading: float | None = Field(
        None,
        description="rad, direction of the dock's axis; null = the bearing from the start to "
        "the dock (the paper's 45 deg)",
    )
    funnel_radius: float = Field(0.5, gt=0, description="m, success: radial error at entry")
    max_heading_error: float = Field(
        math.radians(10), gt=0, description="rad, success: heading error at entry"
    )
    approach_speed: float = Field(1.5, gt=0, description="m/s, speed of the target point")
    acceleration_time: float = Field(10.0, ge=0, description="s, target point's speed ramp")
    descent_angle: float = Field(
        math.radians(10), gt=0, lt=math.pi / 2, description="rad, glide slope to dock depth"
    )
    final_leg: float = Field(150.0, gt=0, description="m, straight run on the dock axis")
    turn_radius: float = Field(
        30.0, gt=0, description="m, radius of the planned turns onto the dock's axis"
    )
    dock_reach: float = Field(
        5.0,
        gt=0,
        description="m, off the axis within which crossing the entry plane reaches the dock "
        "(the run ends, docked or not); farther off the vehicle flies on",
    )
    area_margin: float = Field(
        300.0,
        gt=0,
        description="m, the operating area: the box around the start and the dock grown by "
        "this; a vehicle outside it has left the area and the run ends",
    )


Mission = Annotated[SpiralMission | DockingMission, Field(discriminator="kind")]


class Scenario(Strict):
    name: str = Field("custom", description="preset name or a user's label")
    dt: float = Field(0.02, gt=0, le=0.1, description="s, integration and control step")
    duration: float = Field(
        600.0, gt=0, le=MAX_DURATION, description="s, simulated time limit (at most 3600 s)"
    )
    wave_sample_period: float = Field(
        0.1,
        gt=0,
        le=1.0,
        description="s, the waves' orbital velocity is sampled at this period and "
        "interpolated linearly (wave periods are seconds)",
    )
    vehicle: VehicleSettings = VehicleSettings()
    environment: EnvironmentSettings = EnvironmentSettings()
    autopilot: AutopilotSettings = AutopilotSettings()
    initial: InitialState = InitialState()
    mission: Mission = DockingMission()
    sensors: SensorSettings = SensorSettings()
    navigation: NavigationSettings = NavigationSettings()
    faults: list[Fault] = Field(
        default_factory=list,
        max_length=MAX_FAULTS,
        description="what breaks during the run, each with its window (see core/faults.py)",
    )

    @model_validator(mode="after")
    def _fits_and_makes_sense(self) -> "Scenario":
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise ValueError(
                f"duration / dt = {self.duration:g} s / {self.dt:g} s = {steps:.0f} steps, more "
                f"than the {MAX_STEPS} a run may hold: shorten duration or lengthen dt"
            )
        seabed = self.environment.seabed
        # the synthetic seabed lies within mean_depth +- relief: deeper than that is rock
        floor = seabed.mean_depth + seabed.relief if seabed.source == "synthetic" else math.inf
        if self.initial.position[2] >= floor:
            raise ValueError(
                f"initial.position depth {self.initial.position[2]:g} m is below the seabed "
                f"(the synthetic seabed is at most {floor:g} m deep)"
            )
        if isinstance(self.mission, DockingMission):
            self._check_dock(self.mission, floor)
        else:
            for i, fault in enumerate(self.faults):
                if fault.by_distance:
                    raise ValueError(
                        f"faults[{i}] ({fault.kind}): a window by distance needs a dock "
                        "(a docking mission)"
                    )
        return self

    def _check_dock(self, mission: DockingMission, floor: float) -> None:
        mouth = self.environment.dock.funnel_radius
        depth = mission.dock_position[2]
        if depth <= mouth:
            where = "above the surface" if depth < 0 else "breaks the surface"
            raise ValueError(
                f"mission.dock_position depth {depth:g} m: the dock's mouth (radius "
                f"{mouth:g} m) {where}; it must be deeper than {mouth:g} m"
            )
        if depth + mouth >= floor:
            raise ValueError(
                f"mission.dock_position depth {depth:g} m puts the dock's mouth (radius "
                f"{mouth:g} m) into the seabed (the synthetic seabed is at most {floor:g} m deep)"
            )
        if mission.funnel_radius > mouth:
            raise ValueError(
                f"mission.funnel_radius {mission.funnel_radius:g} m is larger than the dock's "
                f"funnel (environment.dock.funnel_radius {mouth:g} m): a vehicle that far off "
                "the axis hits the dock's rim"
            )
