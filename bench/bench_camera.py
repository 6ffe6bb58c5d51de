"""Time per camera frame: the synthetic image and the image navigation, at 640×480.

Run from backend/:  ``uv run python ../bench/bench_camera.py [OTHER_CHECKOUT [ROUNDS]]``

The frame: the dock light 40 m ahead at 25 m depth, default water, sensor and snow. Timed
in CPU time (``time.process_time``: on a shared machine the wall clock mostly measures the
others), per frame, best of 7 runs of 30 frames, after a first run that compiles (or loads)
the kernels: ``render`` (region of interest around the light, the background drawn by
inverse-CDF lookup), ``image_navigation`` (smoothing, Otsu, connected components on the
occupied rows and columns, centroid) and their sum, and the frame as the docking flies it
(each frame rendered, navigated and dropped: the 30 frames the render's figure keeps alive
cost it some 75 fresh pages each, ~0.1–0.25 ms of system time on this machine, that a
dropped frame's reused memory does not), with one OpenCV thread and with
OpenCV's default (on a frame this small the threads mostly add synchronisation, and their
CPU time counts too). Target (issue 13): render + navigation <= 1 ms a frame.

Alone, it also times in the same run the baseline, the same image rendered the
straightforward way (every pixel's signal and a normal per pixel,
``region_of_interest=False``, best of 3 runs of 10 frames), and the JPEG a watcher of a live
session gets of each frame (``camera_jpeg``: not part of the frame's figure, the session
encodes only the frames it sends). With ``OTHER_CHECKOUT`` (``git worktree add /tmp/x
<commit>``; its kernels compile cold once), each round runs one process per tree in turn
(other, this), one OpenCV thread, and prints each tree's median over the rounds and the
ratio this / other.
"""

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from _common import best, machine
from uuvtwin.core.sensors.camera import CameraSettings, render
from uuvtwin.core.sensors.image_nav import VALID, image_navigation
from uuvtwin.core.sensors.optics import DockLight, WaterOptics, compile_optics

TARGET_MS = 1.0
FRAMES = 30
BASELINE_FRAMES = 10
HERE = Path(__file__).resolve().parent.parent


def sample(threads: int, baseline: bool = False) -> dict[str, float]:
    """This tree's figures (ms a frame) with ``threads`` OpenCV threads."""
    cv2.setNumThreads(threads)
    settings = CameraSettings()
    optics = compile_optics(WaterOptics(), DockLight())
    camera = np.array([-40.0, 0.0, 25.0])
    R = np.eye(3)
    light = np.array([0.0, 0.0, 25.0])
    axis = np.array([-1.0, 0.0, 0.0])
    rng = np.random.default_rng(1)

    def frames(full: bool = False) -> list[np.ndarray]:
        return [
            render(camera, R, light, axis, 25.0, settings, optics, rng, region_of_interest=not full)
            for _ in range(BASELINE_FRAMES if full else FRAMES)
        ]

    images = frames()
    assert all(image_navigation(im, settings)[VALID] for im in images)

    def navigate() -> None:
        for im in images:
            image_navigation(im, settings)

    def fly() -> None:  # as the docking does: each frame navigated, then dropped
        for _ in range(FRAMES):
            image_navigation(render(camera, R, light, axis, 25.0, settings, optics, rng), settings)

    cpu = time.process_time
    got = {
        "render_ms": best(frames, 7, cpu) / FRAMES * 1e3,
        "navigation_ms": best(navigate, 7, cpu) / FRAMES * 1e3,
        "flown_ms": best(fly, 7, cpu) / FRAMES * 1e3,
    }
    got["frame_ms"] = got["render_ms"] + got["navigation_ms"]
    if baseline:
        full = best(lambda: frames(full=True), 3, cpu) / BASELINE_FRAMES * 1e3
        got["full_frame_render_ms"] = full
        from uuvtwin.session.simulated import camera_jpeg

        messages = [image_navigation(im, settings) for im in images]

        def encode() -> None:
            for im, msg in zip(images, messages, strict=True):
                camera_jpeg(im, msg)

        got["jpeg_ms"] = best(encode, 7, cpu) / FRAMES * 1e3
    return got


def alone() -> None:
    print(machine())
    print(f"load average {os.getloadavg()[0]:.1f}")
    for n in (cv2.getNumThreads(), 1):
        got = sample(n, baseline=True)
        print(f"OpenCV threads {n}:")
        print(
            f"  render {got['render_ms']:6.3f} ms/frame (full-frame baseline "
            f"{got['full_frame_render_ms']:.3f} ms; baseline/render "
            f"{got['full_frame_render_ms'] / got['render_ms']:.1f}x)"
        )
        print(f"  image_navigation {got['navigation_ms']:6.3f} ms/frame")
        print(
            f"  render + navigation {got['frame_ms']:6.3f} ms/frame; target <= {TARGET_MS:g} ms: "
            f"{got['frame_ms'] / TARGET_MS:.2f} of target"
        )
        print(f"  frame as flown (each rendered, navigated, dropped) {got['flown_ms']:6.3f} ms")
        print(f"  (not in the frame: its JPEG for a watcher {got['jpeg_ms']:6.3f} ms)")


def versus(other: Path, rounds: int) -> None:
    print(machine())
    print(f"this tree {HERE}, other {other}; load average {os.getloadavg()[0]:.1f} at the start")
    got: dict[Path, list[dict[str, float]]] = {HERE: [], other: []}
    for _ in range(rounds):
        for tree in (other, HERE):
            out = subprocess.run(
                [sys.executable, __file__, "--sample"],
                env={**os.environ, "PYTHONPATH": str(tree / "backend")},
                check=True,
                capture_output=True,
                text=True,
            )
            got[tree].append(json.loads(out.stdout))
    print(f"load average {os.getloadavg()[0]:.1f} at the end; medians of {rounds} rounds, ms")
    for key in ("render_ms", "navigation_ms", "frame_ms", "flown_ms"):
        mine = statistics.median(r[key] for r in got[HERE])
        theirs = statistics.median(r[key] for r in got[other])
        print(f"{key:14s} this {mine:6.3f}  other {theirs:6.3f}  this/other {mine / theirs:5.2f}")
    pairs = zip(got[other], got[HERE], strict=True)
    print("per round, frame ms (other / this):")
    print("  " + ", ".join(f"{o['frame_ms']:.3f} / {t['frame_ms']:.3f}" for o, t in pairs))


def main() -> None:
    if sys.argv[1:] == ["--sample"]:
        print(json.dumps(sample(1)))
    elif len(sys.argv) > 1:
        versus(Path(sys.argv[1]).resolve(), int(sys.argv[2]) if len(sys.argv) > 2 else 5)
    else:
        alone()


if __name__ == "__main__":
    main()
