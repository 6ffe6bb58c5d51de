"""An adversarial suite against a real server: generated requests, and bodies that reach the
simulation (overrides of any setting, with any JSON value), never give a 5xx, and the
server's resident memory stays under :data:`RSS_BOUND` while they run.

schemathesis generates requests for every route from the OpenAPI spec; the overrides come
from the project's own strategy, which knows the scenario's every setting by its dotted path:
any JSON value at any of them, or the preset's own numbers scaled (which mostly pass
validation and start a flight).
"""

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from live_server import Server
from uuvtwin.core.scenarios.presets import preset

RSS_BOUND = 1536 * 2**20
"""bytes: the server's resident memory with the compiled kernels, two running flights and
every generated request (about 600 MB is usual)."""


def leaves(node: Any, prefix: str = "") -> Iterator[str]:
    """The dotted path of every setting of a scenario."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from leaves(value, f"{prefix}{key}.")
    else:
        yield prefix[:-1]


PATHS = sorted(leaves(preset("docking").model_dump(mode="json")))
SPECIAL = (0, -1, 1e308, -1e308, math.inf, -math.inf, 1e-300, 2**63, -(2**63), "", "x" * 300)
values = st.recursive(
    st.one_of(
        st.sampled_from(SPECIAL),
        st.floats(allow_nan=False, width=64),
        st.integers(min_value=-(2**70), max_value=2**70),
        st.text(max_size=12),
        st.booleans(),
        st.none(),
    ),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)
arbitrary = st.dictionaries(st.sampled_from(PATHS) | st.text(max_size=20), values, max_size=4)


def setting(path: str) -> Any:
    node: Any = preset("docking").model_dump(mode="json")
    for key in path.split("."):
        node = node[key]
    return node


NUMBERS = {
    p: v for p in PATHS if isinstance(v := setting(p), int | float) and not isinstance(v, bool)
}
FACTORS = (0.0, -1.0, 0.5, 2.0, 10.0, 1e3)
# the preset's own numbers scaled: most of these pass validation and reach the simulation
nearby = st.dictionaries(
    st.sampled_from(sorted(NUMBERS)), st.sampled_from(FACTORS), min_size=1, max_size=3
).map(lambda scaled: {p: NUMBERS[p] * f for p, f in scaled.items()})
overrides = arbitrary | nearby


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Any:
    s = Server(
        tmp_path_factory.mktemp("adversarial"),
        "--no-demo",
        "--max-running",
        "2",
        "--max-sessions",
        "8",
        "--max-duration",
        "1500",
    )
    yield s
    s.stop()


PEAK = [0]
"""bytes: the largest resident memory seen, said at the end."""
CREATED = [0]
"""generated scenarios that passed validation and started"""


def rss(server: Server) -> int:
    now = int(psutil.Process(server.process.pid).memory_info().rss)
    PEAK[0] = max(PEAK[0], now)
    return now


@given(changes=overrides, seed=st.integers(min_value=-1, max_value=2**33))
@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
def test_any_override_gives_a_clear_answer_never_a_5xx(
    server: Server, changes: dict[str, Any], seed: int
) -> None:
    raw = json.dumps({"scenario": "docking", "seed": seed, "overrides": changes}).encode()
    status, answer = server.request(
        "POST", "/api/sessions", headers={"Content-Type": "application/json"}, raw=raw
    )
    assert status < 500, (changes, answer)
    assert status in (201, 422, 429), (status, answer)
    if status == 201:
        CREATED[0] += 1
        path = f"/api/sessions/{answer['session']['id']}"
        assert server.request("DELETE", path, token=answer["owner_token"])[0] == 204
    else:
        assert set(answer) == {"error", "detail"} and answer["detail"], answer
    assert rss(server) < RSS_BOUND


def test_generated_requests_never_5xx(server: Server) -> None:
    # every operation of the server's own spec, as one strategy (schemathesis' pytest
    # fixture loader does not run on pytest 9)
    schema = schemathesis.openapi.from_url(f"{server.base}/openapi.json")

    @given(case=schema.as_strategy())
    @settings(
        max_examples=300,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )
    def attack(case: schemathesis.Case) -> None:
        response = case.call()
        assert response.status_code < 500, (case.method, case.path, response.text[:300])
        assert rss(server) < RSS_BOUND

    attack()


def test_the_server_still_serves_after_the_attack(server: Server, tmp_path: Path) -> None:
    assert server.get("/api/health")["status"] in ("ok", "degraded")
    assert server.get("/api/scenarios/docking")["name"] == "docking"
    assert isinstance(server.get("/api/sessions"), list)
    # the generated sessions may still hold the two running slots: then the answer is the
    # limit, named, not an error
    status, answer = server.request("POST", "/api/sessions", {"scenario": "docking", "seed": 1})
    if status == 429:
        assert answer["error"] == "too_many_sessions" and "running" in answer["detail"]
    else:
        assert status == 201 and answer["session"]["state"] in ("starting", "running")
    assert rss(server) < RSS_BOUND
    print(
        f"{CREATED[0]} generated scenarios started; peak RSS {PEAK[0] / 2**20:.0f} MiB "
        f"(bound {RSS_BOUND / 2**20:.0f} MiB)"
    )
