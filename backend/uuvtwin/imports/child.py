"""An import in a child process, for the server's jobs: ``python -m uuvtwin.imports.cli
import FILE ... --json-progress``, its progress read back a line at a time, and its end made
the report or the error the import ended in (as :func:`uuvtwin.imports.build.import_file`
would have raised it in the server).

The child takes what an import needs (numba's LLVM, ~54 MB, and the decoders' batches) and
gives it back to the system when it ends, so the server keeps to its own memory; a decoder's
crash or a file that exhausts memory ends the child, not the server.
"""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
from collections import deque
from pathlib import Path
from typing import Any

from uuvtwin.imports.build import Progress
from uuvtwin.imports.report import NothingToShowError, UnreadableLogError

TAIL = 20
"""lines of the child's stderr kept that are not progress, for the server's log"""
TRACEBACK = "Traceback (most recent call last):"
_ERROR = re.compile(r"([A-Za-z_][\w.]*)(:|$)")
"""a traceback's last line: ``KeyError: 'x'``, ``MemoryError``, ``numba.core.errors.X: ...``"""


class ImportDiedError(RuntimeError):
    """The child ended without a report: killed, crashed, out of memory. The message is
    for the uploader; ``output`` (the end of the child's stderr) for the server's log."""

    def __init__(self, detail: str, output: list[str]) -> None:
        super().__init__(detail)
        self.output = output


class ImportProcess:
    """One import's child process, started at once; :meth:`result` follows it to its end."""

    def __init__(
        self,
        path: Path,
        recordings: Path,
        name: str,
        folder: Path,
        fmt: str | None = None,
        mapping: str | None = None,
        origin: str | None = None,
        dock: str | None = None,
    ) -> None:
        """``folder`` holds the child's report and mapping files (named with a leading dot:
        an upload kept there never is); ``mapping`` is a CSV mapping's JSON, ``origin`` and
        ``dock`` the command line's text."""
        # --key=value: a southern latitude would otherwise read as an option
        args = [str(path), f"--recordings={recordings}", f"--name={name}", "--json-progress"]
        if fmt is not None:
            args.append(f"--format={fmt}")
        if mapping is not None:
            table = folder / ".mapping.json"
            table.write_text(mapping)
            args.append(f"--mapping={table}")
        if origin is not None:
            args.append(f"--origin={origin}")
        if dock is not None:
            args.append(f"--dock={dock}")
        self.path = path
        self._report = folder / ".report.json"
        command = [sys.executable, "-m", "uuvtwin.imports.cli", "import", *args]
        with open(self._report, "xb") as out:
            self._process = subprocess.Popen(
                command, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.PIPE
            )
        self.pid = self._process.pid
        # signals go through a pidfd: once the child is reaped, never to a process that
        # took its pid
        self._pidfd: int | None = os.pidfd_open(self.pid)
        self._lock = threading.Lock()
        self.peak = 0
        """bytes, the child's peak resident set (once it has ended)"""

    def kill(self) -> None:
        """End the child now (a cancelled job, the server stopping)."""
        with self._lock, contextlib.suppress(ProcessLookupError):
            if self._pidfd is not None:
                signal.pidfd_send_signal(self._pidfd, signal.SIGKILL)

    def result(self, progress: Progress) -> dict[str, Any]:
        """The import's report, its progress given to ``progress`` meanwhile; raises
        NothingToShowError or UnreadableLogError as the import did, ImportDiedError when the child
        ended without either."""
        tail: deque[str] = deque(maxlen=TAIL)
        traced = False
        assert self._process.stderr is not None
        with self._process.stderr as lines:
            for line in lines:
                step = _step(line)
                if step is not None:
                    progress(*step)
                    continue
                tail.append(line.decode(errors="replace").rstrip())
                traced = traced or tail[-1] == TRACEBACK
        _, status, usage = os.wait4(self.pid, 0)
        with self._lock:
            assert self._pidfd is not None
            os.close(self._pidfd)
            self._pidfd = None
        code = self._process.returncode = os.waitstatus_to_exitcode(status)
        self.peak = usage.ru_maxrss * 1024
        text = self._report.read_text()
        if code == 0:
            return dict(json.loads(text))
        if code == 2 and text.startswith("{"):
            answer = json.loads(text)
            if answer["error"] == "nothing_to_show":
                raise NothingToShowError(self.path.name, answer["found"])
            raise UnreadableLogError(answer["detail"])
        raise ImportDiedError(_death(code, tail[-1] if traced else None), list(tail))


def _step(line: bytes) -> tuple[str, float, int] | None:
    if not line.startswith(b'{"phase"'):
        return None
    try:
        step = json.loads(line)
        return str(step["phase"]), float(step["fraction"]), int(step["decoded"])
    except (ValueError, KeyError, TypeError):
        return None


def _death(code: int, error: str | None) -> str:
    """What the job says of a child that ended without a report (``error``: the last line
    of the traceback it printed, if it did)."""
    if code < 0:
        return f"the import's process was killed ({signal.Signals(-code).name}): nothing recorded"
    found = _ERROR.match(error) if error is not None else None
    if found is None:
        return f"the import's process ended with status {code}: nothing recorded"
    return f"the import failed: {found.group(1).rsplit('.', 1)[-1]}"
