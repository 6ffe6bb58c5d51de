"""Time per camera frame: the synthetic image and the image navigation, at 640×480.

Run from backend/:  ``uv run python ../bench/bench_camera.py``

The frame: the dock light 40 m ahead at 25 m depth, default water, sensor and snow. Timed
per frame, best of 5 runs of 30 frames, after a first run that compiles (or loads) the
render's numba kernels: ``render`` (region of interest around the light, the background
drawn by inverse-CDF lookup), ``image_navigation`` (smoothing, Otsu, connected components
on the occupied rows and columns, centroid) and their sum. Baseline measured in this run
(best of 3 runs of 10 frames): the same image rendered the straightforward way, every
pixel's signal and a normal per pixel (``region_of_interest=False``). Target: render +
navigation <= 3 ms a frame (the paper captures at 25 Hz, 40 ms a frame). Timed twice: with
OpenCV's default worker threads and with one (on a frame this small the threads mostly add
synchronisation, and on a busy 2-core machine they wait for each other); only the
navigation calls OpenCV.
"""

import cv2
import numpy as np

from _common import best, machine
from uuvtwin.core.sensors.camera import CameraSettings, render
from uuvtwin.core.sensors.image_nav import VALID, image_navigation
from uuvtwin.core.sensors.optics import DockLight, WaterOptics, compile_optics

TARGET_MS = 3.0
FRAMES = 30
BASELINE_FRAMES = 10


def main() -> None:
    print(machine())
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

    threads = cv2.getNumThreads()
    for n in (threads, 1):
        cv2.setNumThreads(n)
        t_render = best(frames) / FRAMES * 1e3
        t_nav = best(navigate) / FRAMES * 1e3
        t_full = best(lambda: frames(full=True), repeats=3) / BASELINE_FRAMES * 1e3
        total = t_render + t_nav
        print(f"OpenCV threads {n}:")
        print(
            f"  render {t_render:6.3f} ms/frame (full-frame baseline {t_full:.3f} ms; "
            f"baseline/render {t_full / t_render:.1f}x)"
        )
        print(f"  image_navigation {t_nav:6.3f} ms/frame")
        print(
            f"  render + navigation {total:6.3f} ms/frame; target <= {TARGET_MS:.0f} ms: "
            f"{total / TARGET_MS:.2f} of target"
        )
    cv2.setNumThreads(threads)


if __name__ == "__main__":
    main()
