"""An import job's work happens in a child process of the real server: the server's own
memory does not grow with it, a child killed mid-import fails its job clearly and leaves no
file, deleting the job or stopping the server kills the child, and the server keeps serving."""

import json
import os
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from live_server import Server
from test_import_api import finished, upload
from test_imports import tlog_records

MiB = 2**20


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(tmp_path_factory.mktemp("import-child"), "--no-demo")
    try:
        yield s
    finally:
        s.stop()


def long_tlog(size: int) -> tuple[bytes, int]:
    """The tests' pymavlink-written dive again and again, 2 s later each time, to about
    ``size`` bytes; the bytes and the messages."""
    records = tlog_records()
    block = [(struct.unpack(">Q", r[:8])[0], r[8:]) for r in records]
    repeats = max(1, size // sum(len(r) for r in records))
    out = bytearray()
    for k in range(repeats):
        for us, frame in block:
            out += struct.pack(">Q", us + k * 2_000_000) + frame
    return bytes(out), repeats * len(records)


def rss(pid: int) -> int:
    """bytes resident"""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise AssertionError(f"no VmRSS for {pid}")


def logged(server: Server, message: str, job: str) -> dict[str, Any]:
    """The server's log line ``message`` of ``job``, waited for."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        for line in Path(server.log.name).read_text(errors="replace").splitlines():
            if not line.startswith("{"):
                continue
            entry = json.loads(line)
            if entry.get("message") == message and entry.get("job") == job:
                return dict(entry)
        time.sleep(0.05)
    raise AssertionError(f"no {message!r} for job {job} in {server.log.name}")


def gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")  # ended, not reaped
    except FileNotFoundError:
        return True


def decoding(server: Server, started: dict[str, Any]) -> dict[str, Any]:
    """The job once its child has said it is part way through the file."""
    path = f"/api/imports/{started['job']['id']}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        _, job = server.request("GET", path, token=started["owner_token"])
        if job["state"] != "queued" and 0 < job["fraction"] < 1:
            return dict(job)
        assert job["state"] in ("queued", "importing"), job
        time.sleep(0.02)
    raise AssertionError(f"{path} never got part way: {job}")


def files(server: Server) -> set[str]:
    """The recordings folder's files (hidden ones too: a partial recording) and the uploads
    kept for jobs."""
    folders = (server.data / "recordings", server.data / "imports")
    return {str(p.relative_to(server.data)) for f in folders if f.exists() for p in f.iterdir()}


def test_the_import_runs_in_a_child_and_the_server_does_not_grow(
    server: Server, tmp_path: Path
) -> None:
    data, messages = long_tlog(1 * MiB)
    status, started = upload(server, "long.tlog", data)
    assert status == 202, started
    id = started["job"]["id"]
    pid = logged(server, "import started", id)["pid"]
    parent = server.process.pid
    assert pid != parent
    with open(f"/proc/{pid}/stat") as f:
        assert int(f.read().rsplit(")", 1)[1].split()[1]) == parent  # the server's child
    with open(f"/proc/{pid}/cmdline", "rb") as f:
        assert b"uuvtwin.imports.cli\0import\0" in f.read()
    # sampled while the child decodes: an import in the server itself adds numba's LLVM
    # (~54 MB) and its batches (~40 MB)
    before = rss(parent)
    most = before
    path = f"/api/imports/{id}"
    fractions = []
    while True:
        _, job = server.request("GET", path, token=started["owner_token"])
        most = max(most, rss(parent))
        fractions.append(job["fraction"])
        if job["state"] in ("done", "failed"):
            break
        time.sleep(0.05)
    assert job["state"] == "done", job
    assert most - before < 30 * MiB, (before, most)
    # the progress came back from the child: part-way fractions, in order
    assert any(0 < f < 1 for f in fractions) and fractions == sorted(fractions)
    assert job["decoded"] == job["report"]["messages"]["decoded"] == messages
    assert job["report"]["messages"]["by_kind"]["ATTITUDE"]["decoded"] == messages // 3
    assert gone(pid)


def test_a_child_killed_mid_import_fails_its_job_and_leaves_nothing(
    server: Server, tmp_path: Path
) -> None:
    data, _ = long_tlog(4 * MiB)
    before = files(server)
    status, started = upload(server, "killed.tlog", data)
    assert status == 202, started
    decoding(server, started)
    pid = logged(server, "import started", started["job"]["id"])["pid"]
    os.kill(pid, signal.SIGKILL)
    status, job, _ = finished(server, started)
    assert status == 500 and job["state"] == "failed", job
    assert job["error"] == {
        "error": "internal",
        "detail": "the import's process was killed (SIGKILL): nothing recorded",
    }
    assert job["recording"] is None and job["report"] is None
    assert files(server) == before
    # the server serves on, and imports the next one
    assert server.get("/api/health")
    small, messages = long_tlog(20_000)
    status, started = upload(server, "next.tlog", small)
    assert status == 202, started
    status, job, _ = finished(server, started)
    assert status == 200 and job["decoded"] == messages, job


def test_deleting_a_running_import_kills_its_child(server: Server) -> None:
    data, _ = long_tlog(4 * MiB)
    before = files(server)
    status, started = upload(server, "deleted.tlog", data)
    assert status == 202, started
    decoding(server, started)
    id, token = started["job"]["id"], started["owner_token"]
    pid = logged(server, "import started", id)["pid"]
    assert server.request("DELETE", f"/api/imports/{id}")[0] == 401
    assert server.request("DELETE", f"/api/imports/{id}", token=started["share_token"])[0] == 403
    assert server.request("DELETE", f"/api/imports/{id}", token=token)[0] == 204
    assert server.request("GET", f"/api/imports/{id}", token=token)[0] == 404
    deadline = time.monotonic() + 30
    while not (gone(pid) and files(server) == before):
        assert time.monotonic() < deadline, files(server) - before
        time.sleep(0.05)


def test_stopping_the_server_kills_its_import(tmp_path: Path) -> None:
    server = Server(tmp_path, "--no-demo")
    try:
        data, _ = long_tlog(4 * MiB)
        before = files(server)
        status, started = upload(server, "stopped.tlog", data)
        assert status == 202, started
        decoding(server, started)
        pid = logged(server, "import started", started["job"]["id"])["pid"]
    finally:
        server.stop()
    assert gone(pid)
    assert files(server) == before


def test_the_command_line_the_jobs_run(tmp_path: Path) -> None:
    """``python -m uuvtwin.imports.cli import`` as a job runs it: a JSON line a step on
    stderr, the report alone on stdout, the recording under the name and folder given."""
    data, messages = long_tlog(1 * MiB)
    (tmp_path / "long.tlog").write_bytes(data)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "uuvtwin.imports.cli", "import", str(tmp_path / "long.tlog")]
    command += [f"--recordings={out}", "--name=dive.mcap", "--json-progress"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["recording"] == "dive.mcap" and report["messages"]["decoded"] == messages
    assert sorted(p.name for p in out.iterdir()) == ["dive.mcap"]
    steps = [json.loads(line) for line in done.stderr.splitlines()]
    assert len(steps) >= 3 and {s["phase"] for s in steps} == {"decoding"}
    fractions = [s["fraction"] for s in steps]
    assert fractions == sorted(fractions) and fractions[0] > 0 and fractions[-1] <= 1
    assert [s["decoded"] for s in steps] == sorted(s["decoded"] for s in steps)
    # a second import under the same name is refused, not written over
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "has a recording of that name" in done.stderr


def test_a_killed_server_takes_its_import_with_it(tmp_path: Path) -> None:
    """A server killed outright cannot kill its import: the child's next progress line finds
    no reader, and it ends, removing its partial recording."""
    server = Server(tmp_path, "--no-demo")
    try:
        data, _ = long_tlog(4 * MiB)
        status, started = upload(server, "orphan.tlog", data)
        assert status == 202, started
        decoding(server, started)
        pid = logged(server, "import started", started["job"]["id"])["pid"]
    finally:
        server.kill()
        server.log.close()
    deadline = time.monotonic() + 30
    while not gone(pid):
        assert time.monotonic() < deadline, f"the import {pid} goes on without its server"
        time.sleep(0.05)
    assert list((tmp_path / "recordings").iterdir()) == []
