"""The log: no token in any line, and a flood of one message cut to a few lines a window."""

import io
import json
import logging

import pytest

from uuvtwin import logs


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> io.StringIO:
    out = io.StringIO()
    monkeypatch.setattr(logs.sys, "stderr", out)
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    logs.configure_logging()
    yield out
    root.handlers[:], _ = saved
    root.setLevel(saved[1])


def lines(out: io.StringIO) -> list[dict[str, object]]:
    return [json.loads(line) for line in out.getvalue().splitlines()]


def test_tokens_are_redacted_wherever_they_appear(captured: io.StringIO) -> None:
    token = "Vx3_" + "a" * 39
    log = logging.getLogger("uvicorn.access")
    log.info('%s - "GET /s/%s HTTP/1.1" 200', "127.0.0.1:5", token)
    log.info('"GET /api/sessions/x/stream?rate=20&token=%s HTTP/1.1"', token)
    logging.getLogger("uuvtwin").info(
        "made", extra={"owner_token": token, "note": f"Bearer {token}"}
    )
    text = captured.getvalue()
    assert token not in text and text.count("[redacted]") == 4, text
    first, second, third = lines(captured)
    assert first["message"] == '127.0.0.1:5 - "GET /s/[redacted] HTTP/1.1" 200'
    assert "token=[redacted] HTTP" in str(second["message"])
    assert third["owner_token"] == "[redacted]" and third["note"] == "Bearer [redacted]"


def test_a_flood_of_one_message_is_cut_and_counted(
    captured: io.StringIO, monkeypatch: pytest.MonkeyPatch
) -> None:
    now = [1000.0]
    monkeypatch.setattr(logs.time, "monotonic", lambda: now[0])
    log = logging.getLogger("asyncio")

    def accept_failed() -> None:  # one place in the code, as asyncio's
        log.error("socket.accept() out of system resource")

    for _ in range(5000):
        accept_failed()
    log.error("another message")
    assert len(lines(captured)) == logs.BURST + 1
    now[0] += logs.WINDOW
    accept_failed()
    last = lines(captured)[-1]
    assert f"and {5000 - logs.BURST} more like it" in str(last["message"])


def test_a_flood_from_one_place_is_cut_whatever_its_text(captured: io.StringIO) -> None:
    # asyncio formats each message itself: thousands of lines, none alike, from one call
    log = logging.getLogger("asyncio")
    for i in range(5000):
        log.error(f"Exception in callback <TimerHandle when={i}.5>")
    assert len(lines(captured)) == logs.BURST
