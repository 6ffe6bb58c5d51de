"""A caller's address, for its quotas, is the connection's unless the operator names a proxy:
uvicorn by itself trusts X-Forwarded-For from 127.0.0.1, so every local caller could name any
address and take a fresh quota each time. With ``--trusted-proxy`` the proxy's header names its
clients, each with its own quota."""

from pathlib import Path

from live_server import Server

DOCKING = {"scenario": "docking", "seed": 1}


def created(s: Server, forwarded: str | None = None) -> int:
    headers = {} if forwarded is None else {"X-Forwarded-For": forwarded}
    status, _ = s.request("POST", "/api/sessions", DOCKING, headers=headers)
    return status


def test_a_caller_cannot_name_its_address(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--quota", "create=1/600")
    try:
        assert created(s) == 201
        assert created(s) == 429
        assert created(s, "10.0.0.1") == 429
        assert created(s, "10.0.0.2, 10.0.0.3") == 429
    finally:
        s.stop()


def test_a_trusted_proxy_names_its_clients(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--quota", "create=1/600", "--trusted-proxy", "127.0.0.1")
    try:
        assert created(s, "10.0.0.1") == 201
        assert created(s, "10.0.0.1") == 429
        assert created(s, "10.0.0.2") == 201
        # the proxy appends the address it saw to what the client sent: that one counts
        assert created(s, "10.0.0.9, 10.0.0.2") == 429
        assert created(s) == 201  # the proxy's own requests: its address
    finally:
        s.stop()
