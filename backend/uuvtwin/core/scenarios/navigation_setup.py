"""What a flight on the estimate carries: the compiled sensor suite, the filter started near
the truth, its memory and the sensors' logs.
"""

from dataclasses import dataclass

import numpy as np

from uuvtwin.core.geodesy import DEFAULT_ORIGIN
from uuvtwin.core.navigation.eskf import initial_covariance, nav_filter
from uuvtwin.core.navigation.eskf import new_workspace as new_nav_workspace
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.navigated import MAX_EVENTS, Navigator, NavMemory, Suite, new_status
from uuvtwin.core.scenarios.prepared import Prepared, streams
from uuvtwin.core.sensors import depth as depth_sensor
from uuvtwin.core.sensors import dvl as dvl_sensor
from uuvtwin.core.sensors import gps as gps_sensor
from uuvtwin.core.sensors import imu as imu_sensor
from uuvtwin.core.sensors import photodetector as photo_sensor
from uuvtwin.core.sensors import usbl as usbl_sensor
from uuvtwin.core.sensors.camera import CameraSettings
from uuvtwin.core.sensors.depth import compile_depth
from uuvtwin.core.sensors.dock import compile_dock, light_position
from uuvtwin.core.sensors.dvl import compile_dvl
from uuvtwin.core.sensors.gps import compile_gps
from uuvtwin.core.sensors.imu import compile_imu, imu_bias_init
from uuvtwin.core.sensors.ins import ins_init_from_truth
from uuvtwin.core.sensors.optics import compile_optics
from uuvtwin.core.sensors.photodetector import compile_photodetector
from uuvtwin.core.sensors.usbl import compile_usbl


@dataclass
class Navigation:
    """What a flight on the estimate carries besides the truth loop's state."""

    suite: Suite
    nav: Navigator
    mem: NavMemory
    rng: np.random.Generator
    camera_rng: np.random.Generator
    camera: CameraSettings
    camera_sigma: float
    camera_messages: list[np.ndarray]
    """The camera's messages since the flight's window last moved (its takers had the rest)."""
    images: list[tuple[np.ndarray, np.ndarray]] | None = None
    """When a list: each camera message's (image, message), for a recorder to drain."""
    camera_done: int = -1
    """The step of the last camera message fused."""
    camera_first: int = 0
    """How many messages came before ``camera_messages[0]``."""


def _every(rate: float, dt: float) -> int:
    return max(1, round(1.0 / (rate * dt)))


def _log(n_steps: int, every: int, size: int) -> np.ndarray:
    # the window's steps k0..k0+n hold samples k0 // every .. (k0 + n) // every
    return np.full((n_steps // every + 2, size), np.nan)


def navigation_for(scenario: Scenario, prep: Prepared, seed: int, n: int) -> Navigation:
    """Compile the sensors and start the filter near the truth (its initial errors drawn
    from the filter's own initial uncertainty), with logs for windows of n + 1 steps."""
    rng = streams(seed)
    sensors, env, dt = scenario.sensors, scenario.environment, scenario.dt
    law = prep.law
    dock = compile_dock(
        env.dock.model_copy(update={"position": tuple(law.dock_entry), "heading": law.dock_heading})
    )
    suite = Suite(
        imu=compile_imu(sensors.imu),
        dvl=compile_dvl(sensors.dvl),
        depth=compile_depth(sensors.depth),
        gps=compile_gps(sensors.gps),
        usbl=compile_usbl(sensors.usbl, dock),
        photodetector=compile_photodetector(sensors.photodetector),
        optics=compile_optics(env.water, env.light),
        dock=dock,
        dvl_mount=np.array(sensors.dvl.mount_position, dtype=float),
        photodetector_mount=np.array(sensors.photodetector.mount_offset, dtype=float),
        every_dvl=_every(sensors.dvl.rate, dt),
        every_depth=_every(sensors.depth.rate, dt),
        every_gps=_every(sensors.gps.rate, dt),
        every_usbl=_every(sensors.usbl.rate, dt),
        every_photodetector=_every(sensors.photodetector.rate, dt),
        every_camera=_every(sensors.camera.message_rate, dt),
    )
    settings = scenario.navigation
    origin = DEFAULT_ORIGIN
    start = prep.x0.copy()
    nav_rng = rng["navigation"]
    f = settings.filter
    start[0:3] += f.initial_position * nav_rng.standard_normal(3)
    start[3:6] += f.initial_attitude * nav_rng.standard_normal(3)
    entry = law.dock_entry.copy()
    light = np.array(light_position(dock, entry[0], entry[1], entry[2], law.dock_heading))
    modes = settings.modes
    nav = Navigator(
        filter=nav_filter(f, sensors.imu, origin),
        thresholds=(modes.usbl_distance, modes.camera_distance, modes.light_distance),
        hysteresis=modes.hysteresis,
        dock_entry=entry,
        dock_light=light,
        photodetector_sigma=settings.photodetector_noise,
        sensor_timeout=modes.sensor_timeout,
    )
    sensor_rng = rng["sensors"]
    mem = NavMemory(
        ins=ins_init_from_truth(origin, start[0:6], start[6:12]),
        bias_est=np.zeros(6),
        bias_true=imu_bias_init(suite.imu, sensor_rng),
        P=initial_covariance(f, sensors.imu),
        imu_msg=np.zeros(imu_sensor.SIZE),
        dvl_msg=np.zeros(dvl_sensor.SIZE),
        depth_msg=np.zeros(depth_sensor.SIZE),
        gps_msg=np.zeros(gps_sensor.SIZE),
        usbl_msg=np.zeros(usbl_sensor.SIZE),
        photo_msg=np.zeros(len(photo_sensor.FIELDS)),
        status=new_status(),
        events=np.zeros((MAX_EVENTS, 3)),
        work=new_nav_workspace(),
        log_dvl=_log(n, suite.every_dvl, dvl_sensor.SIZE),
        log_depth=_log(n, suite.every_depth, depth_sensor.SIZE),
        log_gps=_log(n, suite.every_gps, gps_sensor.SIZE),
        log_usbl=_log(n, suite.every_usbl, usbl_sensor.SIZE),
        log_photodetector=_log(n, suite.every_photodetector, len(photo_sensor.FIELDS)),
    )
    return Navigation(
        suite=suite,
        nav=nav,
        mem=mem,
        rng=sensor_rng,
        camera_rng=rng["camera"],
        camera=sensors.camera,
        camera_sigma=settings.camera_noise,
        camera_messages=[],
    )
