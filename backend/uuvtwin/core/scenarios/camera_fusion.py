"""The camera's 10 Hz message: the newest capture rendered from the true pose, the image
navigation run on it and its bearings fused (OpenCV: outside the compiled loop).
"""

import math
from typing import TYPE_CHECKING

import numpy as np

from uuvtwin.core.faults import S_CAMERA, camera_faults, notice, optics_faults
from uuvtwin.core.navigation.bearings import fuse_bearings
from uuvtwin.core.scenarios.navigated import S_CAMERA_SAW
from uuvtwin.core.scenarios.navigation_setup import Navigation
from uuvtwin.core.sensors import image_nav
from uuvtwin.core.sensors.camera import render
from uuvtwin.core.sensors.dock import dock_pose, light_position
from uuvtwin.core.sensors.image_nav import image_navigation
from uuvtwin.core.vehicle.dynamics import rotation

if TYPE_CHECKING:
    from uuvtwin.core.scenarios.flight import Flight


def capture_step(k: int, dt: float, capture_rate: float) -> int:
    """The step of the camera's newest capture at or before step k. The camera captures at
    its own rate (25 Hz) and a 10 Hz message carries the newest image, up to a capture period
    old; the steps nearest the capture instants stand for them."""
    captures = math.floor(k * dt * capture_rate + 1e-9)
    return min(k, round(captures / capture_rate / dt))


def camera_view(
    flight: "Flight", nav: Navigation, rng: np.random.Generator, k: int | None = None
) -> np.ndarray:
    """The camera's image at step k (default flight.k; an earlier step's pose is read from the
    trace), rendered from the true pose. A watcher's view passes its own generator, so
    watching never changes the run."""
    k = flight.k if k is None else k
    r = flight.row(k)
    x = flight.x if k == flight.k else flight.out_x[r]
    pose = dock_pose(nav.suite.dock, k * flight.dt, flight.currents[r])
    light = np.array(light_position(nav.suite.dock, *pose))
    axis = np.array([-math.cos(pose[3]), -math.sin(pose[3]), 0.0])
    C = rotation(x[3], x[4], x[5])
    mount = np.array(nav.camera.mount_offset, dtype=float)
    optics = optics_faults(flight.faults, nav.suite.optics)
    image = render(x[0:3] + C @ mount, C, light, axis, float(x[2]), nav.camera, optics, rng)
    return camera_faults(flight.faults, image)


def camera_message(flight: "Flight", nav: Navigation) -> None:
    """The 10 Hz message at step flight.k: the newest capture rendered, the image navigation
    run on it and its bearings fused (OpenCV: outside the compiled loop)."""
    nav.camera_done = flight.k
    k = capture_step(flight.k, flight.dt, nav.camera.capture_rate)
    image = camera_view(flight, nav, nav.camera_rng, k)
    msg = image_navigation(image, nav.camera, k * flight.dt)
    nav.camera_messages.append(msg)
    if nav.images is not None:
        nav.images.append((image, msg))
    nis = math.nan
    if msg[image_nav.VALID]:
        m = nav.mem
        m.status[S_CAMERA_SAW] = flight.k * flight.dt
        nis = fuse_bearings(
            nav.nav.filter,
            m.ins,
            m.bias_est,
            m.P,
            (float(msg[image_nav.BEARING_H]), float(msg[image_nav.BEARING_V])),
            nav.camera_sigma,
            np.array(nav.camera.mount_offset, dtype=float),
            nav.nav.dock_light,
            m.work,
        )
    notice(flight.faults, S_CAMERA, flight.k * flight.dt, True, nis)
