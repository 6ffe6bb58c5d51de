"""``/api/campaigns``: docking campaigns started from the browser, run on the server.

A request names a preset and what the CLI's ``uuvtwin campaign`` takes (runs, seed start,
fixed settings, ``--vary``, ``--grid`` and ``--fault`` specs); it is checked whole before
anything starts (a 422 names the field), then flown by :mod:`uuvtwin.campaign.jobs` off the
event loop. The caller owns it: the owner token cancels, resumes and removes it, the share
token reads it, and a private campaign is invisible without one, as a session is.

A finished run opens as a replay: the run is flown again from its row's seed and settings as
a simulated session (the manager's create path, which records it), its recording takes the
campaign's access, its end event's summary is compared with the row's, and the recording
opens as a replay session (the manager's replay path).
"""

import asyncio
import contextlib
import json
import math
import time
from collections import OrderedDict
from typing import Annotated, Any, Literal

from fastapi import FastAPI, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, JSONResponse
from pydantic import BaseModel, ConfigDict, Field, JsonValue, StrictBool, ValidationError

from uuvtwin.api import errors
from uuvtwin.api.callers import Token, client_of
from uuvtwin.api.quotas import Limiter
from uuvtwin.campaign.jobs import RUNNING, Campaign, Campaigns, CampaignSettings
from uuvtwin.campaign.plan import Plan, parse_grid, parse_vary
from uuvtwin.campaign.report import REPORT
from uuvtwin.core.faults import parse_fault
from uuvtwin.core.scenarios.models import MAX_FAULTS
from uuvtwin.core.scenarios.presets import PRESETS
from uuvtwin.io.protocol import Created, CreateReplay, CreateSession
from uuvtwin.io.recording import Recording, is_complete
from uuvtwin.session.manager import Manager, grants, private_error
from uuvtwin.session.session import SessionError

MAX_SEED = 2**32 - 1
"""A session's seed at most: every run of a campaign must be one to open as a replay."""
REFLY_SPEED = 1000.0
"""Time factor a run is flown again at: past a request's 100x, no one watches it."""
POLL = 0.05
"""s between looks at a run being flown again."""
NOT_REPRODUCIBLE = ("wall_time_s", "real_time_factor")
"""Summary fields of the machine, not of the run."""
END_KINDS = ("docked", "missed", "finished")
ROW_FIELDS = (
    "docked",
    "outcome",
    "failure_cause",
    "terminal_radial_error_m",
    "terminal_heading_error_deg",
    "time_to_dock_s",
    "final_estimate_error_m",
    "sim_time_s",
    "run_wall_time_s",
)
CampaignId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$", description="a campaign's id")]
State = Literal["running", "cancelling", "finished", "cancelled", "interrupted", "failed"]


class CreateCampaign(BaseModel):
    """A campaign as ``uuvtwin campaign`` takes it, from a preset."""

    model_config = ConfigDict(extra="forbid")

    scenario: str = Field("docking", description="preset name (GET /api/scenarios)")
    runs: int = Field(ge=1, strict=True, description="runs per grid cell")
    seed_start: int = Field(1, ge=0, le=MAX_SEED, strict=True, description="the first seed")
    overrides: dict[str, JsonValue] = Field(
        default_factory=dict,
        max_length=64,
        description="fixed settings, as a session's (dotted path to value; --set)",
    )
    vary: list[Annotated[str, Field(max_length=200)]] = Field(
        default_factory=list, max_length=16, description="KEY=LO:HI, as --vary"
    )
    grid: list[Annotated[str, Field(max_length=2000)]] = Field(
        default_factory=list, max_length=8, description="KEY=V1,V2,..., as --grid"
    )
    faults: list[Annotated[str, Field(max_length=1000)]] = Field(
        default_factory=list,
        max_length=MAX_FAULTS,
        description="KIND[,key=value...] or JSON, as --fault",
    )
    name: str | None = Field(None, max_length=80, description="shown in the list")
    public: StrictBool = Field(False, description="anyone may read it and replay its runs")


class CampaignProgress(BaseModel):
    done: int = Field(description="runs finished")
    total: int = Field(description="runs planned")
    docked: int = Field(description="runs docked so far")
    errors: int = Field(description="runs that raised (failures named by their exception)")
    elapsed_s: float = Field(description="s flown, over every flight of it")
    runs_per_min: float | None = Field(description="this flight's rate; null before a run ends")
    eta_s: float | None = Field(description="s left at that rate; null when not flying")


class CampaignInfo(BaseModel):
    id: str
    name: str
    scenario: str = Field(description="the preset it starts from")
    public: bool
    state: State = Field(
        description="running, cancelling (stops at the next run that ends), finished, "
        "cancelled, interrupted (by a restart: resumable), failed (error says why)"
    )
    created: float = Field(description="s since the Unix epoch")
    finished: float | None = Field(description="when the last flight stopped")
    error: str | None
    report: bool = Field(description="report.html is made (GET .../report)")
    progress: CampaignProgress
    spec: dict[str, JsonValue] = Field(description="what it was started with")
    summary: dict[str, JsonValue] | None = Field(
        description="summary.json (as uuvtwin campaign writes it) once a flight has ended"
    )


class CampaignStarted(BaseModel):
    """The tokens are shown once: the server keeps only their hashes."""

    campaign: CampaignInfo
    owner_token: str = Field(description="cancels, resumes and removes it; send as Bearer")
    share_token: str = Field(description="reads it and replays its runs")


class CampaignRun(BaseModel):
    seed: int
    settings: dict[str, JsonValue] = Field(description="its varied and grid settings")
    docked: bool | None
    outcome: str | None = Field(description="the core's one word: docked, missed_funnel, ...")
    failure_cause: str | None
    terminal_radial_error_m: float | None
    terminal_heading_error_deg: float | None
    time_to_dock_s: float | None
    final_estimate_error_m: float | None
    sim_time_s: float | None
    run_wall_time_s: float | None
    replay: str | None = Field(description="the recording it was flown again into, if it was")


class RunReplay(Created):
    """A replay session of a campaign's run (its tokens are the caller's)."""

    recording: str = Field(description="the run flown again, with the campaign's access")
    reproduced: bool = Field(
        description="the recording's summary equals the row's, bit for bit (but the wall "
        "time and real-time factor, which are the machine's)"
    )
    differences: list[str] = Field(description="the summary fields that differ (if any)")


def finite(value: Any) -> Any:
    """JSON without NaN or infinities (a diverged run's errors): null instead."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite(v) for v in value]
    return value


def invalid(field: str, exc: Exception) -> SessionError:
    """A 422 naming the field, in the API's words (the CLI's say --vary, --grid)."""
    if isinstance(exc, ValidationError):
        first = exc.errors()[0]
        text = f"{'.'.join(str(p) for p in first['loc'])}: {first['msg']}"
    else:
        text = str(exc).replace("--", "")
    return SessionError("invalid", text if text.startswith(field) else f"{field}: {text}", 422)


def plan_of(req: CreateCampaign, manager: Manager, cap: int) -> tuple[Plan, dict[str, JsonValue]]:
    """The plan, and the overrides of its base scenario; a 422 naming the field. Each grid
    cell at each end of every varied range is validated, held to the server's duration
    limit and may not change the seabed (a seabed is a name in the operator's folder, given
    once in overrides)."""
    if req.scenario not in PRESETS:
        raise SessionError(
            "invalid", f"scenario: no preset {req.scenario!r}; presets: {sorted(PRESETS)}", 422
        )
    try:
        vary = parse_vary(req.vary)
    except ValueError as exc:
        raise invalid("vary", exc) from None
    try:
        grid = parse_grid(req.grid)
    except ValueError as exc:
        raise invalid("grid", exc) from None
    cells = math.prod(len(values) for values in grid.values())  # before the cells are made
    total = req.runs * cells
    if total > cap:
        per = f" x {cells} grid cells = {total}" if cells > 1 else ""
        raise SessionError(
            "invalid",
            f"runs: {req.runs}{per} runs is over this server's cap of {cap} runs a campaign",
            422,
        )
    if req.seed_start + total - 1 > MAX_SEED:
        raise SessionError(
            "invalid", f"seed_start: the last run's seed would be over {MAX_SEED}", 422
        )
    faults = []
    for i, spec in enumerate(req.faults):
        try:
            faults.append(parse_fault(spec))
        except ValueError as exc:
            raise invalid(f"faults[{i}]", exc) from None
    overrides = dict(req.overrides)
    try:
        base = manager.scenario(CreateSession(scenario=req.scenario, overrides=overrides))
    except ValueError as exc:
        raise invalid("overrides", exc) from None
    if faults:
        overrides["faults"] = [f.model_dump(mode="json") for f in [*base.faults, *faults]]
        try:
            base = manager.scenario(CreateSession(scenario=req.scenario, overrides=overrides))
        except ValueError as exc:
            raise invalid("faults", ValueError(str(exc).removeprefix("overrides: "))) from None
    try:
        plan = Plan(base.model_dump(mode="json"), req.runs, req.seed_start, vary, grid)
    except ValueError as exc:
        raise invalid("grid", exc) from None
    which = "vary" if not grid else "grid" if not vary else "vary/grid"
    limit = manager.settings.max_duration
    try:
        for scenario in plan.extremes():
            if scenario.environment.seabed != base.environment.seabed:
                raise SessionError(
                    "invalid",
                    f"{which}: environment.seabed is set once, in overrides (a seabed's name: "
                    "GET /api/seabeds)",
                    422,
                )
            if scenario.duration > limit:
                raise SessionError(
                    "invalid",
                    f"{which}: duration: {scenario.duration:g} s is longer than this server's "
                    f"limit of {limit:g} s",
                    422,
                )
    except ValueError as exc:
        raise invalid(which, exc) from None
    return plan, overrides


def differences(row: dict[str, Any], flown: dict[str, Any]) -> list[str]:
    """The summary fields in which a run flown again differs from its row (JSON text: a
    float's repr is its bits)."""
    keys = (set(row) | set(flown)) - set(NOT_REPRODUCIBLE)
    return sorted(
        k
        for k in keys
        if json.dumps(row.get(k), sort_keys=True) != json.dumps(flown.get(k), sort_keys=True)
    )


def end_summary(recording: Recording) -> dict[str, Any]:
    """The summary a recorded run's end event carries."""
    ends = [e for e in recording.events() if e.kind in END_KINDS]
    return dict(ends[-1].data) if ends else {}


def add_campaign_routes(
    app: FastAPI, manager: Manager, limiter: Limiter, settings: CampaignSettings
) -> Campaigns:
    """The campaign routes on the app; the campaigns, for the app's start and stop."""
    campaigns = Campaigns(manager.settings.data, settings)
    reflying: OrderedDict[tuple[str, int], asyncio.Lock] = OrderedDict()
    E = errors.responses

    def info(c: Campaign) -> CampaignInfo:
        return CampaignInfo.model_validate(
            finite(
                {
                    "id": c.id,
                    "name": c.name,
                    "scenario": c.scenario,
                    "public": c.public,
                    "state": c.state,
                    "created": c.created,
                    "finished": c.finished,
                    "error": c.error,
                    "report": c.report,
                    "progress": c.progress(time.time()),
                    "spec": c.spec,
                    "summary": campaigns.summary(c),
                }
            )
        )

    def visible(id: str, token: str | None) -> Campaign:
        c = campaigns.items.get(id)
        if c is None:
            raise SessionError("not_found", f"no campaign {id!r}", 404)
        if grants(c, token) is None:
            raise private_error(f"campaign {id}", token)
        return c

    def owned(id: str, token: str | None) -> Campaign:
        c = visible(id, token)
        if not token:
            raise SessionError("unauthorized", "this needs the campaign's owner token", 401)
        if grants(c, token) != "owner":
            raise SessionError("forbidden", "only the campaign's owner may do this", 403)
        return c

    def room() -> None:
        """One campaign at a time (by default): a second waits for the first."""
        running = campaigns.running()
        if len(running) >= settings.at_once:
            first = running[0]
            eta = first.progress(time.time())["eta_s"]
            raise SessionError(
                "busy",
                f"campaign {first.id} is running ({first.done} of {first.total} runs): this "
                f"server runs {settings.at_once} at a time; retry when it has finished",
                429,
                retry_after=max(5.0, eta or 60.0),
            )

    @app.get("/api/campaigns", tags=["campaigns"], responses=E(401))
    async def list_campaigns(token: Token) -> list[CampaignInfo]:
        """The public campaigns, and those the Bearer token opens."""
        shown = [c for c in campaigns.items.values() if grants(c, token) is not None]
        return [info(c) for c in sorted(shown, key=lambda c: c.created)]

    @app.post(
        "/api/campaigns",
        status_code=202,
        tags=["campaigns"],
        responses=E(413, 422, 429, 507),
    )
    async def start_campaign(request: Request, req: CreateCampaign) -> CampaignStarted:
        """Check the campaign whole, then start it (202: GET it for its progress)."""
        plan, overrides = await asyncio.to_thread(plan_of, req, manager, settings.max_runs)
        room()  # no await from here to its registration: two requests cannot both pass
        if len(campaigns.items) >= settings.kept:
            raise SessionError(
                "too_many_campaigns",
                f"the server holds {len(campaigns.items)} campaigns, the most it allows: "
                "delete one of yours first",
                429,
            )
        manager.check_disk("start a campaign", 0)
        limiter.take("campaign", client_of(request))
        spec = req.model_dump(mode="json", exclude={"name", "public"})
        name = req.name or f"{req.scenario} x {plan.total}"
        c, owner, share = campaigns.create(
            plan,
            name=name,
            scenario=req.scenario,
            public=req.public,
            spec=spec,
            overrides=overrides,
        )
        return CampaignStarted(campaign=info(c), owner_token=owner, share_token=share)

    @app.get("/api/campaigns/{id}", tags=["campaigns"], responses=E(401, 403, 404, 422))
    async def get_campaign(id: CampaignId, token: Token) -> CampaignInfo:
        """Its progress, then (once a flight has ended) its summary."""
        return info(visible(id, token))

    @app.delete(
        "/api/campaigns/{id}",
        status_code=204,
        tags=["campaigns"],
        responses={**E(401, 403, 404, 409, 422), 202: {"model": CampaignInfo}},
    )
    async def delete_campaign(id: CampaignId, token: Token) -> Response:
        """A running campaign is cancelled (202): it stops at the next run that ends and keeps
        what finished. A stopped one is removed (204), with the recordings its runs were
        flown again into that no session plays."""
        c = owned(id, token)
        if c.state in RUNNING:
            if c.state == "running":
                campaigns.cancel(c)
            return JSONResponse(info(c).model_dump(mode="json"), status_code=202)
        if campaigns.flying(c):
            raise SessionError("stopping", f"campaign {id} is still stopping: retry in a moment")
        for replay in c.replays.values():
            with contextlib.suppress(SessionError):  # a replay session still plays it
                manager.delete_recording(replay["recording"], token)
        await asyncio.to_thread(campaigns.remove, c)
        return Response(status_code=204)

    @app.post(
        "/api/campaigns/{id}/resume",
        status_code=202,
        tags=["campaigns"],
        responses=E(401, 403, 404, 409, 422, 429),
    )
    async def resume_campaign(id: CampaignId, token: Token) -> CampaignInfo:
        """Fly the runs a cancelled, interrupted or failed campaign lacks."""
        c = owned(id, token)
        if c.state in RUNNING or c.state == "finished" or campaigns.flying(c):
            raise SessionError(
                "not_resumable",
                f"campaign {id} is {c.state}: only a cancelled, interrupted or failed one resumes",
            )
        room()
        manager.check_disk("resume a campaign", 0)
        campaigns.resume(c)
        return info(c)

    @app.get("/api/campaigns/{id}/runs", tags=["campaigns"], responses=E(401, 403, 404, 422))
    async def campaign_runs(id: CampaignId, token: Token) -> list[CampaignRun]:
        """Every finished run's row (runs.parquet's, or the parts' while it flies)."""
        c = visible(id, token)
        rows = await asyncio.to_thread(campaigns.rows, c)
        return [
            CampaignRun.model_validate(
                finite(
                    {
                        "seed": r["seed"],
                        "settings": {k: r.get(k) for k in c.keys},
                        **{k: r.get(k) for k in ROW_FIELDS},
                        "replay": c.replays.get(str(r["seed"]), {}).get("recording"),
                    }
                )
            )
            for r in rows
        ]

    @app.get(
        "/api/campaigns/{id}/report",
        tags=["campaigns"],
        responses={**E(401, 403, 404, 422), 200: {"content": {"text/html": {}}}},
        response_class=FileResponse,
    )
    async def campaign_report(id: CampaignId, token: Token) -> Response:
        """report.html (``uuvtwin report``), made when the campaign finishes."""
        c = visible(id, token)
        path = campaigns.path(c, REPORT)
        if not c.report or not path.is_file():
            raise SessionError(
                "not_found", f"campaign {id} has no report (made once it finishes)", 404
            )
        return FileResponse(path, media_type="text/html")

    @app.post(
        "/api/campaigns/{id}/runs/{seed}/session",
        status_code=201,
        tags=["campaigns"],
        responses=E(401, 403, 404, 409, 422, 429, 507),
    )
    async def replay_run(
        request: Request,
        id: CampaignId,
        seed: Annotated[int, PathParam(ge=0, le=MAX_SEED)],
        token: Token,
        req: CreateReplay | None = None,
    ) -> RunReplay:
        """A replay session of a finished run: flown again from its row's seed and settings
        into a recording (the first time), which is checked against the row's summary."""
        c = visible(id, token)
        row = next(
            (r for r in await asyncio.to_thread(campaigns.rows, c) if r["seed"] == seed), None
        )
        if row is None:
            raise SessionError(
                "not_found", f"campaign {id} has no finished run of seed {seed}", 404
            )
        if row["summary"] is None:
            raise SessionError(
                "run_failed",
                f"run {seed} raised ({row['failure_cause']}): it has nothing to replay",
            )
        req = req or CreateReplay()
        limiter.take("create", client_of(request))
        lock = reflying.setdefault((id, seed), asyncio.Lock())
        async with lock:
            flown = c.replays.get(str(seed))
            if flown is None or manager.store.recording(flown["recording"]) is None:
                flown = await refly(
                    c, seed, {k: row.get(k) for k in c.keys}, json.loads(row["summary"])
                )
        while len(reflying) > 4 * settings.max_runs:
            reflying.popitem(last=False)
        name = req.name or f"{c.name}: seed {seed}"[:80]
        session, owner, share = await manager.create_replay(
            flown["recording"], CreateReplay(name=name, public=req.public), token
        )
        return RunReplay.model_validate(
            {
                "session": session.info(),
                "owner_token": owner,
                "share_token": share,
                "share_url": f"/s/{share}",
                **flown,
            }
        )

    async def refly(
        c: Campaign, seed: int, settings_: dict[str, Any], summary: dict[str, Any]
    ) -> dict[str, Any]:
        """Fly the run again as a private simulated session, as fast as it flies; keep its
        recording with the campaign's access and say whether it matches the row."""
        req = CreateSession(
            scenario=c.scenario,
            seed=seed,
            overrides={**c.overrides, **settings_},
            name=f"{c.name}: seed {seed}"[:80],
        )
        session, _, _ = await manager.create(req)
        session.clock.speed = REFLY_SPEED
        session.clock.anchor(session.source.t)
        path = manager.settings.recordings / (session.recording or "")

        def ended() -> bool:
            # the source ends in the session's worker thread before the session has written
            # the last batch: the run is whole once its recording is closed
            return session.failed is not None or (session.source.finished and is_complete(path))

        try:
            while not ended():
                await asyncio.sleep(POLL)
        except BaseException:
            await manager.delete(session)  # the caller went: nothing stays
            raise
        failed, outcome, name = session.failed, session.source.outcome, session.recording
        # stopped, its recording closed; kept unless the flight failed
        await manager.delete(session, keep_recordings=failed is None)
        if failed is not None or name is None:
            raise SessionError("refly_failed", f"run {seed} failed when flown again: {failed}", 500)
        described = await asyncio.to_thread(manager._describe, path)  # closed: whole now
        manager.store.update_recording(
            name,
            **described,
            public=c.public,
            owner_hash=c.owner_hash,
            share_hash=c.share_hash,
            title=f"{c.name}: seed {seed}",
            source="campaign",
            outcome=outcome,
        )

        def check() -> list[str]:
            with Recording(path) as recording:
                return differences(summary, end_summary(recording))

        different = await asyncio.to_thread(check)
        flown = {"recording": name, "reproduced": not different, "differences": different}
        await asyncio.to_thread(campaigns.replayed, c, seed, flown)
        return flown

    return campaigns
