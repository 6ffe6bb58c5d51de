"""docker-compose.yml and the Dockerfile, validated by docker compose itself (no engine runs)."""

import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent


def compose() -> list[str]:
    """``docker compose`` (the plugin) or Debian's ``docker-compose``; scripts/test installs
    the latter when neither is there."""
    if shutil.which("docker"):
        probe = subprocess.run(["docker", "compose", "version"], capture_output=True)
        if probe.returncode == 0:
            return ["docker", "compose"]
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    pytest.fail(
        "neither 'docker compose' nor 'docker-compose' is installed (scripts/test installs it)"
    )


def config(folder: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*compose(), "-f", str(folder / "docker-compose.yml"), "config"],
        capture_output=True,
        text=True,
        cwd=folder,
    )


def test_compose_file_is_valid_and_keeps_data_in_volumes() -> None:
    out = config(ROOT)
    assert out.returncode == 0, out.stderr
    resolved = yaml.safe_load(out.stdout)
    service = resolved["services"]["uuvtwin"]
    mounts = {
        str(v).split(":")[1] if isinstance(v, str) else v["target"] for v in service["volumes"]
    }
    assert {"/data", "/recordings"} <= mounts
    assert set(resolved["volumes"]) == {"data", "recordings"}
    # published on the host's loopback only
    port = service["ports"][0]
    published = port if isinstance(port, str) else f"{port.get('host_ip')}:{port['published']}"
    assert str(published).startswith("127.0.0.1:")


def test_compose_validation_can_fail(tmp_path: Path) -> None:
    broken = (
        (ROOT / "docker-compose.yml").read_text().replace("volumes:\n  data:", "volumez:\n  data:")
    )
    (tmp_path / "docker-compose.yml").write_text(broken)
    (tmp_path / "Dockerfile").write_text("FROM scratch\n")
    assert config(tmp_path).returncode != 0


def test_dockerfile_copies_what_exists_and_serves_the_app() -> None:
    text = (ROOT / "Dockerfile").read_text()
    for line in text.splitlines():
        if line.startswith("COPY") and "--from" not in line:
            for source in line.split()[1:-1]:
                assert (ROOT / source).exists(), f"Dockerfile copies missing {source}"
    assert '"serve"' in text and "/data" in text and "/recordings" in text
