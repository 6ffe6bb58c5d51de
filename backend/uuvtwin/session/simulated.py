"""The simulated source (the paper's Mode 1): the core's flight, stepped a few frames at a
time, each trace row turned into a protocol frame as it comes. The flight writes into a
window of rows that moves on every :data:`CHUNK` seconds of flight, its summary taken from
the rows as they go (:mod:`uuvtwin.core.scenarios.tally`): a run holds the same memory
whatever its duration.

Synchronous on purpose: the session runs :meth:`SimulatedSource.step` in a worker thread so
the event loop never waits for the compiled kernels or OpenCV.
"""

import math
import time
from collections.abc import Sequence
from pathlib import PurePath
from typing import Any

import cv2
import numpy as np

from uuvtwin.core.control.guidance import Path
from uuvtwin.core.environment.waves import wave_field_dict
from uuvtwin.core.faults import fault_events
from uuvtwin.core.geodesy import DEFAULT_ORIGIN, ned_to_geodetic
from uuvtwin.core.navigation.modes import FINAL, MEDIUM_LONG, MEDIUM_SHORT, NAMES
from uuvtwin.core.scenarios.mission import DOCKING
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.navigated import S_EVENTS
from uuvtwin.core.scenarios.outcome import operating_area, outside
from uuvtwin.core.scenarios.retune import change_autopilot, change_current, next_sample
from uuvtwin.core.scenarios.rows import ESTIMATE, ESTIMATE_VELOCITY, SETPOINT
from uuvtwin.core.scenarios.run import (
    CHUNK,
    Flight,
    Prepared,
    Tally,
    advance,
    camera_view,
    land,
    navigation_summary,
    prepare,
    sample_path,
    settle,
    summarise,
    take_off,
    tally_for,
)
from uuvtwin.core.sensors import depth as depth_sensor
from uuvtwin.core.sensors import dvl as dvl_sensor
from uuvtwin.core.sensors import gps as gps_sensor
from uuvtwin.core.sensors import image_nav
from uuvtwin.core.sensors import photodetector as photo_sensor
from uuvtwin.core.sensors import usbl as usbl_sensor
from uuvtwin.core.sensors.dock import dock_pose
from uuvtwin.core.sensors.image_nav import image_navigation
from uuvtwin.core.vehicle.dynamics import ACTUATORS, ETA, NU, rotation
from uuvtwin.core.vehicle.hull import hull_geometry
from uuvtwin.io.protocol import SENSORS, ExternalControl, Parameters
from uuvtwin.session.control import Pilot
from uuvtwin.session.publish import OPERATOR, Publisher, frame_readings

SEABED_NODES = 129
"""Largest seabed grid side sent to the scene (decimated): 129² nodes draw fast in WebGL."""
PATH_POINTS = 2000
JPEG_QUALITY = 80
INS_RATE = 10.0
"""Hz, how often the published INS reports (the paper's INS on UDP port 8080)."""
VALID = {
    "dvl": dvl_sensor.VALID,
    "depth": depth_sensor.VALID,
    "gps": gps_sensor.VALID,
    "usbl": usbl_sensor.VALID,
    "photodetector": photo_sensor.VALID,
}
"""Each logged sensor's validity column."""


def _pose(eta: np.ndarray) -> dict[str, Any]:
    values = eta.tolist()
    return {"position": values[0:3], "attitude": values[3:6]}


def _control(u: np.ndarray) -> dict[str, float]:
    n, delta_s, delta_r = u.tolist()
    return {"n": n, "delta_s": delta_s, "delta_r": delta_r}


def _norm(v: np.ndarray) -> float:
    # np.linalg.norm's own sum (v . v, then the square root) without its checks: the same
    # bits in a third of the time
    return math.sqrt(v.dot(v))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def in_use(mode: int) -> set[str]:
    """The sensors a navigation mode fuses (Fig. 7); on the truth (0) none."""
    if mode == 0:
        return set()
    used = {"ins", "dvl", "depth", "gps"}
    if mode >= MEDIUM_LONG:
        used.add("usbl")
    if mode >= MEDIUM_SHORT:
        used.add("camera")
    if mode >= FINAL:
        used.add("photodetector")
    return used


def camera_jpeg(image: np.ndarray, msg: np.ndarray) -> tuple[dict[str, Any], bytes]:
    """A camera image as JPEG, with the header of its binary message (protocol.CameraHeader)
    but for log_time, which the session adds."""
    ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError("OpenCV could not encode the camera image as JPEG")
    detected = bool(msg[image_nav.VALID])
    header = {
        "type": "camera",
        "t": float(msg[image_nav.T]),
        "width": int(image.shape[1]),
        "height": int(image.shape[0]),
        "detected": detected,
        "centroid": [float(msg[image_nav.U]), float(msg[image_nav.V])] if detected else None,
        "bearing": (
            [float(msg[image_nav.BEARING_H]), float(msg[image_nav.BEARING_V])] if detected else None
        ),
    }
    return header, jpeg.tobytes()


class SensorClock:
    """Validity and age of one sensor's messages as the frames walk forward in time."""

    def __init__(self) -> None:
        self.valid = False
        self.last_valid: float | None = None

    def seen(self, t: float, valid: bool) -> None:
        self.valid = valid
        if valid:
            self.last_valid = t

    def status(self, t: float, used: bool) -> dict[str, Any]:
        age = None if self.last_valid is None else max(0.0, t - self.last_valid)
        return {"valid": self.valid, "age": age, "in_use": used}


class SimulatedSource:
    kind = "simulated"
    seekable = False
    tunable = True
    recording = None
    start_ns = None
    """log_time of t = 0 is when the run starts (the session's clock)."""

    def __init__(
        self,
        scenario: Scenario,
        seed: int,
        publish: Sequence[str] = (),
        control: ExternalControl | None = None,
    ) -> None:
        self.scenario = scenario
        self.seed = seed
        self.dt = scenario.dt
        self.duration: float | None = scenario.duration
        self._view_rng = np.random.default_rng([seed, 0x5EE])
        self.pilot: Pilot | None = None
        """An external controller's channel (control.source = external); None: the autopilot."""
        if control is not None and "external" in (control.source, control.navigation):
            if control.navigation == "external" and not scenario.navigation.enabled:
                raise ValueError(
                    "control.navigation external: the scenario flies on the truth "
                    "(navigation.enabled false), there is no estimate to replace"
                )
            self.pilot = Pilot(control, self.dt, scenario.vehicle, None)
        sinks = [self.pilot] if self.pilot is not None else []
        self.publisher = (
            Publisher(publish, OPERATOR, sinks) if publish or OPERATOR or sinks else None
        )
        """Where the sensors go as they are measured (session.publish); None: nowhere."""
        self._ins_every = max(1, round(1.0 / (INS_RATE * self.dt)))
        self.begin()

    # --- the run -----------------------------------------------------------------------

    def begin(self) -> None:
        """(Re)start at t = 0 with the scenario's own settings."""
        self.prep: Prepared = prepare(self.scenario, self.seed)
        self._area_every = max(1, round(CHUNK / self.scenario.dt))
        """Steps between looks at the operating area: simulate's, so a run ends where its does;
        and the most flown at once, the window's reach."""
        self.flight: Flight = take_off(self.scenario, self.prep, self.seed, self._area_every)
        self._tally: Tally = tally_for(self.scenario, self.flight)
        self.n_steps = self.flight.n
        self._area = operating_area(self.scenario)
        self.finished = False
        self.outcome: str | None = None
        self.summary: dict[str, Any] | None = None
        self.parameters = Parameters(
            current=self.scenario.environment.current, autopilot=self.scenario.autopilot
        )
        self._current_changes: list[tuple[int, Any]] = []
        self._row = 0
        self._events_seen = 0
        self._faults_seen = 0
        self._camera_seen = 0
        self._clocks = {name: SensorClock() for name in SENSORS}
        nav = self.flight.navigation
        self._logs = [
            (name, log, every, VALID[name]) for name, (log, every) in self.flight.logs().items()
        ]
        """Each logged sensor's window of messages, steps between them and validity column."""
        self._log_rows = {name: 0 for name, *_ in self._logs}
        """The next sample of each to publish."""
        self._altitude: float | None = None
        if nav is not None:
            nav.images = []
        if self.publisher is not None:
            self.publisher.epoch = time.time()
        if self.pilot is not None:
            law = self.prep.law
            e = law.dock_entry
            docking = law.kind == DOCKING
            pose = (float(e[0]), float(e[1]), float(e[2]), float(law.dock_heading))
            self.pilot.dock = pose if docking else None
            self.pilot.reset()
            self._tick()

    @property
    def t(self) -> float:
        return self._row * self.dt

    def step(self, n: int) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        """Fly n more steps; the frames (one per step) and the events they brought."""
        if self.finished or n <= 0:
            return [], []
        f, pilot = self.flight, self.pilot
        end = min(self.n_steps, f.k + n)
        frames: list[dict[str, Any]] = []
        ended = False
        while not ended and f.k < end:
            stop = min(end, f.k + self._area_every)
            if pilot is not None:
                # an external controller's command acts from a tick to the next
                if f.k % pilot.every == 0:
                    pilot.steer(f.g, f.k)
                stop = min(stop, (f.k // pilot.every + 1) * pilot.every)
            if self._area is not None:
                stop = min(stop, (f.k // self._area_every + 1) * self._area_every)
            going = advance(f, stop)
            left = (
                self._area is not None
                and f.k % self._area_every == 0
                and outside(self._area, float(f.x[0]), float(f.x[1]))
            )
            ended = not going or left or f.k >= self.n_steps
            if ended:
                land(f)
                self.summary = summarise(self.scenario, self.seed, self._tally, f.g, 0.0)
                self.summary.update(navigation_summary(f, self._tally))
                self.summary.pop("wall_time_s", None)
                self.summary.pop("real_time_factor", None)
            frames += [self._frame(k) for k in range(self._row, f.k + (1 if ended else 0))]
            self._row = f.k + (1 if ended else 0)
            if pilot is not None and not ended and f.k % pilot.every == 0:
                self._tick()
        events = self._mode_events() + self._fault_events()
        if ended:
            self.finished = True
            self._let_go()
            events.append(self._end_event())
            if pilot is not None:
                pilot.finish(self.t, self.outcome, events[-1]["data"])
        return frames, events

    def _let_go(self) -> None:
        """A finished run keeps its window's last row only: the window was for its frames and
        its summary, both made now; a finished session waiting to be watched or deleted holds
        the rest."""
        f = self.flight
        r = f.row(f.k)
        f.out_x, f.out_u, f.out_ref, f.out_est, f.out_mode, f.currents = (
            a[r : r + 1].copy()
            for a in (f.out_x, f.out_u, f.out_ref, f.out_est, f.out_mode, f.currents)
        )
        f.k0 = f.k
        f.calls.clear()  # the pinned kernels hold their last arguments: the window's arrays

    def _mode_events(self) -> list[dict[str, Any]]:
        nav = self.flight.navigation
        if nav is None:
            return []
        count = int(nav.mem.status[S_EVENTS])
        out = []
        for t, mode, distance in nav.mem.events[self._events_seen : count]:
            name = NAMES[int(mode)]
            out.append(
                {
                    "t": float(t),
                    "kind": "mode",
                    "message": f"navigation mode {name} at {distance:.1f} m from the dock",
                    "data": {"mode": int(mode), "name": name, "distance": float(distance)},
                }
            )
        self._events_seen = count
        return out

    def _fault_events(self) -> list[dict[str, Any]]:
        """A fault's onset or end, or an aiding sensor the navigation lost or got back."""
        if int(self.flight.faults.counters[0]) == self._faults_seen:
            return []  # none since the last call (the common case: not worth listing them all)
        new = fault_events(self.flight.faults)[self._faults_seen :]
        self._faults_seen += len(new)
        out = []
        for e in new:
            where = "" if e["distance_m"] is None else f", {e['distance_m']:.1f} m from the dock"
            if "kind" in e:
                what = f"fault {e['kind']} {e['event']}"
            else:
                what = f"navigation: {e['sensor']} {e['event']}"
            out.append({"t": e["t_s"], "kind": "fault", "message": what + where, "data": e})
        return out

    def _end_event(self) -> dict[str, Any]:
        s = self.summary or {}
        docked = s.get("docked")
        if docked is None:
            self.outcome = None
            message = f"run ended at {s.get('sim_time_s', self.t):.1f} s"
            kind = "finished"
        elif docked:
            self.outcome = "docked"
            kind = "docked"
            message = (
                f"docked at {s['time_to_dock_s']:.1f} s, radial error "
                f"{s['terminal_radial_error_m']:.3f} m"
            )
        else:
            self.outcome = "missed"
            kind = "missed"
            radial = s.get("terminal_radial_error_m")
            message = "missed the dock" + (f" by {radial:.3f} m" if radial is not None else "")
        return {"t": self.t, "kind": kind, "message": message, "data": s}

    # --- frames ------------------------------------------------------------------------

    def _sensor_rows(self, k: int) -> None:
        """Bring each sensor's clock up to step k from its message log."""
        nav = self.flight.navigation
        if nav is None:
            return
        t = k * self.dt
        for name, log, every, valid in self._logs:
            base = self.flight.k0 // every  # the window's first sample
            last = min(k // every, base + log.shape[0] - 1)
            row = self._log_rows[name]
            while row <= last:
                msg = log[row - base]
                if math.isfinite(msg[0]) and msg[0] <= t:
                    self._clocks[name].seen(float(msg[0]), bool(msg[valid]))
                    if self.publisher is not None:
                        self.publisher.sensor(name, msg)
                    if name == "dvl":
                        self._altitude = (
                            float(msg[dvl_sensor.ALTITUDE])
                            if msg[valid] and math.isfinite(msg[dvl_sensor.ALTITUDE])
                            else None
                        )
                row += 1
            self._log_rows[name] = row
        messages, first = nav.camera_messages, nav.camera_first
        while (
            self._camera_seen < first + len(messages)
            and messages[self._camera_seen - first][0] <= t
        ):
            msg = messages[self._camera_seen - first]
            self._clocks["camera"].seen(float(msg[0]), bool(msg[image_nav.VALID]))
            if self.publisher is not None:
                self.publisher.sensor("camera", msg)
            self._camera_seen += 1
        self._clocks["ins"].seen(t, True)

    def _tick(self) -> None:
        """The run stands at a tick of its external controller: the INS there, then the
        tick (the other sensors went out as they were measured)."""
        assert self.pilot is not None and self.publisher is not None
        f = self.flight
        settle(f)  # row k as it stands; the step from k writes it again
        frame = self._make_frame(f.k)
        self.publisher.ins(frame["t"], frame_readings(frame, self.publisher.epoch + frame["t"])[0])
        self.pilot.tick(f.k)

    def _frame(self, k: int) -> dict[str, Any]:
        frame = self._make_frame(k)
        ticks = self.pilot is not None  # the INS goes out at each tick instead
        if self.publisher is not None and not ticks and k % self._ins_every == 0:
            ins = frame_readings(frame, self.publisher.epoch + frame["t"])[0]
            self.publisher.ins(frame["t"], ins)
        return frame

    def _make_frame(self, k: int) -> dict[str, Any]:
        f, p = self.flight, self.prep
        t = k * self.dt
        r = f.row(k)
        x = f.out_x[r]
        est = f.out_est[r]
        navigated = f.navigation is not None
        # the filter picks its first mode in the first step; until then it is in mode I
        mode = max(1, int(f.out_mode[r])) if navigated else 0
        self._sensor_rows(k)
        if navigated:
            shown, v_ned = est[ESTIMATE], est[ESTIMATE_VELOCITY]
            body = rotation(est[3], est[4], est[5]).T @ v_ned
            velocity = body.tolist() + x[9:12].tolist()
        else:
            shown, v_ned = x[ETA], rotation(x[3], x[4], x[5]) @ x[6:9]
            velocity = x[NU].tolist()
        lat, lon, _ = ned_to_geodetic(DEFAULT_ORIGIN, shown[0], shown[1], shown[2])
        law = p.law
        if law.kind == DOCKING:
            if navigated:
                assert f.navigation is not None
                pose = dock_pose(f.navigation.suite.dock, t, f.currents[r])
            else:
                e = law.dock_entry
                # plain floats: orjson writes no numpy scalars
                pose = (float(e[0]), float(e[1]), float(e[2]), float(law.dock_heading))
            dock = {"position": [pose[0], pose[1], pose[2]], "attitude": [0.0, 0.0, pose[3]]}
            distance = _norm(shown[0:3] - law.dock_entry)
        else:
            dock, distance = None, None
        used = in_use(mode)
        heading, pitch, speed = f.out_ref[r, SETPOINT].tolist()
        return {
            "type": "frame",
            "t": t,
            "truth": _pose(x[ETA]),
            "estimate": _pose(est[ESTIMATE]) if navigated else None,
            "attitude": None,  # live frames' own: here truth and estimate carry it
            "velocity": velocity,
            "velocity_ned": v_ned.tolist(),
            "speed": _norm(v_ned),
            "latitude": lat,
            "longitude": lon,
            "depth": float(shown[2]),
            "altitude": self._altitude if navigated else None,
            "mode": mode,
            "distance_to_dock": distance,
            "sensors": {name: self._clocks[name].status(t, name in used) for name in SENSORS},
            "control": _control(f.out_u[r]),
            "actuators": _control(x[ACTUATORS]),
            "setpoint": {
                "heading": _finite(heading),
                "pitch": _finite(pitch),
                "speed": _finite(speed),
            },
            "current": f.currents[r].tolist(),
            "dock": dock,
            "position_error": _norm(est[0:3] - x[0:3]) if navigated else None,
            "fields": None,
        }

    # --- changes while running ---------------------------------------------------------

    def apply(self, parameters: Parameters) -> float:
        """Apply new current bounds and/or autopilot settings from the next step; returns
        the time they act from."""
        k = next_sample(self.flight)
        if parameters.current is not None:
            self._current_changes.append((k, parameters.current))
            change_current(self.flight, self._current_changes)
            self.parameters = self.parameters.model_copy(update={"current": parameters.current})
        if parameters.autopilot is not None:
            change_autopilot(self.flight, self.scenario, parameters.autopilot)
            self.parameters = self.parameters.model_copy(update={"autopilot": parameters.autopilot})
        return k * self.dt

    def seek(self, t: float) -> dict[str, Any] | None:
        raise ValueError("a simulation runs forward only: restart it to go back")

    def raw_messages(self) -> list[tuple[int, bytes]]:
        return []

    def link(self) -> None:
        return None

    def recorded_events(self) -> None:
        """None: the session records the run as it flies."""
        return None

    # --- the camera for watchers ------------------------------------------------------

    def camera(self) -> tuple[dict[str, Any], bytes] | None:
        """The camera's view now, as JPEG, with what image navigation finds in it; None when
        the vehicle has no camera (flights on the truth)."""
        nav = self.flight.navigation
        if nav is None:
            return None
        image = camera_view(self.flight, nav, self._view_rng)
        return camera_jpeg(image, image_navigation(image, nav.camera, self.flight.k * self.dt))

    def camera_messages(self) -> list[tuple[dict[str, Any], bytes]]:
        """The images the navigation used since the last call (10 Hz in modes III and IV)."""
        nav = self.flight.navigation
        if nav is None or not nav.images:
            return []
        out = [camera_jpeg(image, msg) for image, msg in nav.images]
        nav.images.clear()
        return out

    # --- what the scene needs ---------------------------------------------------------

    def scene(self) -> dict[str, Any]:
        sc, p = self.scenario, self.prep
        bed = p.seabed
        step = max(1, math.ceil(max(bed.depth.shape) / SEABED_NODES))
        waves = p.ocean.waves
        dock = None
        if p.law.kind == DOCKING:
            e = p.law.dock_entry
            dock = {
                "pose": {
                    "position": [float(e[0]), float(e[1]), float(e[2])],
                    "attitude": [0.0, 0.0, float(p.law.dock_heading)],
                },
                "funnel_radius": sc.environment.dock.funnel_radius,
                "light_offset": sc.environment.dock.light_offset,
            }
        modes = sc.navigation.modes
        scenario = sc.model_dump(mode="json")
        seabed = scenario["environment"]["seabed"]
        if seabed["path"]:
            # the operator's seabeds folder stays on the server: callers know a seabed by name
            seabed["path"] = PurePath(seabed["path"]).name
        return {
            "scenario": scenario,
            "origin": {
                "latitude": DEFAULT_ORIGIN.lat,
                "longitude": DEFAULT_ORIGIN.lon,
                "height": DEFAULT_ORIGIN.h,
            },
            "seabed": {
                "north0": float(bed.north0),
                "east0": float(bed.east0),
                "cell_size": float(bed.cell_size * step),
                "depth": np.round(bed.depth[::step, ::step], 2).tolist(),
            },
            "dock": dock,
            "vehicle": hull_geometry(sc.vehicle),
            "waves": wave_field_dict(waves) if waves.amplitude.size else None,
            "path": self._path_points(p.path),
            "mode_distances": [modes.usbl_distance, modes.camera_distance, modes.light_distance],
        }

    def _path_points(self, path: Path) -> list[list[float]]:
        length = float(path.s_points[-1])
        if path.helix:
            length += self.prep.law.speed * self.scenario.duration
        step = max(1.0, length / PATH_POINTS)
        return np.round(sample_path(path, length, step), 3).tolist()
