"""A session in process, with the real manager, simulated source and MCAP recorder."""

import asyncio
import threading
import time
from pathlib import Path

import pytest

from uuvtwin.core.scenarios.presets import apply_overrides, preset
from uuvtwin.io.protocol import ControlRequest, CreateSession
from uuvtwin.io.recording import Recorder, is_complete
from uuvtwin.session.manager import Manager, Settings
from uuvtwin.session.session import Session
from uuvtwin.session.simulated import SimulatedSource


def test_a_control_while_the_recording_closes_is_answered(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Closing a recording syncs it to disk, which can take a while; a control that comes
    meanwhile (an operator slowing down for the docking as the run ends) is answered and the
    file is finished. The disk is made slow on purpose: the close holds for 0.3 s."""
    closing = threading.Event()
    close = Recorder.close

    def slow_close(self: Recorder) -> None:
        close(self)
        closing.set()
        time.sleep(0.3)

    monkeypatch.setattr(Recorder, "close", slow_close)

    async def go() -> Path:
        manager = Manager(Settings(data=tmp_path, recordings=tmp_path, demo=False))
        await manager.start()
        try:
            req = CreateSession(
                scenario="docking", seed=1, speed=100.0, overrides={"duration": 1.0}
            )
            session, _, _ = await manager.create(req)
            await asyncio.to_thread(closing.wait, 300.0)  # the first run may compile
            assert session.state == "finished"
            await session.control(ControlRequest(action="speed", speed=2.0))
            assert session.events[-1]["kind"] == "control"
            assert session.recording is not None
            return tmp_path / session.recording
        finally:
            await manager.stop()

    assert is_complete(asyncio.run(go()))


def test_an_unrecorded_session_keeps_no_camera_images() -> None:
    """The navigation keeps each image it used until the session takes it for the recording;
    a session with nothing to record it in (no recordings folder, or its recording stopped
    on a full disk) must take them too, or they pile up: ~300 kB each, 10 a second near the
    dock."""

    async def go() -> tuple[int, int]:
        # 54 m before the dock: the camera sees it from the start, not after 1.4 km
        near = apply_overrides(preset("docking"), ["initial.position=[962,962,25]"])
        source = SimulatedSource(near, 1)
        session = Session(
            "unrecorded",
            "docking",
            source,
            scenario_name="docking",
            seed=1,
            public=False,
            created=0.0,
            recordings=None,
            speed=100.0,
        )
        await session.start()
        try:
            nav = source.flight.navigation
            assert nav is not None
            while not source.finished and nav.camera_first + len(nav.camera_messages) < 200:
                await asyncio.sleep(0.05)
            # a step waits for the batch in flight (up to 100 s of flight at 100x), then is
            # one batch more: what a batch leaves behind is left behind for good
            await session.control(ControlRequest(action="pause"))
            await session.control(ControlRequest(action="step", steps=1))
            return nav.camera_first + len(nav.camera_messages), len(nav.images or [])
        finally:
            await session.stop()

    used, kept = asyncio.run(go())
    assert used >= 200  # the camera was in use for 20 s or more
    assert kept == 0


def test_a_finished_run_lets_its_trace_go() -> None:
    """The trace is for the frames and the summary: once the run has ended both are made, and
    a finished session keeps only the last row (an hour's run: 67 of its 86 MiB); a restart
    flies again with a whole trace."""
    source = SimulatedSource(preset("docking").model_copy(update={"duration": 2.0}), 1)
    frames: list[dict[str, object]] = []
    while not source.finished:
        frames += source.step(40)[0]
    last = frames[-1]
    assert len(frames) == 101 and last["t"] == 2.0
    assert source.summary is not None and source.summary["sim_time_s"] == 2.0
    f = source.flight
    for rows in (f.out_x, f.out_u, f.out_ref, f.out_est, f.out_mode):
        assert rows.shape[0] == 1
    assert f.out_x[0].tolist()[:3] == last["truth"]["position"]  # type: ignore[index]
    source.begin()
    assert len(source.step(10)[0]) == 10
