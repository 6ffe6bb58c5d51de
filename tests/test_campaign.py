"""Campaigns as a user runs them: the real CLI in a process, a real Dask LocalCluster of worker
processes on loopback, real parquet files read back with pyarrow, and a real SIGINT.

The runs are short: the docking preset started 54 m before the dock (the last 25 m on its
axis, the dock's funnel widened to 1.5 m so that a varied success radius up to 1.2 m fits
it), so each flies ~38 s on navigation with every sensor; the cheaper tests fly on the true
state.
"""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.optimize import brentq
from scipy.stats import norm

from live_server import interruptible
from uuvtwin.campaign.plan import Plan, parse_grid, parse_vary
from uuvtwin.campaign.stats import describe, wilson
from uuvtwin.cli import main
from uuvtwin.core.scenarios.presets import preset

SHORT = [
    "--set",
    "initial.position=[962,962,25]",
    "--set",
    "mission.final_leg=25",
    "--set",
    "environment.dock.funnel_radius=1.5",
    "--duration",
    "60",
]
VARY = ["--vary", "mission.funnel_radius=0.3:1.2", "--vary", "environment.current.speed_max=0:0.3"]
TRUTH = ["--set", "navigation.enabled=false"]
NOT_REPRODUCIBLE = {"wall_time_s", "real_time_factor"}


def uuvtwin(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uuvtwin.cli", *args],
        capture_output=True,
        text=True,
        timeout=1800,
        **kwargs,
    )


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """Four navigated runs on two worker processes, with traces."""
    out = tmp_path_factory.mktemp("campaign") / "c"
    args = ["campaign", "--runs", "4", "--workers", "2", "--batch", "1", "--traces"]
    done = uuvtwin(*args, *SHORT, *VARY, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == json.loads((out / "summary.json").read_text())
    return out


def test_the_parquet_has_a_row_a_run_with_its_settings_and_summary(campaign):
    table = pq.read_table(campaign / "runs.parquet")
    rows = table.to_pylist()
    assert [r["seed"] for r in rows] == [1, 2, 3, 4]
    plan = Plan.from_json(json.loads((campaign / "plan.json").read_text()))
    for i, r in enumerate(rows):
        assert {k: r[k] for k in plan.vary} == plan.run(i).settings
        assert 0.3 <= r["mission.funnel_radius"] < 1.2
        assert 0.0 <= r["environment.current.speed_max"] < 0.3
        summary = json.loads(r["summary"])
        assert r["docked"] is summary["docked"] and r["seed"] == summary["seed"]
        assert r["final_estimate_error_m"] == summary["final_estimate_error_m"]
        assert 0 < r["wall_time_s"] <= r["run_wall_time_s"]
        # every run flies the modes II -> III -> IV; the first entry into each is its column
        first: dict[str, dict] = {}
        for event in summary["nav_mode_transitions"]:
            first.setdefault(event["mode"], event)
        assert set(first) == {"II", "III", "IV"}
        for mode, event in first.items():
            assert r[f"handover_distance_m_{mode}"] == event["distance_m"]
            assert r[f"handover_t_s_{mode}"] == event["t_s"]
            assert r[f"max_position_error_m_{mode}"] == summary["max_position_error_m"][mode]
        # success is the funnel test on this run's own (varied) funnel radius
        inside = r["terminal_radial_error_m"] <= r["mission.funnel_radius"]
        straight = r["terminal_heading_error_deg"] <= 10.0
        assert r["docked"] is (inside and straight)
        assert (r["failure_cause"] is None) is r["docked"]


def test_the_summary_counts_the_runs_and_gives_a_wilson_interval(campaign):
    summary = json.loads((campaign / "summary.json").read_text())
    rows = pq.read_table(campaign / "runs.parquet").to_pylist()
    docked = [r for r in rows if r["docked"]]
    assert summary["runs"] == summary["planned"] == 4 and summary["complete"] is True
    assert summary["docked"] == len(docked)
    assert summary["success_rate"] == pytest.approx(len(docked) / 4, abs=1e-15)
    lo, hi = summary["success_rate_wilson95"]
    assert (lo, hi) == pytest.approx(score_test_interval(len(docked), 4), abs=1e-9)
    times = sorted(r["time_to_dock_s"] for r in docked)
    if times:
        assert summary["time_to_dock_s"]["median"] == pytest.approx(
            (times[(len(times) - 1) // 2] + times[len(times) // 2]) / 2, abs=1e-12
        )
    errors = [r["terminal_radial_error_m"] for r in rows]
    assert summary["terminal_radial_error_m"]["n"] == 4
    assert min(errors) <= summary["terminal_radial_error_m"]["p95"] <= max(errors)
    failed = {r["seed"]: r["outcome"] for r in rows if not r["docked"]}
    by_cause = {s: cause for cause, f in summary["failures"].items() for s in f["seeds"]}
    assert by_cause == failed
    assert sum(f["count"] for f in summary["failures"].values()) == 4 - len(docked)


def test_traces_are_kept_at_one_hertz(campaign):
    rows = pq.read_table(campaign / "runs.parquet", columns=["seed", "sim_time_s"]).to_pylist()
    for r in rows:
        trace = np.load(campaign / "traces" / f"seed-{r['seed']}.npz")
        assert trace["t"][-1] == pytest.approx(r["sim_time_s"], abs=1e-9)
        assert np.allclose(np.diff(trace["t"][:-1]), 1.0)
        assert trace["eta"].shape == (trace["t"].size, 6)
        assert set(np.unique(trace["mode"][1:])) <= {2.0, 3.0, 4.0}  # row 0 is before a step


def test_a_row_is_reproduced_alone_by_simulate_bit_for_bit(campaign):
    rows = pq.read_table(campaign / "runs.parquet").to_pylist()
    plan = Plan.from_json(json.loads((campaign / "plan.json").read_text()))
    alone = {}
    for i in (1, 3):  # both at once: the machine has two cores
        run = plan.run(i)
        sets = [a for s in run.assignments() for a in ("--set", s)]
        argv = [sys.executable, "-m", "uuvtwin.cli", "simulate", "--seed", str(run.seed)]
        alone[i] = subprocess.Popen([*argv, *SHORT, *sets], stdout=subprocess.PIPE, text=True)
    for i, proc in alone.items():
        out, _ = proc.communicate(timeout=1800)
        assert proc.returncode == 0
        mine, theirs = json.loads(out), json.loads(rows[i]["summary"])
        for key in NOT_REPRODUCIBLE:
            mine.pop(key), theirs.pop(key)
        assert mine == theirs


def score_test_interval(k: int, n: int) -> tuple[float, float]:
    """Wilson's interval as its definition: the p where the score test's z equals 1.96,
    found by root bracketing (independent of the closed form)."""
    z = norm.ppf(0.975)
    p_hat = k / n

    def score(p: float) -> float:
        return abs(p_hat - p) - z * math.sqrt(p * (1 - p) / n)

    # the score is 0 at p_hat itself: bracket each root off it
    lo = 0.0 if k == 0 else brentq(score, 1e-15, p_hat - 1e-12, xtol=1e-15)
    hi = 1.0 if k == n else brentq(score, p_hat + 1e-12, 1 - 1e-15, xtol=1e-15)
    return lo, hi


@pytest.mark.parametrize(
    ("k", "n", "published"),
    [  # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score)
        (81, 263, (0.2553, 0.3662)),
        (15, 148, (0.0624, 0.1605)),
        (0, 20, (0.0, 0.1611)),
        (1, 29, (0.0061, 0.1718)),
    ],
)
def test_wilson_interval_matches_newcombe_and_the_score_test(k, n, published):
    assert wilson(k, n) == pytest.approx(published, abs=5e-5)
    assert wilson(k, n) == pytest.approx(score_test_interval(k, n), abs=1e-12)


def test_wilson_interval_at_every_count_of_ten_and_its_refusals():
    for k in range(11):
        assert wilson(k, 10) == pytest.approx(score_test_interval(k, 10), abs=1e-12)
    with pytest.raises(ValueError, match="successes"):
        wilson(3, 2)


def test_describe_is_median_and_95th_percentile_of_the_given_values():
    values = [None, *range(1, 21)]
    assert describe(values) == {"n": 20, "median": 10.5, "p95": pytest.approx(19.05)}
    assert describe([None, None]) is None


def test_varied_values_follow_the_seed_and_key_alone():
    base = preset("docking").model_dump(mode="json")
    one = Plan(base, runs=50, seed_start=10, vary=parse_vary(["mission.funnel_radius=0.2:0.8"]))
    two = Plan(
        base,
        runs=50,
        seed_start=10,
        vary=parse_vary(["environment.current.speed_max=0:0.5", "mission.funnel_radius=0.2:0.8"]),
    )
    radii = [r.settings["mission.funnel_radius"] for r in one.all_runs()]
    assert radii == [r.settings["mission.funnel_radius"] for r in two.all_runs()]
    speeds = [r.settings["environment.current.speed_max"] for r in two.all_runs()]
    assert min(radii) >= 0.2 and max(radii) < 0.8 and len(set(radii)) == 50
    assert radii != speeds and min(speeds) >= 0.0 and max(speeds) < 0.5
    later = Plan(base, runs=20, seed_start=30, vary=one.vary)
    assert [r.settings for r in later.all_runs()] == [r.settings for r in one.all_runs()[20:40]]


def test_grids_multiply_and_interleave():
    base = preset("spiral").model_dump(mode="json")
    grid = parse_grid(["environment.current.speed_max=0,0.25", "navigation.enabled=true,false"])
    plan = Plan(base, runs=3, grid=grid)
    assert plan.total == 12
    cells = [tuple(r.settings.values()) for r in plan.all_runs()]
    assert cells[:4] == [(0, True), (0, False), (0.25, True), (0.25, False)]
    assert all(cells.count(c) == 3 for c in set(cells))
    assert parse_grid(["initial.position=[0,0,1],[0,0,2]"]) == {
        "initial.position": [[0, 0, 1], [0, 0, 2]]
    }
    assert parse_grid(["name=a,b"]) == {"name": ["a", "b"]}


def test_grid_and_vary_on_an_existing_scheduler(tmp_path):
    from distributed import LocalCluster

    out = tmp_path / "g"
    grid = [
        "--grid",
        "environment.current.speed_max=0,0.4",
        "--grid",
        "mission.funnel_radius=0.3,1",
    ]
    with LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        args = ["campaign", "--runs", "2", "--scheduler", cluster.scheduler_address, *SHORT]
        args += TRUTH
        done = uuvtwin(*args, *grid, "--vary", "mission.approach_speed=1.2:1.8", "--out", str(out))
    assert done.returncode == 0, done.stderr
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    cells = [(r["environment.current.speed_max"], r["mission.funnel_radius"]) for r in rows]
    assert cells == [(0, 0.3), (0, 1), (0.4, 0.3), (0.4, 1)] * 2
    assert all(1.2 <= r["mission.approach_speed"] < 1.8 for r in rows)
    assert len({r["mission.approach_speed"] for r in rows}) == 8
    for r in rows:
        inside = r["terminal_radial_error_m"] <= r["mission.funnel_radius"]
        assert r["docked"] is (inside and r["terminal_heading_error_deg"] <= 10.0)
    summary = json.loads(done.stdout)
    assert summary["grid"] == {
        "environment.current.speed_max": [0, 0.4],
        "mission.funnel_radius": [0.3, 1],
    }


def test_an_interrupted_campaign_keeps_its_runs_and_resumes_without_repeating_one(tmp_path):
    out = tmp_path / "r"
    args = ["campaign", "--runs", "30", "--workers", "2", "--batch", "1", *TRUTH, "--out", str(out)]
    first = subprocess.Popen(
        [sys.executable, "-m", "uuvtwin.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=interruptible,
    )
    deadline = time.monotonic() + 900
    while not list((out / "parts").glob("part-*.parquet")):
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.05)
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=300)
    assert first.returncode == 130, err
    kept = {p.name: p.read_bytes() for p in (out / "parts").glob("part-*.parquet")}
    assert 0 < len(kept) < 30 and "rerun the same command to resume" in err
    partial = json.loads((out / "summary.json").read_text())
    assert partial["runs"] == len(kept) and partial["complete"] is False

    screen, second = on_a_terminal([sys.executable, "-m", "uuvtwin.cli", *args])
    assert second.returncode == 0
    assert "campaign docking" in screen and "/30 runs" in screen
    parts = {p.name: p.read_bytes() for p in (out / "parts").glob("part-*.parquet")}
    assert all(parts[name] == data for name, data in kept.items())  # none flown again
    seeds = [
        s for p in (out / "parts").glob("*.parquet") for s in pq.read_table(p)["seed"].to_pylist()
    ]
    assert sorted(seeds) == list(range(1, 31))
    assert json.loads(second.stdout)["runs"] == 30

    again = uuvtwin(*args)  # nothing left: no cluster, the same results
    assert again.returncode == 0 and json.loads(again.stdout)["runs"] == 30

    other = uuvtwin(*args[:-2], "--vary", "mission.funnel_radius=0.2:0.4", "--out", str(out))
    assert other.returncode == 2
    assert "holds another campaign" in other.stderr and "vary" in other.stderr


def on_a_terminal(argv: list[str]) -> tuple[str, subprocess.CompletedProcess]:
    """Run argv with a pty as its stderr; what it drew there, and the finished process."""
    master, slave = os.openpty()
    chunks: list[bytes] = []

    def drain() -> None:  # keep reading, or a full pty buffer would block the child
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        proc = subprocess.run(argv, stderr=slave, stdout=subprocess.PIPE, text=True, timeout=900)
    finally:
        os.close(slave)
        reader.join(timeout=10)
        os.close(master)
    return b"".join(chunks).decode(errors="replace"), proc


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--vary", "mission.funnel_radius=0.5"], "KEY=LO:HI"),
        (["--vary", "mission.funnel_radius=0.5:0.2"], "LO < HI"),
        (["--vary", "mission.funnel_radius=a:b"], "numbers"),
        (["--vary", "mission.funel_radius=0.1:0.2"], "funel_radius"),
        (["--vary", "mission.funnel_radius=-1:0.2"], "funnel_radius"),
        (["--grid", "mission.funnel_radius="], "KEY=V1,V2"),
        (["--grid", "mission.funnel_radius=1,1"], "repeated"),
        (["--grid", "x=1,2", "--vary", "x=1:2"], "both varied and on the grid"),
        (["--vary", "x=1:2", "--vary", "x=1:3"], "given twice"),
        (["--runs", "0"], "--runs"),
        (["--workers", "0"], "--workers"),
        (["--batch", "0"], "--batch"),
        (["--seed-start", "-1"], "--seed-start"),
    ],
)
def test_bad_arguments_are_refused_with_a_message_that_names_them(args, message, tmp_path, capsys):
    argv = ["campaign", "--runs", "2", *args, "--out", str(tmp_path / "x")]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x" / "parts").exists()


def test_an_unreachable_scheduler_is_named(tmp_path, capsys):
    argv = ["campaign", "--runs", "1", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err
