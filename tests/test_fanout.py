"""A watcher's outbox: decimation, frames dropped oldest first, events never."""

import asyncio
import itertools

from uuvtwin.session.fanout import FRAME_QUEUE, Watcher


def drain(w: Watcher) -> list[str | bytes]:
    async def go() -> list[str | bytes]:
        out: list[str | bytes] = []
        while w.messages or w.frames:
            item = await w.next()
            assert item is not None
            out.append(item)
        return out

    return asyncio.run(go())


def test_frames_are_decimated_to_the_watchers_rate() -> None:
    w = Watcher(rate=20.0)
    for k in range(100):  # 2 s at 50 Hz
        w.offer_frame(k * 0.02, f"f{k}")
    got = drain(w)
    assert len(got) == 40
    assert got[:3] == ["f0", "f3", "f5"]  # 0.00, 0.06 (0.05 falls between steps), 0.10


def test_faster_than_real_time_the_rate_is_per_wall_second() -> None:
    """At 10x, 20 Hz is 20 frames a wall second: one every 0.5 s of simulated time. At 1x
    and slower, 20 frames a simulated second."""
    for speed, every in ((10.0, 0.5), (1.0, 0.05), (0.1, 0.05)):
        w = Watcher(rate=20.0)
        got = []
        for k in range(500):  # 10 s at 50 Hz, read as it comes
            w.offer_frame(k * 0.02, f"{k * 0.02:.2f}", speed)
            got += [float(f) for f in drain(w)]
        assert got[0] == 0.0 and len(got) == round(10.0 / every)
        assert all(abs(b - a - every) < 0.011 for a, b in itertools.pairwise(got))


def test_a_slow_watcher_loses_its_oldest_frames_and_no_event() -> None:
    w = Watcher(rate=50.0)
    for k in range(500):
        w.offer_frame(k * 0.02, f"f{k}")
        if k % 100 == 0:
            w.send(f"e{k}")
    got = drain(w)
    events = [g for g in got if isinstance(g, str) and g.startswith("e")]
    frames = [g for g in got if isinstance(g, str) and g.startswith("f")]
    assert events == ["e0", "e100", "e200", "e300", "e400"]
    assert frames == [f"f{k}" for k in range(500 - FRAME_QUEUE, 500)]
    assert w.dropped == 500 - FRAME_QUEUE


def test_camera_images_do_not_pile_up() -> None:
    w = Watcher(rate=20.0, camera=True)
    for _ in range(10):
        w.offer_image(b"jpeg")
    assert sum(isinstance(m, bytes) for m in w.messages) == 2
    drain(w)
    w.offer_image(b"jpeg")
    assert sum(isinstance(m, bytes) for m in w.messages) == 1


def test_a_closed_watcher_ends_its_sender() -> None:
    w = Watcher(rate=20.0)

    async def go() -> object:
        task = asyncio.create_task(w.next())
        await asyncio.sleep(0)
        w.close()
        return await task

    assert asyncio.run(go()) is None
