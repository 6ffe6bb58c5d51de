"""Stream fan-out: latency from the server making a frame to a client reading it, and the
server's CPU, with 100 WebSocket clients at 20 Hz on loopback.

Run from backend/:  ``uv run --frozen python ../bench/bench_fanout.py``

A real ``uuvtwin serve`` (a subprocess) runs one docking session at 1×; each frame carries
the wall time it was made (``wall_time``). The clients run in 4 processes of 25 so that
parsing 2000 messages a second does not make the clients the bottleneck. Baseline measured
in the same run: one client on the same server. Latency is received − made, per frame per
client; CPU is the server process's user + system time over the window, in % of one core.
Target: p99 ≤ 20 ms with the server under 50 % of one core.
"""

import asyncio
import json
import multiprocessing
import statistics
import sys
import tempfile
import time
from pathlib import Path

import psutil
import websockets

from _common import machine

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from live_server import Server

CLIENTS = 100
PROCESSES = 4
WINDOW = 10.0
"""s of measurement after the clients have connected and drained their first frames."""
TARGET_P99_MS = 20.0
TARGET_CPU = 50.0


async def _clients(url: str, n: int, settle: float) -> list[float]:
    async def one() -> list[float]:
        latencies = []
        async with websockets.connect(url, max_size=None) as ws:
            await ws.recv()
            start = time.monotonic() + settle
            end = start + WINDOW
            while (left := end - time.monotonic()) > 0:
                try:
                    text = await asyncio.wait_for(ws.recv(), left)
                except TimeoutError:
                    break
                now = time.time_ns()
                m = json.loads(text)
                if m["type"] == "frame" and time.monotonic() >= start:
                    latencies.append((now - m["wall_time"]) / 1e6)
        return latencies

    results = await asyncio.gather(*(one() for _ in range(n)))
    return [x for r in results for x in r]


def _process(url: str, n: int, settle: float, out: "multiprocessing.Queue[list[float]]") -> None:
    out.put(asyncio.run(_clients(url, n, settle)))


def measure(server: Server, url: str, clients: int) -> dict[str, float]:
    per = [clients // PROCESSES + (i < clients % PROCESSES) for i in range(PROCESSES)]
    per = [n for n in per if n]
    queue: multiprocessing.Queue[list[float]] = multiprocessing.Queue()
    settle = 3.0
    workers = [multiprocessing.Process(target=_process, args=(url, n, settle, queue)) for n in per]
    for w in workers:
        w.start()
    proc = psutil.Process(server.process.pid)
    time.sleep(settle + 0.5)
    cpu0, wall0 = proc.cpu_times(), time.monotonic()
    time.sleep(WINDOW - 1.0)
    cpu1, wall1 = proc.cpu_times(), time.monotonic()
    latencies = [x for _ in workers for x in queue.get()]
    for w in workers:
        w.join()
    used = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    latencies.sort()

    def pct(q: float) -> float:
        return latencies[min(len(latencies) - 1, int(q * len(latencies)))]

    return {
        "frames": len(latencies),
        "rate_hz": len(latencies) / clients / WINDOW,
        "p50_ms": statistics.median(latencies),
        "p99_ms": pct(0.99),
        "max_ms": latencies[-1],
        "cpu_pct": 100.0 * used / (wall1 - wall0),
    }


def main() -> None:
    print(machine())
    with tempfile.TemporaryDirectory() as data:
        server = Server(Path(data), "--no-demo")
        try:
            c = server.create(seed=1, public=True)
            id = c["session"]["id"]
            while server.get(f"/api/sessions/{id}")["t"] < 1.0:
                time.sleep(0.2)
            url = f"{server.ws}/api/sessions/{id}/stream"
            base = measure(server, url, 1)
            many = measure(server, url, CLIENTS)
        finally:
            server.stop()
    for name, r in (("1 client (baseline)", base), (f"{CLIENTS} clients", many)):
        print(
            f"{name:>20}: {r['rate_hz']:5.1f} Hz each, latency p50 {r['p50_ms']:6.2f} ms, "
            f"p99 {r['p99_ms']:6.2f} ms, max {r['max_ms']:6.1f} ms; server CPU "
            f"{r['cpu_pct']:5.1f} % of one core"
        )
    print(
        f"ratio {CLIENTS} clients / 1: p99 {many['p99_ms'] / base['p99_ms']:.2f}x, "
        f"CPU {many['cpu_pct'] / max(base['cpu_pct'], 1e-9):.2f}x"
    )
    ok_latency = many["p99_ms"] <= TARGET_P99_MS
    ok_cpu = many["cpu_pct"] < TARGET_CPU
    print(
        f"target p99 <= {TARGET_P99_MS:g} ms: {'met' if ok_latency else 'NOT met'}; "
        f"server < {TARGET_CPU:g} % of a core: {'met' if ok_cpu else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
