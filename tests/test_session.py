"""A session in process, with the real manager, simulated source and MCAP recorder."""

import asyncio
import threading
import time
from pathlib import Path

import pytest

from uuvtwin.io.protocol import ControlRequest, CreateSession
from uuvtwin.io.recording import Recorder, is_complete
from uuvtwin.session.manager import Manager, Settings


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
