"""A researcher's own controller docking the twin's vehicle, from the published sensors only.

Plain PIDs, nothing of the twin's autopilot: line-of-sight guidance onto the dock's axis
(its surveyed pose comes in the ``linked`` message), heading and depth held by the rudder
and stern planes on the INS solution, a constant propeller. It answers every tick, so in
lockstep the run goes as fast as this loop does.

    uv run --project backend python examples/controller.py --server http://127.0.0.1:8000 --seed 3
    uv run --project backend python examples/controller.py --url ws://.../control --token T

``--binary`` speaks the twin's binary frame (``protocol/frame.md``) instead of JSON, as an
embedded computer would.
"""

import argparse
import math
import sys
from dataclasses import dataclass, field
from typing import Any

from uuvtwin.client import Controller, create_session


def wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class Pid:
    kp: float
    ki: float
    kd: float
    limit: float
    """the output's bound (and the integral's share of it)"""
    integral: float = 0.0

    def __call__(self, error: float, rate: float, dt: float) -> float:
        """The output for an error and its rate of change (measured, not differenced)."""
        if self.ki:
            bound = 0.5 * self.limit / self.ki
            self.integral = min(max(self.integral + error * dt, -bound), bound)
        out = self.kp * error + self.ki * self.integral + self.kd * rate
        return min(max(out, -self.limit), self.limit)


@dataclass
class Docking:
    """Fly onto the dock's axis line and along it into the entry."""

    entry: tuple[float, float, float]
    """m, NED"""
    axis: float
    """rad, the dock's heading: the vehicle enters moving this way"""
    fin_max: float
    n: float = 150.0
    """rad/s, the propeller (~1.5 m/s for this hull)"""
    lookahead: float = 12.0
    """m, line of sight onto the axis"""
    depth_lookahead: float = 15.0
    """m, line of sight onto the dock's depth"""
    depth_gain: float = 0.005
    """rad per m s: the trim pitch the depth error's integral asks for"""
    crab: float = 0.0
    trim: float = 0.0
    """rad, the pitch that holds the depth (the hull's buoyancy and lift)"""
    heading: Pid = field(default_factory=lambda: Pid(1.0, 0.03, 1.5, math.radians(20)))
    pitch: Pid = field(default_factory=lambda: Pid(1.0, 0.05, 1.5, math.radians(20)))

    def __post_init__(self) -> None:
        self.heading.limit = self.pitch.limit = self.fin_max

    def command(self, ins: dict[str, Any], dt: float) -> tuple[float, float, float]:
        """(n, delta_s, delta_r) for the INS solution at a tick."""
        n0, e0, d0 = self.entry
        dn, de = ins["north"] - n0, ins["east"] - e0
        ca, sa = math.cos(self.axis), math.sin(self.axis)
        cross = -sa * dn + ca * de  # m, to the right of the axis
        course_wanted = self.axis - math.atan(cross / self.lookahead)
        psi = ins["heading"]
        vn, ve = ins["vn"], ins["ve"]
        if math.hypot(vn, ve) > 0.3:
            # the current sets the vehicle off its heading: steer the course, not the nose
            crab = wrap(math.atan2(ve, vn) - psi)
            self.crab += dt / (5.0 + dt) * wrap(crab - self.crab)
            self.crab = min(max(self.crab, -0.4), 0.4)
        e_heading = wrap(psi - (course_wanted - self.crab))
        delta_r = self.heading(e_heading, ins["r"], dt)
        # JSON names the INS's depth; a binary frame carries its NED position, whose down is
        # the depth (the twin's origin is on the surface)
        e_depth = ins.get("depth", ins.get("down", d0)) - d0
        if abs(e_depth) < 3.0:  # near the depth: learn the trim
            self.trim = min(max(self.trim + self.depth_gain * e_depth * dt, -0.15), 0.15)
        pitch_wanted = math.atan2(e_depth, self.depth_lookahead) + self.trim
        pitch_wanted = min(max(pitch_wanted, -0.35), 0.35)
        delta_s = self.pitch(ins["pitch"] - pitch_wanted, ins["q"], dt)
        return self.n, delta_s, delta_r


def fly(url: str, token: str, timeout: float = 60.0, binary: bool = False) -> dict[str, Any]:
    """Answer every tick until the run ends; what the twin said last (its ``finished``)."""
    with Controller.connect(url, token, timeout, binary) as c:
        pilot: Docking | None = None
        last_t: float | None = None
        while (t := c.tick()) is not None:
            if pilot is None or last_t is None or t < last_t:  # linked, or the run restarted
                dock = c.linked["dock"]
                n, e, d = dock["position"]
                pilot = Docking((n, e, d), dock["attitude"][2], c.linked["fin_max"])
            dt = c.linked["period"] if last_t is None or t <= last_t else t - last_t
            last_t = t
            ins = c.sensors.get("ins")
            if ins is None:
                c.actuators(0.0, 0.0, 0.0)
                continue
            c.actuators(*pilot.command(ins, dt))
        return {"finished": c.finished, "errors": c.errors}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="create a lockstep docking session on this server")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--url", help="or fly this session's control channel (ws:// or tcp://)")
    parser.add_argument("--token", help="its owner token")
    parser.add_argument("--binary", action="store_true", help="binary frames instead of JSON")
    args = parser.parse_args()
    if args.server:
        base = args.server.rstrip("/")
        session, token = create_session(base, seed=args.seed, control={"source": "external"})
        url = base.replace("http", "ws", 1) + f"/api/sessions/{session}/control"
    elif args.url and args.token:
        url, token = args.url, args.token
    else:
        parser.error("give --server, or --url and --token")
    result = fly(url, token, binary=args.binary)
    print(result["finished"])
    return 0 if (result["finished"] or {}).get("outcome") == "docked" else 1


if __name__ == "__main__":
    sys.exit(main())
