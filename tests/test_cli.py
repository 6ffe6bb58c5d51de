"""The headless CLI as a user meets it: a real process, real files, clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from uuvtwin.cli import main
from uuvtwin.core.scenarios.models import Scenario

SUMMARY_KEYS = {
    "scenario",
    "seed",
    "sim_time_s",
    "wall_time_s",
    "finite",
    "docked",
    "time_to_dock_s",
    "terminal_radial_error_m",
    "terminal_heading_error_deg",
    "tracking_rms_m",
}


def uuvtwin(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "uuvtwin.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_scenario_show_prints_every_setting_and_it_round_trips(tmp_path):
    shown = uuvtwin("scenario", "show", "docking")
    assert shown.returncode == 0, shown.stderr
    data = json.loads(shown.stdout)
    assert data["mission"]["dock_position"] == [1000.0, 1000.0, 25.0]
    assert "Nuudr" in data["vehicle"] and "rules" in data["autopilot"]["heading"]
    scenario = Scenario.model_validate(data)
    data["environment"]["current"]["speed_max"] = 0.1
    data["duration"] = 30.0
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    run = uuvtwin(
        "simulate",
        "--scenario-file",
        str(path),
        "--seed",
        "4",
        "--summary",
        str(tmp_path / "s.json"),
        "--trace",
        str(tmp_path / "t.npz"),
    )
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert set(summary) >= SUMMARY_KEYS
    assert summary["sim_time_s"] == pytest.approx(30.0)
    assert summary["docked"] is False and summary["tracking_rms_m"] is None
    assert json.loads((tmp_path / "s.json").read_text()) == summary
    trace = np.load(tmp_path / "t.npz")
    n = trace["t"].shape[0]
    assert n == 1501
    assert trace["eta"].shape == (n, 6) and trace["nu"].shape == (n, 6)
    assert trace["u"].shape == (n, 3) and trace["desired"].shape == (n, 3)
    assert np.all(np.linalg.norm(trace["current"][:, :2], axis=1) <= 0.1 + 1e-12)
    assert scenario.mission.kind == "docking"


def test_spiral_summary_has_tracking_and_no_docking_fields(capsys):
    assert main(["simulate", "--scenario", "spiral", "--seed", "2", "--duration", "140"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenario"] == "spiral" and summary["seed"] == 2
    assert summary["tracking_rms_m"] is not None and summary["docked"] is None
    assert summary["terminal_radial_error_m"] is None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "environment.current.speed_max=-1"], "speed_max"),
        (["--set", "environment.curent.speed_max=0.1"], "curent"),
        (["--set", "environment.current.nope=1"], "nope"),
        (["--set", "no-equals-sign"], "dotted.path=VALUE"),
        (["--set", "dt=5"], "dt"),
        (["--scenario-file", "/does/not/exist.json"], "/does/not/exist.json"),
    ],
)
def test_bad_input_is_refused_with_a_message_that_names_it(args, message, capsys):
    code = main(["simulate", "--scenario", "docking", "--duration", "1", *args])
    assert code == 2
    assert message in capsys.readouterr().err


def test_malformed_scenario_file_names_the_problem(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"mission": {"kind": "docking", "funnel_radius": -1}}')
    assert main(["simulate", "--scenario-file", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "funnel_radius" in err
    bad.write_text("{not json")
    assert main(["simulate", "--scenario-file", str(bad)]) == 2
    assert "invalid scenario" in capsys.readouterr().err


def test_a_terminal_gets_a_progress_bar():
    import os
    import threading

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
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "uuvtwin.cli",
                "simulate",
                "--scenario",
                "spiral",
                "--duration",
                "60",
            ],
            stderr=slave,
            stdout=subprocess.PIPE,
            text=True,
            timeout=300,
        )
    finally:
        os.close(slave)
        reader.join(timeout=10)
        os.close(master)
    assert proc.returncode == 0
    screen = b"".join(chunks).decode(errors="replace")
    assert "s simulated" in screen and "spiral seed 1" in screen
    assert json.loads(proc.stdout)["sim_time_s"] == pytest.approx(60.0)
