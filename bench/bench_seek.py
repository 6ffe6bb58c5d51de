"""Seeking in a one-hour recording: ``Recording.frame_at`` through the MCAP index.

Run from backend/:  ``uv run --frozen python ../bench/bench_seek.py``

Writes one hour of frames at 50 Hz (180 000 frames, each with its Foxglove poses, fix and
transforms, plus an event every 5 minutes; no camera images) with ``Recorder`` in a
temporary directory, finishing a chunk every 0.5 s of simulated time, as a real-time
session does every 0.5 s of wall time. Frames are realistic: a vehicle surveying at
1.5 m/s with noisy attitude, the navigation's error, every sensor's age. Reports the write
throughput and the file's size (MB per hour), then times ``frame_at`` at 50 random times
(best of 3 each; p50, p99, max). Baseline measured in this run: the same frame found
without the index, reading the file from the start (mcap's ``NonSeekingReader``) up to
the time asked, at the first ``--baseline`` of those times (each read once; it takes
seconds). The file was just written, so both read from the page cache.
Target: frame_at <= 50 ms.
"""

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from functools import partial
from pathlib import Path

import numpy as np
from mcap.reader import NonSeekingReader

from _common import best, machine
from uuvtwin.io.protocol import (
    SENSORS,
    Control,
    Event,
    Fins,
    Frame,
    Hello,
    Origin,
    Pose,
    Propeller,
    SensorStatus,
    SessionInfo,
    Setpoint,
    VehicleGeometry,
)
from uuvtwin.io.recording import Recorder, Recording

TARGET_MS = 50.0
RATE = 50.0
HOUR = 3600.0
CHUNK_FRAMES = 25
"""frames per chunk: 0.5 s, the recorder's flush interval in a real-time session"""
START_NS = 1_781_000_000_000_000_000
LAT0, LON0 = math.radians(43.1), math.radians(5.9)
EARTH = 6_371_000.0


def hello() -> Hello:
    return Hello(
        session=SessionInfo(
            id="bench",
            name="one hour survey",
            source="simulated",
            scenario="docking",
            seed=1,
            state="running",
            speed=1.0,
            t=0.0,
            duration=HOUR,
            outcome=None,
            recovered=False,
            created=START_NS / 1e9,
            recording="bench.mcap",
        ),
        access="owner",
        scenario={"name": "docking", "seed": 1, "duration": HOUR},
        origin=Origin(latitude=LAT0, longitude=LON0, height=0.0),
        start_ns=START_NS,
        frame_rate=RATE,
        seabed=None,
        dock=None,
        vehicle=VehicleGeometry(
            length=1.6,
            diameter=0.19,
            profile=[(0.1 * i, 0.095 * math.sin(math.pi * i / 16)) for i in range(17)],
            fins=Fins(x=-0.65, span=0.1, chord=0.08, root_radius=0.08, max_angle=0.236),
            propeller=Propeller(x=-0.8, diameter=0.1),
        ),
        waves=None,
        path=[(200.0 * i, 100.0 * (i % 2), 20.0) for i in range(30)],
        mode_distances=(200.0, 50.0, 10.0),
        events=[],
    )


def frames(rng: np.random.Generator) -> Iterator[Frame]:
    n = e = 0.0
    for k in range(int(HOUR * RATE)):
        t = k / RATE
        # legs of 200 s, alternately north and south, stepping east between them
        leg = int(t // 200.0)
        heading = 0.0 if leg % 2 == 0 else math.pi
        heading += 0.02 * math.sin(0.3 * t) + rng.normal(0.0, 0.002)
        u = 1.5 + rng.normal(0.0, 0.01)
        n += u * math.cos(heading) / RATE
        e += u * math.sin(heading) / RATE + 0.1 / RATE
        d = 20.0 + 2.0 * math.sin(t / 60.0)
        roll, pitch = rng.normal(0.0, 0.01), -0.03 + rng.normal(0.0, 0.01)
        error = rng.normal(0.0, 0.5, 3)
        mode = 1 + (leg // 3) % 4
        yield Frame(
            t=t,
            log_time=START_NS + round(t * 1e9),
            truth=Pose(position=(n, e, d), attitude=(roll, pitch, heading)),
            estimate=Pose(
                position=(n + error[0], e + error[1], d + error[2] / 10),
                attitude=(roll + rng.normal(0, 1e-3), pitch, heading + rng.normal(0, 1e-3)),
            ),
            velocity=(u, *rng.normal(0.0, 0.02, 2), *rng.normal(0.0, 0.005, 3)),
            velocity_ned=(u * math.cos(heading), u * math.sin(heading), rng.normal(0, 0.02)),
            speed=u,
            latitude=LAT0 + n / EARTH,
            longitude=LON0 + e / (EARTH * math.cos(LAT0)),
            depth=d,
            altitude=None if k % 1000 < 50 else 30.0 - d + rng.normal(0.0, 0.1),
            mode=mode,
            distance_to_dock=math.hypot(n - 2000.0, e - 1000.0),
            sensors={
                s: SensorStatus(valid=True, age=(k % (i + 2)) / RATE, in_use=i < 4)
                for i, s in enumerate(SENSORS)
            },
            control=Control(
                n=120.0 + rng.normal(0, 1), delta_s=rng.normal(0, 0.02), delta_r=rng.normal(0, 0.02)
            ),
            actuators=Control(n=119.5, delta_s=rng.normal(0, 0.02), delta_r=rng.normal(0, 0.02)),
            setpoint=Setpoint(heading=heading, pitch=-0.03, speed=1.5),
            current=(0.1 + rng.normal(0, 0.01), 0.05, 0.0),
            dock=Pose(position=(2000.0, 1000.0, 30.0), attitude=(0.0, 0.0, 0.6)),
            position_error=float(np.linalg.norm(error)),
        )


def write(path: Path) -> tuple[float, float]:
    """Write the hour; returns (wall s, s inside the recorder)."""
    rng = np.random.default_rng(1)
    total = int(HOUR * RATE)
    in_recorder = 0.0
    wall0 = time.perf_counter()
    # the flushes come from the simulated clock here, as they would from the wall clock live
    with Recorder(path, START_NS, flush_interval=math.inf) as recorder:
        recorder.write_hello(hello())
        for k, frame in enumerate(frames(rng)):
            t0 = time.perf_counter()
            recorder.write_frame(frame)
            if k % 15_000 == 0:
                recorder.write_event(
                    Event(t=frame.t, log_time=frame.log_time, kind="mode", message="mode change")
                )
            if k % CHUNK_FRAMES == CHUNK_FRAMES - 1:
                recorder.flush()
            in_recorder += time.perf_counter() - t0
            if k % 9000 == 0:
                print(f"\rwriting: {k / total:4.0%}", end="", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
    in_recorder += time.perf_counter() - t0
    print("\rwriting: done", file=sys.stderr)
    return time.perf_counter() - wall0, in_recorder


def scan_from_start(path: Path, t: float) -> Frame:
    """The last frame at or before t, reading every record from the start: no index."""
    t_ns = START_NS + round(t * 1e9)
    last = None
    with open(path, "rb") as f:
        for _, _, message in NonSeekingReader(f).iter_messages(
            "/uuvtwin/frame", log_time_order=False
        ):
            if message.log_time > t_ns:
                break
            last = message
    assert last is not None
    return Frame.model_validate_json(last.data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--baseline", type=int, default=10, help="queries timed without index")
    args = parser.parse_args()
    print(machine())
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.mcap"
        wall, in_recorder = write(path)
        size = path.stat().st_size
        n = int(HOUR * RATE)
        print(
            f"wrote {n} frames in {wall:.1f} s ({n / wall:.0f} frames/s with building them; "
            f"{in_recorder / n * 1e6:.0f} µs a frame in the recorder, "
            f"{n / in_recorder / RATE:.0f}x real time)"
        )
        print(f"file: {size / 1e6:.1f} MB for one hour ({size / n:.0f} bytes a frame)")

        t0 = time.perf_counter()
        with Recording(path) as rec:
            open_ms = (time.perf_counter() - t0) * 1e3
            print(f"Recording(path): {open_ms:.0f} ms (reads the summary: the chunk indexes)")
            times = [
                float(t) for t in np.random.default_rng(2).uniform(0, rec.duration, args.queries)
            ]
            seek_ms = []
            for i, t in enumerate(times):
                seek_ms.append(best(partial(rec.frame_at, t), repeats=3) * 1e3)
                print(f"\rseeking: {i + 1}/{len(times)}", end="", file=sys.stderr, flush=True)
            print(file=sys.stderr)
            scan_ms = []
            for i, t in enumerate(times[: args.baseline]):
                frame = rec.frame_at(t)
                t0 = time.perf_counter()
                scanned = scan_from_start(path, t)
                scan_ms.append((time.perf_counter() - t0) * 1e3)
                assert frame == scanned, t
                print(f"\rbaseline: {i + 1}/{args.baseline}", end="", file=sys.stderr, flush=True)
            print(file=sys.stderr)

    p50, p99, worst = (float(np.percentile(seek_ms, q)) for q in (50, 99, 100))
    scan_p50 = statistics.median(scan_ms)
    print(
        f"frame_at, {len(seek_ms)} random times: p50 {p50:.2f} ms, p99 {p99:.2f} ms, "
        f"max {worst:.2f} ms"
    )
    print(
        f"baseline, reading from the start, {len(scan_ms)} of them: p50 {scan_p50:.0f} ms, "
        f"max {max(scan_ms):.0f} ms (the same frames)"
    )
    print(f"baseline / frame_at (p50): {scan_p50 / p50:.0f}")
    verdict = "met" if p99 <= TARGET_MS else "NOT met"
    print(f"target frame_at <= {TARGET_MS:.0f} ms: {verdict} (p99 {p99 / TARGET_MS:.2f} of it)")


if __name__ == "__main__":
    main()
