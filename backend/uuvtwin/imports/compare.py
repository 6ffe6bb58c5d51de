"""Two recordings of one docking side by side (``uuvtwin compare A B``): B's position, depth
and heading minus A's over A's course, matched by time since start or by distance to the
dock. The paper's Mode 2: where a field run leaves the model before the next test.

Each recording's pose is its truth where it has one (a simulation), else its estimate (a
log has none): a simulation is compared where the vehicle was, not where its navigation
thought it was, which is what its dials show. Positions are compared on the earth: B's
latitude/longitude are put in A's local NED frame, so two recordings with different
origins still compare; where a frame has no latitude/longitude its own NED position is
taken (the frames are then assumed to share an origin, and the summary says so).

By distance, each recording is reduced to its approach (the frames where its distance to
the dock is lower than ever before) and B's values are interpolated at A's distances: two
runs at different speeds, or started at different times, are compared where they were.
"""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from uuvtwin.core.geodesy import Origin, geodetic_to_ned_many
from uuvtwin.io.recording import Recording

Match = Literal["time", "distance"]
QUANTITIES = ("horizontal", "north", "east", "depth", "heading")
"""what the summary has: m, m, m, m, degrees (B - A; horizontal is the distance apart)"""


@dataclass
class Track:
    name: str
    t: np.ndarray
    """s since the recording's start"""
    ned: np.ndarray
    """(n, 3) m, in the NED frame of the first recording compared"""
    depth: np.ndarray
    heading: np.ndarray
    """rad"""
    distance: np.ndarray
    """m to the dock, NaN where unknown"""
    origin: Origin
    local: bool
    """some positions are the frame's own NED (no latitude/longitude)"""


def track(path: Path, origin: Origin | None = None) -> Track:
    """The recording's pose over time; positions in ``origin``'s NED (default: its own)."""
    rows: list[tuple[float, ...]] = []
    with Recording(path) as rec:
        o = rec.hello.origin
        own = Origin(o.latitude, o.longitude, o.height)
        for f in rec.frames():
            pose = f.truth or f.estimate
            if pose is not None:
                position, heading = pose.position, pose.attitude[2]
            elif f.attitude is not None or f.depth is not None:
                # a vehicle that knows its attitude and depth but not where it is (a ROV
                # with a compass and a pressure sensor): its depth and heading still compare
                position = (math.nan, math.nan, math.nan)
                known = f.attitude[2] if f.attitude is not None else None
                heading = math.nan if known is None else known
            else:
                continue
            lat = math.nan if f.latitude is None else f.latitude
            lon = math.nan if f.longitude is None else f.longitude
            depth = position[2] if f.depth is None else f.depth
            dist = math.nan if f.distance_to_dock is None else f.distance_to_dock
            rows.append((f.t, lat, lon, *position, depth, heading, dist))
    if len(rows) < 2:
        raise ValueError(f"{path.name}: fewer than two frames with a pose, a depth or a heading")
    a = np.array(rows)
    target = origin or own
    ned = a[:, 3:6].copy()
    geo = np.isfinite(a[:, 1]) & np.isfinite(a[:, 2])
    positioned = geo | np.isfinite(ned[:, 0])
    if geo.any():
        llh = np.column_stack([a[geo, 1], a[geo, 2], np.zeros(int(geo.sum()))])
        ned[geo, :2] = geodetic_to_ned_many(target, llh)[:, :2]
    return Track(
        name=path.name,
        t=a[:, 0],
        ned=ned,
        depth=a[:, 6],
        heading=a[:, 7],
        distance=a[:, 8],
        origin=target,
        local=not bool(geo[positioned].all()),
    )


def _approach(tr: Track) -> np.ndarray:
    """Indices of the frames where the distance to the dock is lower than ever before."""
    d = tr.distance
    keep = []
    best = math.inf
    for i, x in enumerate(d):
        if math.isfinite(x) and x < best:
            keep.append(i)
            best = x
    return np.array(keep, dtype=int)


def _at(tr: Track, idx: np.ndarray, x: np.ndarray, xp: np.ndarray) -> dict[str, np.ndarray]:
    """The track's frames ``idx`` at ``x``, interpolated linearly over ``xp`` (increasing,
    one a frame of ``idx``); NaN outside ``xp``."""

    def interp(values: np.ndarray) -> np.ndarray:
        out = np.interp(x, xp, values)
        out[(x < xp[0]) | (x > xp[-1])] = math.nan
        return out

    return {
        "north": interp(tr.ned[idx, 0]),
        "east": interp(tr.ned[idx, 1]),
        "depth": interp(tr.depth[idx]),
        # unwrapped: between 359° and 1° lies 0°, not 180°
        "heading": interp(_unwrap(tr.heading[idx])),
    }


def _unwrap(heading: np.ndarray) -> np.ndarray:
    """np.unwrap over the known headings (one NaN would make every later one NaN)."""
    out = heading.copy()
    known = np.isfinite(out)
    out[known] = np.unwrap(out[known])
    return out


def compare(a_path: Path, b_path: Path, by: Match = "time", offset: float = 0.0) -> dict[str, Any]:
    """B minus A over A's frames: the series and their summary. ``offset`` (s) is added to
    A's times before B is looked up (by time only)."""
    a = track(a_path)
    b = track(b_path, a.origin)
    if by == "time":
        ia = np.arange(len(a.t))
        ib = np.arange(len(b.t))
        x = a.t
        at = _at(b, ib, a.t + offset, b.t)
    else:
        ia, ib = _approach(a), _approach(b)
        if len(ia) < 2 or len(ib) < 2:
            missing = a.name if len(ia) < 2 else b.name
            raise ValueError(f"{missing}: no distance to the dock to match by (give --dock)")
        x = a.distance[ia]
        # B's approach has decreasing distances: reversed, np.interp's increasing abscissa
        rev = ib[::-1]
        at = _at(b, rev, x, b.distance[rev])
    diff = {
        "north": at["north"] - a.ned[ia, 0],
        "east": at["east"] - a.ned[ia, 1],
        "depth": at["depth"] - a.depth[ia],
        "heading": np.degrees(np.remainder(at["heading"] - a.heading[ia] + math.pi, math.tau))
        - 180.0,
    }
    diff["horizontal"] = np.hypot(diff["north"], diff["east"])
    # a frame matches where any difference is known (a log without positions has depth
    # and heading only); each summary is over the frames where its own is known
    matched = np.logical_or.reduce([np.isfinite(diff[q]) for q in QUANTITIES])
    summary = {q: _summary(x, diff[q]) for q in QUANTITIES}
    notes = []
    unplaced = [tr.name for tr in (a, b) if not np.isfinite(tr.ned[:, 0]).any()]
    if unplaced:
        notes.append(f"no position in {' and '.join(unplaced)}: depth and heading only")
    if a.local or b.local:
        notes.append(
            "some frames have no latitude/longitude: their NED frames are taken to share an origin"
        )
    return {
        "a": a.name,
        "b": b.name,
        "by": by,
        "offset": offset if by == "time" else None,
        "x": "t (s since A's start)" if by == "time" else "distance to the dock (m)",
        "matched": int(matched.sum()),
        "of": len(x),
        "summary": summary,
        "notes": notes,
        "series": {"x": x[matched], **{q: diff[q][matched] for q in QUANTITIES}},
    }


def _summary(x: np.ndarray, d: np.ndarray) -> dict[str, float | None]:
    known = np.isfinite(d)
    x, d = x[known], d[known]
    if len(d) == 0:
        return {"mean": None, "rms": None, "max_abs": None, "at": None}
    worst = int(np.argmax(np.abs(d)))
    return {
        "mean": float(np.mean(d)),
        "rms": float(np.sqrt(np.mean(d * d))),
        "max_abs": float(abs(d[worst])),
        "at": float(x[worst]),
    }


def as_json(result: dict[str, Any]) -> dict[str, Any]:
    """The result without its series (what the CLI prints)."""
    return {k: v for k, v in result.items() if k != "series"}


def as_text(result: dict[str, Any]) -> str:
    units = {"horizontal": "m", "north": "m", "east": "m", "depth": "m", "heading": "deg"}
    lines = [
        f"B = {result['b']} minus A = {result['a']}, matched by {result['by']}: "
        f"{result['matched']} of {result['of']} frames of A",
        f"{'':12}{'mean':>10}{'rms':>10}{'max |.|':>10}  at {result['x']}",
    ]
    for q, s in result["summary"].items():
        if s["mean"] is None:
            lines.append(f"{q:12}{'-':>10}{'-':>10}{'-':>10}")
            continue
        lines.append(
            f"{q + ' ' + units[q]:12}{s['mean']:10.3f}{s['rms']:10.3f}{s['max_abs']:10.3f}"
            f"  {s['at']:.2f}"
        )
    lines += result["notes"]
    return "\n".join(lines)


def plot(result: dict[str, Any], path: Path) -> None:
    """The differences over time (or distance) as a PNG: position, depth, heading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), constrained_layout=True)
    axes[0].plot(s["x"], s["north"], label="north")
    axes[0].plot(s["x"], s["east"], label="east")
    axes[0].plot(s["x"], s["horizontal"], label="apart", color="k")
    axes[0].set_ylabel("position B - A (m)")
    axes[0].legend(loc="best")
    axes[1].plot(s["x"], s["depth"])
    axes[1].set_ylabel("depth B - A (m)")
    axes[2].plot(s["x"], s["heading"])
    axes[2].set_ylabel("heading B - A (deg)")
    axes[2].set_xlabel(result["x"])
    if result["by"] == "distance":
        axes[2].invert_xaxis()  # the dock on the right, as the vehicle approaches it
    fig.suptitle(f"{result['b']} vs {result['a']}")
    fig.savefig(path, dpi=100)
    plt.close(fig)
