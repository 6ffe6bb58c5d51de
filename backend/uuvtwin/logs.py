"""Structured logs: one JSON object per line on stderr, with whatever ``extra`` a call gave.

No token reaches a log: share links' tokens in paths, ``token=`` in query strings and any
field named like a token are redacted. A line logged from one place faster than
:data:`BURST` per :data:`WINDOW` seconds (a server out of descriptors logs each failed
accept) is dropped, and the count dropped is said once the window ends.
"""

import json
import logging
import re
import sys
import time
from typing import Any

_STANDARD = set(vars(logging.LogRecord("", 0, "", 0, "", None, None))) | {"message", "asctime"}
_SECRETS = re.compile(r"(/s/|token=|Bearer\s+)[A-Za-z0-9_\-.~%]{8,}", re.IGNORECASE)
WINDOW = 10.0
"""s over which a message's repeats are counted"""
BURST = 20
"""repeats of one message logged per window; the rest are counted and dropped"""


def redact(text: str) -> str:
    return _SECRETS.sub(lambda m: m.group(1) + "[redacted]", text)


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "time": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": redact(record.getMessage()),
        }
        for key, value in vars(record).items():
            if key in _STANDARD:
                continue
            secret = "token" in key.lower()
            entry[key] = (
                "[redacted]" if secret else redact(value) if isinstance(value, str) else value
            )
        if record.exc_info:
            entry["exception"] = redact(self.formatException(record.exc_info))
        return json.dumps(entry, default=str)


class RateLimit(logging.Filter):
    """At most :data:`BURST` records from one place in the code per window: by the call that
    logs, not by its text, since asyncio formats its messages itself (a server out of
    descriptors logs thousands of "Exception in callback <handle when=...>", each unique)."""

    def __init__(self) -> None:
        super().__init__()
        self._seen: dict[tuple[str, str, int], tuple[float, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, record.pathname, record.lineno)
        now = time.monotonic()
        start, count = self._seen.get(key, (now, 0))
        if now - start >= WINDOW:
            if count > BURST:
                record.msg = f"{record.msg} (and {count - BURST} more like it in {WINDOW:g} s)"
            start, count = now, 0
        self._seen[key] = (start, count + 1)
        if len(self._seen) > 10_000:
            self._seen.clear()
        return count < BURST


def configure_logging(level: int = logging.INFO) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter())
    handler.addFilter(RateLimit())
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)
    # uvicorn's own logging config gives its loggers handlers of their own that would write
    # past the redaction: every line goes through the root's handler
    for name in ("uvicorn", "uvicorn.access", "uvicorn.error"):
        log = logging.getLogger(name)
        log.handlers.clear()
        log.propagate = True
        log.disabled = False
        log.setLevel(logging.NOTSET)
