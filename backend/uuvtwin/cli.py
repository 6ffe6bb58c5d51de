"""Command line: ``uuvtwin serve`` runs the twin as a service; ``uuvtwin simulate`` runs a
scenario headless; ``uuvtwin scenario show NAME`` prints a preset; ``uuvtwin protocol
export`` writes the protocol's JSON Schema and TypeScript types."""

import argparse
import contextlib
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ValidationError

from uuvtwin.campaign.commands import add_campaign_commands, add_fault_option
from uuvtwin.core.faults import parse_fault
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.presets import PRESETS, apply_overrides, preset
from uuvtwin.core.scenarios.run import RunResult, simulate
from uuvtwin.imports.cli import add_import_command
from uuvtwin.live.formats import FORMATS
from uuvtwin.view.command import add_view_command
from uuvtwin.warm import add_warm_command, report_compiles

if TYPE_CHECKING:
    from uuvtwin.api.quotas import Quota
    from uuvtwin.live.links import LinkSpec


def _load_scenario(args: argparse.Namespace) -> Scenario:
    if args.scenario_file:
        path = Path(args.scenario_file)
        try:
            scenario = Scenario.model_validate_json(path.read_text())
        except OSError as exc:
            raise ValueError(f"cannot read scenario file {path}: {exc.strerror}") from exc
    else:
        scenario = preset(args.scenario)
    scenario = apply_overrides(scenario, args.set or [])
    if args.fault:
        faults = [*scenario.faults, *(parse_fault(spec) for spec in args.fault)]
        scenario = Scenario.model_validate({**scenario.model_dump(), "faults": faults})
    if args.duration is not None:
        scenario = scenario.model_copy(update={"duration": args.duration})
        scenario = Scenario.model_validate(scenario.model_dump())
    return scenario


def _run_with_progress(scenario: Scenario, seed: int) -> RunResult:
    if not sys.stderr.isatty():
        return simulate(scenario, seed)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
        TimeRemainingColumn(),
    )
    # The bar goes to stderr, so stdout stays the JSON summary alone.
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(f"{scenario.name} seed {seed}", total=scenario.duration)
        return simulate(scenario, seed, progress=lambda t, _: bar.update(task, completed=t))


def cmd_simulate(args: argparse.Namespace) -> int:
    report_compiles()
    scenario = _load_scenario(args)
    result = _run_with_progress(scenario, args.seed)
    text = json.dumps(result.summary, indent=2)
    if args.summary:
        Path(args.summary).write_text(text + "\n")
    if args.trace:
        result.trace.save(args.trace)
    print(text)
    return 0


def cmd_scenario_show(args: argparse.Namespace) -> int:
    print(preset(args.name).model_dump_json(indent=2))
    return 0


REPO = Path(__file__).resolve().parents[2]
"""The repository root (backend/uuvtwin/cli.py is two folders down)."""


def _links(args: argparse.Namespace) -> tuple["LinkSpec", ...]:
    """``--link NAME=URL`` and the ``[links]`` table of ``--config`` (NAME = "URL")."""
    import tomllib

    from uuvtwin.live.links import parse, parse_declaration

    specs = [parse_declaration(text) for text in args.link or ()]
    if args.config:
        try:
            config = tomllib.loads(Path(args.config).read_text())
        except OSError as exc:
            raise ValueError(f"cannot read {args.config}: {exc.strerror}") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{args.config}: {exc}") from exc
        table = config.get("links", {})
        if not isinstance(table, dict) or not all(isinstance(u, str) for u in table.values()):
            raise ValueError(f'{args.config}: [links] takes NAME = "URL" lines')
        specs += [parse(name, url) for name, url in table.items()]
    names = [s.name for s in specs]
    if len(set(names)) < len(names):
        raise ValueError(f"links: each needs its own name (got {', '.join(names)})")
    return tuple(specs)


def _controls(args: argparse.Namespace) -> tuple[tuple[str, str], ...]:
    """``--control NAME=URL``: the operator's control channels, checked before the server
    starts; ``--publish URL`` joins every simulated session's destinations."""
    from uuvtwin.session import publish
    from uuvtwin.session.control_links import parse_listen

    for url in args.publish or ():
        publish.destination(url, operator=True).sock.close()  # ValueError naming the fault
        publish.OPERATOR.append(url)
    out = []
    for text in args.control or ():
        name, sep, url = text.partition("=")
        if not sep or not name:
            raise ValueError(f"--control {text!r}: write NAME=URL")
        parse_listen(url, operator=True)
        out.append((name, url))
    return tuple(out)


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from uuvtwin.api.app import create_app
    from uuvtwin.api.connections import BoundedWebSocketProtocol, TimedH11Protocol
    from uuvtwin.campaign.jobs import CampaignSettings, default_workers
    from uuvtwin.logs import configure_logging
    from uuvtwin.session.manager import Settings

    configure_logging()
    descriptors = _raise_descriptor_limit()
    # the defaults keep everything in the repository's recordings/ folder
    data = Path(args.data) if args.data else REPO / "recordings"
    if args.recordings:
        recordings = Path(args.recordings)
    else:
        recordings = data / "recordings" if args.data else data
    settings = Settings(
        data=data,
        recordings=recordings,
        frame_rate=args.frame_rate,
        demo=not args.no_demo,
        max_upload=args.max_upload_mib * 2**20,
        max_running=args.max_running,
        max_sessions=args.max_sessions,
        max_duration=args.max_duration,
        disk_budget=int(args.disk_budget_gib * 2**30),
        min_free=args.min_free_mib * 2**20,
        seabeds=Path(args.seabeds) if args.seabeds else None,
        links=_links(args),
        controls=_controls(args),
    )
    frontend = Path(args.frontend) if args.frontend else None
    quotas = dict(_quota(q) for q in args.quota or ())
    hosts = (*(args.allow_host or ()), args.host)
    campaigns = CampaignSettings(
        max_runs=args.campaign_runs,
        workers=default_workers() if args.campaign_workers is None else args.campaign_workers,
        at_once=args.max_campaigns,
    )
    app = create_app(
        settings,
        frontend=frontend,
        origins=tuple(args.allow_origin or ()),
        hosts=hosts,
        quotas=quotas,
        campaign_settings=campaigns,
    )
    uvicorn.run(
        app,
        host=args.host,
        port=args.port,
        log_config=None,
        http=TimedH11Protocol,
        ws=BoundedWebSocketProtocol,
        ws_ping_interval=20.0,
        ws_max_size=64 * 1024,  # a client's messages are a few hundred bytes
        limit_concurrency=_connection_limit(args.max_connections, descriptors, args.max_sessions),
        timeout_keep_alive=5,
        # uvicorn trusts X-Forwarded-For from 127.0.0.1 unless told: every local caller could
        # name its own address then
        proxy_headers=bool(args.trusted_proxy),
        forwarded_allow_ips=args.trusted_proxy or [],
    )
    return 0


def _quota(text: str) -> tuple[str, "Quota"]:
    from uuvtwin.api.quotas import Quota

    name, sep, value = text.partition("=")
    if not sep:
        raise ValueError(f"--quota {text!r}: expected NAME=COUNT/SECONDS, e.g. create=30/60")
    return name, Quota.parse(value)


def _raise_descriptor_limit() -> int:
    """Every connection is a descriptor: take the hard limit, so a flood of connections
    meets --max-connections before the process runs out. The descriptors it may open."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    return 2**31 if hard == resource.RLIM_INFINITY else hard


def _connection_limit(wanted: int, descriptors: int, sessions: int) -> int:
    """--max-connections, lowered to leave descriptors for every session's recording and
    the server's own files (128) when the process may not open that many."""
    room = max(1, descriptors - sessions - 128)
    if wanted > room:
        logging.getLogger("uuvtwin").warning(
            "--max-connections lowered to what the descriptor limit leaves",
            extra={"max_connections": room, "descriptors": descriptors},
        )
    return min(wanted, room)


def cmd_emit(args: argparse.Namespace) -> int:
    from uuvtwin.live.emit import main as emit

    with contextlib.ExitStack() as stack:
        log = stack.enter_context(open(args.log, "w")) if args.log else None
        return emit(
            preset(args.scenario),
            args.seed,
            args.format,
            args.to,
            args.speed,
            duration=args.duration,
            log=log,
        )


def cmd_protocol_export(args: argparse.Namespace) -> int:
    from uuvtwin.io.schema_export import export

    for path in export(Path(args.root)):
        print(path)
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="uuvtwin", description=__doc__)
    sub = top.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run a scenario headless and print a JSON summary")
    sim.add_argument("--scenario", choices=sorted(PRESETS), default="docking")
    sim.add_argument("--seed", type=int, default=1)
    sim.add_argument("--duration", type=float, help="simulated seconds (overrides the preset)")
    sim.add_argument("--summary", metavar="FILE", help="also write the summary JSON here")
    sim.add_argument("--trace", metavar="FILE.npz", help="write t, eta, nu, u, desired here")
    sim.add_argument("--scenario-file", metavar="FILE.json", help="a full scenario JSON")
    sim.add_argument(
        "--set",
        action="append",
        metavar="dotted.path=VALUE",
        help="override one setting, e.g. environment.current.speed_max=0.1 (repeatable)",
    )
    add_fault_option(sim)
    sim.set_defaults(func=cmd_simulate)
    add_warm_command(sub)

    scen = sub.add_parser("scenario", help="inspect the presets")
    scen_sub = scen.add_subparsers(dest="action", required=True)
    show = scen_sub.add_parser("show", help="print a preset's full JSON (every setting)")
    show.add_argument("name", choices=sorted(PRESETS))
    show.set_defaults(func=cmd_scenario_show)
    serve = sub.add_parser("serve", help="run the twin: API, WebSocket stream, front end")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (loopback)")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument(
        "--data",
        help="folder of the SQLite store and of its recordings/ (default: the repository's "
        "recordings/, which then holds both)",
    )
    serve.add_argument("--recordings", help="folder of the MCAP recordings")
    serve.add_argument(
        "--frontend",
        default=str(REPO / "frontend" / "dist"),
        help="built front end to serve (frontend/dist)",
    )
    serve.add_argument("--frame-rate", type=float, default=20.0, help="Hz, clients' stream")
    serve.add_argument("--max-upload-mib", type=int, default=2048, help="largest upload, MiB")
    serve.add_argument(
        "--allow-origin", action="append", help="another page origin allowed to open streams"
    )
    serve.add_argument(
        "--max-running", type=int, default=16, help="simulated sessions running at once"
    )
    serve.add_argument("--no-demo", action="store_true", help="no demo session on first start")
    serve.add_argument(
        "--link",
        action="append",
        metavar="NAME=URL",
        help="a telemetry link, a live session from the start (repeatable), e.g. "
        "rov=serial:///dev/ttyUSB0?baud=115200&format=mavlink",
    )
    serve.add_argument(
        "--config", metavar="FILE.toml", help='links in a TOML file: [links] NAME = "URL"'
    )
    serve.add_argument(
        "--control",
        action="append",
        metavar="NAME=URL",
        help="a control channel for externally controlled sessions, the controller's owner "
        "token naming the session (repeatable): serial:///dev/ttyUSB0?baud=115200, "
        "tcp://HOST:PORT or udp://HOST:PORT on any address",
    )
    serve.add_argument(
        "--publish",
        action="append",
        metavar="URL",
        help="every simulated session's sensors also go here (repeatable), e.g. "
        "udp://224.0.1.1:8080?only=ins&iface=127.0.0.1",
    )
    serve.add_argument(
        "--allow-host",
        action="append",
        help="another name the server is reached by (the Host header; loopback names and "
        "--host are allowed already); needed behind a proxy or with --host 0.0.0.0",
    )
    serve.add_argument(
        "--trusted-proxy",
        action="append",
        metavar="ADDRESS",
        help="a reverse proxy's address (repeatable; an IP or a network, e.g. 127.0.0.1): "
        "its X-Forwarded-For names the client, for the quotas and the logs. Without it the "
        "header is ignored: a caller could name any address and dodge its quotas",
    )
    serve.add_argument(
        "--seabeds", metavar="DIR", help="folder of heightmaps scenarios may name (by file name)"
    )
    serve.add_argument(
        "--quota",
        action="append",
        metavar="NAME=COUNT/SECONDS",
        help="a quota per client address: create (sessions and replays, default 30/60), "
        "upload (10/600), upload_bytes (2147483648/3600), campaign (10/3600); see "
        "docs/security.md",
    )
    serve.add_argument("--max-sessions", type=int, default=64, help="sessions of any kind held")
    serve.add_argument(
        "--max-duration", type=float, default=3600.0, help="s, longest simulated run asked for"
    )
    serve.add_argument(
        "--disk-budget-gib", type=float, default=20.0, help="GiB the recordings may take"
    )
    serve.add_argument(
        "--min-free-mib", type=int, default=256, help="MiB of disk kept free (writes refused)"
    )
    serve.add_argument(
        "--max-connections", type=int, default=1000, help="open connections (503 past it)"
    )
    serve.add_argument(
        "--campaign-runs", type=int, default=200, help="runs a campaign from the API may plan"
    )
    serve.add_argument(
        "--campaign-workers",
        type=int,
        help="worker processes of a campaign's local Dask cluster (default: the cores but one)",
    )
    serve.add_argument(
        "--max-campaigns", type=int, default=1, help="campaigns from the API running at once"
    )
    serve.set_defaults(func=cmd_serve)

    em = sub.add_parser(
        "emit", help="fly a simulated vehicle and speak its sensors in a real format to a link"
    )
    em.add_argument("--scenario", choices=sorted(PRESETS), default="docking")
    em.add_argument("--seed", type=int, default=1)
    em.add_argument("--format", required=True, choices=sorted(FORMATS))
    em.add_argument(
        "--to",
        required=True,
        metavar="URL",
        help="a pty or serial path, tcp://HOST:PORT, tcp-listen://HOST:PORT or udp://HOST:PORT",
    )
    em.add_argument("--speed", type=float, default=1.0, help="time factor (10: ten times faster)")
    em.add_argument("--duration", type=float, help="s of the flight to send (default: all)")
    em.add_argument("--log", metavar="FILE.jsonl", help="a JSON line per report sent")
    em.set_defaults(func=cmd_emit)

    proto = sub.add_parser("protocol", help="the wire protocol")
    proto_sub = proto.add_subparsers(dest="action", required=True)
    export = proto_sub.add_parser("export", help="write protocol/schema/*.json and protocol.ts")
    export.add_argument("--root", default=str(REPO), help="repository root")
    export.set_defaults(func=cmd_protocol_export)
    add_campaign_commands(sub)
    add_view_command(sub)
    add_import_command(sub)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ValidationError as exc:
        print(f"error: invalid scenario:\n{exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
