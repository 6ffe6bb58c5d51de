"""Docking on what the vehicle can measure: truth -> sensors -> navigation -> control.

The truth moves as in :mod:`loop`; the sensors sample it at their rates; the filter
(:mod:`uuvtwin.core.navigation.eskf`) integrates the IMU and fuses the aiding sensors that
the current mode allows (Fig. 7: I INS + DVL + depth, II + USBL, III + camera, IV +
photodetector); guidance and the autopilot see only the estimate. The camera's image
navigation is OpenCV, outside numba: in modes III and IV the kernel returns at each camera
message and the caller renders, measures and fuses before going on.
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.borrowed import borrowed
from uuvtwin.core.faults import (
    S_DEPTH,
    S_DVL,
    S_PHOTODETECTOR,
    S_USBL,
    dvl_faults,
    gps_faults,
    imu_faults,
    notice,
    optics_faults,
    photodetector_faults,
    usbl_faults,
)
from uuvtwin.core.geodesy import geodetic_to_ned, ned_to_geodetic
from uuvtwin.core.navigation.bearings import fuse_bearings
from uuvtwin.core.navigation.eskf import (
    NavFilter,
    Workspace,
    fuse_body_velocity,
    fuse_depth,
    fuse_position,
    predict,
)
from uuvtwin.core.navigation.modes import FINAL, MEDIUM_LONG, MEDIUM_SHORT, gated_mode, mode_for
from uuvtwin.core.scenarios.loop import Carried, Rows, World, move, record, steer
from uuvtwin.core.scenarios.mission import (
    external_pose,
    place_dock,
)
from uuvtwin.core.scenarios.rows import EST_SIGMA, EST_VELOCITY
from uuvtwin.core.sensors import depth as depth_sensor
from uuvtwin.core.sensors import dvl as dvl_sensor
from uuvtwin.core.sensors import gps as gps_sensor
from uuvtwin.core.sensors import imu as imu_sensor
from uuvtwin.core.sensors import photodetector as photo_sensor
from uuvtwin.core.sensors import usbl as usbl_sensor
from uuvtwin.core.sensors.dock import DockParams, dock_pose, light_position
from uuvtwin.core.sensors.ins import ins_attitude_velocity_tangent, ins_ned, ins_velocity_tangent
from uuvtwin.core.sensors.optics import OpticsParams
from uuvtwin.core.vehicle.dynamics import (
    STATE_SIZE,
    rotation,
    state_derivative,
)

# status array of the navigated loop: the mode, the events logged, a USBL fix in flight, the
# candidate mode by distance alone, when the camera and the photodetector last saw the light
S_MODE, S_EVENTS, S_USBL_PENDING, S_BY_DISTANCE, S_CAMERA_SAW, S_LIGHT_SAW = range(6)
STATUS_SIZE = 6
MAX_EVENTS = 32
CAMERA_DUE = -1


class Suite(NamedTuple):
    """The sensors' kernel inputs and how many steps lie between their samples."""

    imu: imu_sensor.ImuParams
    dvl: dvl_sensor.DvlParams
    depth: depth_sensor.DepthParams
    gps: gps_sensor.GpsParams
    usbl: usbl_sensor.UsblParams
    photodetector: photo_sensor.PhotodetectorParams
    optics: OpticsParams
    dock: DockParams
    dvl_mount: np.ndarray
    photodetector_mount: np.ndarray
    every_dvl: int
    every_depth: int
    every_gps: int
    every_usbl: int
    every_photodetector: int
    every_camera: int


class Navigator(NamedTuple):
    filter: NavFilter
    thresholds: tuple[float, float, float]
    hysteresis: float
    dock_entry: np.ndarray
    """Where the vehicle believes the dock's entry is (its surveyed position)."""
    dock_light: np.ndarray
    """Where it believes the light is."""
    photodetector_sigma: float
    sensor_timeout: float
    """s, a mode's sensor that has not seen the light this long is lost."""


def new_status() -> np.ndarray:
    """The navigated loop's status before the first step: no mode yet, nothing seen."""
    status = np.zeros(STATUS_SIZE)
    status[S_CAMERA_SAW] = status[S_LIGHT_SAW] = -math.inf
    return status


class NavMemory(NamedTuple):
    """The navigation's state and the sensors' scratch, kept between chunks."""

    ins: np.ndarray
    bias_est: np.ndarray
    bias_true: np.ndarray
    P: np.ndarray
    imu_msg: np.ndarray
    dvl_msg: np.ndarray
    depth_msg: np.ndarray
    gps_msg: np.ndarray
    usbl_msg: np.ndarray
    photo_msg: np.ndarray
    status: np.ndarray
    events: np.ndarray
    """(MAX_EVENTS, 3): t (s), mode, estimated distance to the dock (m)."""
    work: Workspace
    log_dvl: np.ndarray
    """Every message as it came, one row per sample of the flight's window: the sample at
    step k in row k // every - k0 // every (NaN where none was taken)."""
    log_depth: np.ndarray
    log_gps: np.ndarray
    log_usbl: np.ndarray
    log_photodetector: np.ndarray


@jit_inline
def estimate(nav: Navigator, mem: NavMemory, out: np.ndarray) -> tuple[float, float, float]:
    """out = estimated eta (6,) in the origin's NED frame; returns the velocity over ground.
    (Inlined: a call would move the reference counts of every array in nav and mem.)"""
    n, e, d = ins_ned(mem.ins, nav.filter.origin)
    (phi, theta, psi), v = ins_attitude_velocity_tangent(mem.ins, nav.filter.origin)
    out[0], out[1], out[2], out[3], out[4], out[5] = n, e, d, phi, theta, psi
    return v


@jit
def fly_navigated(
    world: World,
    suite: Suite,
    nav: Navigator,
    mem: NavMemory,
    rng: np.random.Generator,
    carried: Carried,
    rows: Rows,
    k_begin: int,
    k_end: int,
    camera_done: int,
) -> int:
    """Steps k_begin..k_end-1 like :func:`loop.fly`, on the estimate. Returns the next k;
    less than k_end when the vehicle crossed the entry plane, and -(k + 1) when a camera
    message is due at step k (the caller fuses it and calls again from k, with
    ``camera_done`` = k: the step whose message is fused, which a call that merely starts
    at a message's step has not)."""
    # the caller holds them through the call: the loop moves no reference counts
    world, suite, nav, mem = borrowed(world), borrowed(suite), borrowed(nav), borrowed(mem)
    carried, rows = borrowed(carried), borrowed(rows)
    m, ocean, seabed, path, ap = world.model, world.ocean, world.seabed, world.path, world.autopilot
    law, currents, dt, wave_steps = world.law, world.currents, world.dt, world.wave_steps
    x, pid, g, faults = carried.x, carried.pid, carried.g, carried.faults
    out_x, out_u, out_ref, out_est, out_mode = rows.x, rows.u, rows.ref, rows.est, rows.mode
    k0 = rows.k0
    u_cmd = np.zeros(3)
    work = np.zeros((5, STATE_SIZE))
    x0 = np.empty(STATE_SIZE)
    end = np.empty(STATE_SIZE)
    eta_est = np.zeros(6)
    origin = nav.filter.origin
    for k in range(k_begin, k_end):
        t = k * dt
        row = k - k0  # the step's row in the window
        mode = int(mem.status[S_MODE])
        looking = int(mem.status[S_BY_DISTANCE])  # the sensors switched on by distance
        if looking >= MEDIUM_SHORT and k % suite.every_camera == 0 and k != camera_done:
            return -(k + 1)
        v_est = external_pose(g, t, eta_est, estimate(nav, mem, eta_est))
        s_target = steer(ap, path, law, g, pid, k, dt, eta_est, v_est, u_cmd)
        record(path, row, x, u_cmd, s_target, g, out_x, out_u, out_ref)
        x0[:] = x
        for i in range(6):
            out_est[row, i] = eta_est[i]
        for i in range(3):
            out_est[row, EST_VELOCITY + i] = v_est[i]
        for i in range(mem.P.shape[0]):
            out_est[row, EST_SIGMA + i] = math.sqrt(mem.P[i, i])
        out_mode[row] = mode

        # the truth: the dock sways, the vehicle moves
        pose = dock_pose(suite.dock, t, currents[row])
        place_dock(g, pose[0], pose[1], pose[2], pose[3])
        crossed, water1, rate, vehicle = move(
            m, ocean, law, g, currents, x, u_cmd, k, row, dt, wave_steps, work, faults
        )
        state_derivative(vehicle, ocean, t + dt, x, u_cmd, water1, rate, end)

        # the IMU over the step, then the aiding sensors due at its end
        ideal = imu_sensor.imu_interval_truth(
            origin,
            x0[0:6],
            x0[6:12],
            work[0, 6:12].copy(),
            x[0:6],
            x[6:12],
            end[6:12].copy(),
            dt,
        )
        imu_sensor.imu_measure(t + dt, ideal, suite.imu, mem.bias_true, rng, mem.imu_msg)
        imu_faults(faults, mem.imu_msg)
        omega = mem.imu_msg[imu_sensor.OMEGA].copy()
        predict(
            nav.filter,
            mem.ins,
            mem.bias_est,
            mem.P,
            omega,
            mem.imu_msg[imu_sensor.SPECIFIC_FORCE].copy(),
            dt,
            mem.work,
        )
        k1 = k + 1
        t1 = k1 * dt
        if k1 % suite.every_depth == 0:
            depth_sensor.depth_measure(t1, x[2], suite.depth, rng, mem.depth_msg)
            mem.log_depth[k1 // suite.every_depth - k0 // suite.every_depth] = mem.depth_msg
            nis = math.nan
            if mem.depth_msg[depth_sensor.VALID]:
                nis = fuse_depth(
                    nav.filter,
                    mem.ins,
                    mem.bias_est,
                    mem.P,
                    mem.depth_msg[depth_sensor.DEPTH],
                    mem.work,
                )
            notice(faults, S_DEPTH, t1, True, nis)
        if k1 % suite.every_dvl == 0:
            dvl_sensor.dvl_measure(t1, x[0:6], x[6:12], seabed, suite.dvl, rng, mem.dvl_msg)
            dvl_faults(faults, mem.dvl_msg, suite.dvl)
            mem.log_dvl[k1 // suite.every_dvl - k0 // suite.every_dvl] = mem.dvl_msg
            nis = math.nan
            if mem.dvl_msg[dvl_sensor.VALID]:
                # the velocity of the body's origin: take out the lever arm omega x r
                w_b = omega - mem.bias_est[0:3]
                r = suite.dvl_mount
                v_b = mem.dvl_msg[dvl_sensor.VELOCITY].copy()
                v_b[0] -= w_b[1] * r[2] - w_b[2] * r[1]
                v_b[1] -= w_b[2] * r[0] - w_b[0] * r[2]
                v_b[2] -= w_b[0] * r[1] - w_b[1] * r[0]
                nis = fuse_body_velocity(nav.filter, mem.ins, mem.bias_est, mem.P, v_b, mem.work)
            notice(faults, S_DVL, t1, True, nis)
        if k1 % suite.every_gps == 0:
            lat, lon, h = ned_to_geodetic(origin, x[0], x[1], x[2])
            gps_sensor.gps_measure(t1, lat, lon, h, x[2], suite.gps, rng, mem.gps_msg)
            gps_faults(faults, mem.gps_msg)
            mem.log_gps[k1 // suite.every_gps - k0 // suite.every_gps] = mem.gps_msg
            if mem.gps_msg[gps_sensor.VALID]:
                n, e, d = geodetic_to_ned(
                    origin,
                    mem.gps_msg[gps_sensor.LAT],
                    mem.gps_msg[gps_sensor.LON],
                    mem.gps_msg[gps_sensor.H],
                )
                sigma = mem.gps_msg[gps_sensor.SIGMA_H]
                fuse_position(
                    nav.filter,
                    mem.ins,
                    mem.bias_est,
                    mem.P,
                    np.array([n, e, d]),
                    sigma,
                    2.0 * sigma,
                    mem.work,
                )
        if mode >= MEDIUM_LONG and k1 % suite.every_usbl == 0 and mem.status[S_USBL_PENDING] == 0:
            pose1 = dock_pose(suite.dock, t1, currents[row + 1])
            usbl_sensor.usbl_measure(t1, x[0:3].copy(), pose1, suite.usbl, rng, mem.usbl_msg)
            usbl_faults(faults, mem.usbl_msg)
            notice(faults, S_USBL, t1, True, math.nan)
            mem.status[S_USBL_PENDING] = mem.usbl_msg[usbl_sensor.VALID]
            mem.log_usbl[k1 // suite.every_usbl - k0 // suite.every_usbl] = mem.usbl_msg
        if mem.status[S_USBL_PENDING] and t1 >= mem.usbl_msg[usbl_sensor.T_DELIVERED]:
            # the fix is where the vehicle was when it replied: carry it to now
            v = ins_velocity_tangent(mem.ins, origin)
            late = t1 - mem.usbl_msg[usbl_sensor.T]
            fix = np.array(
                [
                    mem.usbl_msg[usbl_sensor.N] + v[0] * late,
                    mem.usbl_msg[usbl_sensor.E] + v[1] * late,
                    mem.usbl_msg[usbl_sensor.D] + v[2] * late,
                ]
            )
            sigma = nav.filter.usbl_floor + nav.filter.usbl_share * mem.usbl_msg[usbl_sensor.RANGE]
            nis = fuse_position(
                nav.filter, mem.ins, mem.bias_est, mem.P, fix, sigma, sigma, mem.work
            )
            notice(faults, S_USBL, t1, mode >= MEDIUM_LONG, nis)
            mem.status[S_USBL_PENDING] = 0.0
        if looking >= FINAL and k1 % suite.every_photodetector == 0:
            C = rotation(x[3], x[4], x[5])
            sensor = x[0:3] + C @ suite.photodetector_mount
            light = np.array(light_position(suite.dock, pose[0], pose[1], pose[2], pose[3]))
            axis = np.array([-math.cos(pose[3]), -math.sin(pose[3]), 0.0])
            optics = optics_faults(faults, suite.optics)
            photo_sensor.photodetector_measure(
                t1, sensor, C, light, axis, optics, suite.photodetector, rng, mem.photo_msg
            )
            photodetector_faults(faults, mem.photo_msg)
            mem.log_photodetector[
                k1 // suite.every_photodetector - k0 // suite.every_photodetector
            ] = mem.photo_msg
            nis = math.nan
            if mem.photo_msg[photo_sensor.VALID]:
                mem.status[S_LIGHT_SAW] = t1
                nis = fuse_bearings(
                    nav.filter,
                    mem.ins,
                    mem.bias_est,
                    mem.P,
                    (mem.photo_msg[photo_sensor.BEARING_H], mem.photo_msg[photo_sensor.BEARING_V]),
                    nav.photodetector_sigma,
                    suite.photodetector_mount,
                    nav.dock_light,
                    mem.work,
                )
            notice(faults, S_PHOTODETECTOR, t1, True, nis)

        # hand over by the estimated distance to the dock
        n, e, d = ins_ned(mem.ins, origin)
        distance = math.sqrt(
            (n - nav.dock_entry[0]) ** 2
            + (e - nav.dock_entry[1]) ** 2
            + (d - nav.dock_entry[2]) ** 2
        )
        looking = mode_for(distance, looking, nav.thresholds, nav.hysteresis)
        mem.status[S_BY_DISTANCE] = looking
        new = gated_mode(
            looking,
            t1 - mem.status[S_CAMERA_SAW] <= nav.sensor_timeout,
            t1 - mem.status[S_LIGHT_SAW] <= nav.sensor_timeout,
        )
        if new != mode:
            i = int(mem.status[S_EVENTS])
            if i < MAX_EVENTS:
                mem.events[i, 0], mem.events[i, 1], mem.events[i, 2] = t1, new, distance
                mem.status[S_EVENTS] = i + 1
            mem.status[S_MODE] = new
        if crossed:
            return k1
    return k_end
