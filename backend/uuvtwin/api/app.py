"""The HTTP and WebSocket API (protocol/README.md), and the built front end."""

import asyncio
import contextlib
import json
import logging
import math
import os
from collections.abc import AsyncIterator, Coroutine, Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import (
    Depends,
    FastAPI,
    Query,
    Request,
    Response,
    UploadFile,
    WebSocket,
)
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, StreamingResponse
from pydantic import TypeAdapter, ValidationError
from starlette.websockets import WebSocketState

from uuvtwin import __version__
from uuvtwin.api import assets, errors
from uuvtwin.api.callers import Token, bearer, client_of
from uuvtwin.api.campaigns import add_campaign_routes
from uuvtwin.api.compare import comparison
from uuvtwin.api.guard import Guard
from uuvtwin.api.imports import ImportForm, Imports, import_form, is_recording
from uuvtwin.api.limits import BodyLimit
from uuvtwin.api.quotas import Limiter, Quota
from uuvtwin.campaign.jobs import CampaignSettings
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.presets import PRESETS, preset
from uuvtwin.io.protocol import (
    Applied,
    Auth,
    ClientMessage,
    CompareRequest,
    Comparison,
    ControlRequest,
    Created,
    CreateReplay,
    CreateSession,
    ImportJob,
    ImportStarted,
    Parameters,
    Ping,
    RecordingInfo,
    SeabedInfo,
    SessionInfo,
    Uploaded,
)
from uuvtwin.io.recording import is_complete
from uuvtwin.session.compiling import compile_status, watch_compiles
from uuvtwin.session.control_links import auth_token, receive_message, websocket_peer
from uuvtwin.session.fanout import Watcher
from uuvtwin.session.manager import RECORDING_NAME, Manager, Settings, grants
from uuvtwin.session.session import Session, SessionError

log = logging.getLogger("uuvtwin.api")
MAX_RATE = 50.0
"""Hz: a client may ask for every frame of the 50 Hz simulation, no more."""
JSON_LIMIT = 1024 * 1024
"""bytes, the largest JSON body (a full scenario with rule tables is about 40 kB)."""
MAX_T = 1e9
"""s, the latest time a stream may be asked to open at."""
MAX_PATH = 1024
"""characters, the longest path looked up among the front end's files."""
AUTH_TIMEOUT = 10.0
"""s a stream of a private session waits for its auth message."""
_client_message: TypeAdapter[Any] = TypeAdapter(ClientMessage)


RecordingName = Annotated[
    str, PathParam(pattern=RECORDING_NAME.pattern, description="a recording's file name")
]


def create_app(
    settings: Settings,
    frontend: Path | None = None,
    origins: tuple[str, ...] = (),
    hosts: tuple[str, ...] = (),
    quotas: dict[str, Quota] | None = None,
    campaign_settings: CampaignSettings | None = None,
):
    manager = Manager(settings)
    limiter = Limiter(quotas)
    imports = Imports(manager)

    @contextlib.asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        await manager.start()
        campaigns.start()
        try:
            yield
        finally:
            await asyncio.to_thread(campaigns.stop)
            await asyncio.to_thread(imports.stop)
            await manager.stop()

    app = FastAPI(
        title="uuvtwin",
        version=__version__,
        description="Digital twin of UUV docking: sessions, recordings, live stream. "
        "See protocol/README.md.",
        lifespan=lifespan,
    )
    app.state.manager = manager
    errors.install(app)
    app.add_middleware(BodyLimit, json_limit=JSON_LIMIT, upload_limit=settings.max_upload)
    # outermost: a request for another Host or a cross-site write goes no further
    app.add_middleware(Guard, hosts=hosts, origins=origins)
    guard = Guard(app, hosts=hosts, origins=origins)
    E = errors.responses

    def session_for(id: str) -> Session:
        return manager.get(id)

    def created(session: Session, owner: str, share: str) -> dict[str, Any]:
        return {
            "session": session.info(),
            "owner_token": owner,
            "share_token": share,
            "share_url": f"/s/{share}",
        }

    # --- reference data ------------------------------------------------------------------

    watch_compiles()  # a page waiting for a first frame reads the compiler's progress

    @app.get("/api/health", tags=["meta"])
    async def health() -> dict[str, Any]:
        """ok, or degraded with the problems (a full disk: writes are refused with 507)."""
        disk = await asyncio.to_thread(manager.disk)
        problems = []
        if disk["full"]:
            problems.append(
                f"disk full: {disk['free'] // 2**20} MiB free, "
                f"{settings.min_free // 2**20} MiB needed to write"
            )
        status = "degraded" if problems else "ok"
        return {
            "status": status,
            "version": __version__,
            "disk": disk,
            "problems": problems,
            "compile": compile_status(),
        }

    @app.get("/api/seabeds", tags=["scenarios"])
    async def seabeds() -> list[SeabedInfo]:
        """The heightmaps a scenario may name in environment.seabed.path (with source
        'file'): the operator's --seabeds folder. A request never names a server path."""
        return [SeabedInfo.model_validate(b) for b in manager.seabeds()]

    @app.get("/api/scenarios", tags=["scenarios"])
    async def scenarios() -> list[str]:
        return sorted(PRESETS)

    @app.get("/api/scenarios/{name}", tags=["scenarios"], responses=E(404))
    async def scenario(name: str) -> Scenario:
        if name not in PRESETS:
            raise SessionError(
                "not_found", f"no scenario {name!r}; presets: {sorted(PRESETS)}", 404
            )
        return preset(name)

    # --- sessions --------------------------------------------------------------------------

    @app.get("/api/sessions", tags=["sessions"], responses=E(401))
    async def list_sessions(token: Token) -> list[SessionInfo]:
        """The public sessions, and the one the Bearer token opens."""
        return [SessionInfo.model_validate(s.info()) for s in manager.listed(token)]

    @app.post(
        "/api/sessions", status_code=201, tags=["sessions"], responses=E(409, 413, 422, 429, 507)
    )
    async def create_session(request: Request, req: CreateSession) -> Created:
        if req.scenario not in PRESETS:
            raise SessionError(
                "invalid", f"scenario: no preset {req.scenario!r}; presets: {sorted(PRESETS)}", 422
            )
        limiter.take("create", client_of(request))
        session, owner, share = await manager.create(req)
        return Created.model_validate(created(session, owner, share))

    @app.get("/api/sessions/{id}", tags=["sessions"], responses=E(401, 403, 404))
    async def get_session(id: str, token: Token) -> SessionInfo:
        return SessionInfo.model_validate(manager.visible(id, token).info())

    @app.delete(
        "/api/sessions/{id}",
        status_code=204,
        tags=["sessions"],
        responses=E(401, 403, 404, 422),
    )
    async def delete_session(
        id: str,
        token: Token,
        recordings: Annotated[
            Literal["delete", "keep"],
            Query(
                description="delete (the default): the session's recordings go with it; keep: "
                "they stay, opened by the session's owner and share tokens as before"
            ),
        ] = "delete",
    ) -> Response:
        session = session_for(id)
        manager.require_owner(session, token)
        await manager.delete(session, keep_recordings=recordings == "keep")
        return Response(status_code=204)

    @app.post(
        "/api/sessions/{id}/control",
        tags=["sessions"],
        responses=E(401, 403, 404, 409, 413, 422),
    )
    async def control(id: str, req: ControlRequest, token: Token) -> SessionInfo:
        session = session_for(id)
        manager.require_owner(session, token)
        await session.control(req)
        return SessionInfo.model_validate(session.info())

    @app.get("/api/sessions/{id}/parameters", tags=["sessions"], responses=E(401, 403, 404, 409))
    async def get_parameters(id: str, token: Token) -> Parameters:
        session = manager.visible(id, token)
        parameters = session.source.parameters
        if parameters is None:
            raise SessionError("not_tunable", f"a {session.source.kind} session has no parameters")
        return parameters

    @app.patch(
        "/api/sessions/{id}/parameters",
        tags=["sessions"],
        responses=E(401, 403, 404, 409, 413, 422),
    )
    async def patch_parameters(id: str, req: Parameters, token: Token) -> Applied:
        session = session_for(id)
        manager.require_owner(session, token)
        event = await session.apply(req)
        return Applied.model_validate({"t": event["t"], "event": event})

    # --- recordings ------------------------------------------------------------------------

    @app.get("/api/recordings", tags=["recordings"], responses=E(401))
    async def list_recordings(token: Token) -> list[RecordingInfo]:
        """The public recordings and those the Bearer token opens (read from the store:
        listing opens no file)."""
        return [RecordingInfo.model_validate(r) for r in manager.recordings(token)]

    @app.get(
        "/api/recordings/{name}",
        tags=["recordings"],
        responses={**E(401, 403, 404, 422), 200: {"content": {"application/octet-stream": {}}}},
        response_class=FileResponse,
    )
    async def download(name: RecordingName, token: Token) -> Response:
        _, path = manager.recording_for(name, token)
        if await asyncio.to_thread(is_complete, path):
            return FileResponse(path, media_type="application/octet-stream", filename=name)
        # still being written: the bytes there now, with a length that stays true
        return snapshot(path, name)

    @app.delete(
        "/api/recordings/{name}",
        status_code=204,
        tags=["recordings"],
        responses=E(401, 403, 404, 409, 422),
    )
    async def delete_recording(name: RecordingName, token: Token) -> Response:
        manager.delete_recording(name, token)
        return Response(status_code=204)

    @app.post(
        "/api/recordings",
        status_code=201,
        tags=["recordings"],
        response_model=Uploaded,
        responses={**E(413, 422, 429, 507), 202: {"model": ImportStarted}},
    )
    async def upload(
        request: Request, file: UploadFile, form: Annotated[ImportForm, Depends(import_form)]
    ) -> Response:
        """A recording of the twin (201), or a field log to import (202: a job, see
        ``GET /api/imports/{id}``)."""
        client = client_of(request)
        limiter.take("upload", client)
        # the bytes received, not a Content-Length: a chunked body declares none
        limiter.take("upload_bytes", client, float(file.size or 0))
        if not await asyncio.to_thread(is_recording, file.file, form):
            job, owner, share = await asyncio.to_thread(
                imports.start, file.filename, file.file, form
            )
            started = ImportStarted(job=job, owner_token=owner, share_token=share)
            return JSONResponse(started.model_dump(mode="json"), status_code=202)
        info, owner, share = await asyncio.to_thread(manager.save_upload, file.filename, file.file)
        uploaded = Uploaded.model_validate(
            {"recording": info, "owner_token": owner, "share_token": share}
        )
        return JSONResponse(uploaded.model_dump(mode="json"), status_code=201)

    @app.get(
        "/api/imports/{id}",
        tags=["recordings"],
        response_model=ImportJob,
        responses=E(401, 403, 404, 422),
    )
    async def import_job(id: str, token: Token) -> Response:
        """An import's progress, then its report and recording, or why it failed (422)."""
        job, status = imports.get(id, token)
        return JSONResponse(job.model_dump(mode="json"), status_code=status)

    @app.delete(
        "/api/imports/{id}", status_code=204, tags=["recordings"], responses=E(401, 403, 404, 422)
    )
    async def cancel_import(id: str, token: Token) -> Response:
        """Cancel an import (its process killed, nothing recorded), or forget a finished one."""
        await asyncio.to_thread(imports.cancel, id, token)
        return Response(status_code=204)

    @app.post("/api/compare", tags=["recordings"], responses=E(401, 403, 404, 422, 429))
    async def compare(request: Request, req: CompareRequest) -> Comparison:
        """B's position, depth and heading minus A's (``uuvtwin compare``)."""
        limiter.take("create", client_of(request))
        return await asyncio.to_thread(comparison, manager, req)

    @app.post(
        "/api/recordings/{name}/sessions",
        status_code=201,
        tags=["recordings"],
        responses=E(401, 403, 404, 409, 413, 422, 429),
    )
    async def replay(
        request: Request, name: RecordingName, req: CreateReplay, token: Token
    ) -> Created:
        limiter.take("create", client_of(request))
        session, owner, share = await manager.create_replay(name, req, token)
        return Created.model_validate(created(session, owner, share))

    campaigns = add_campaign_routes(app, manager, limiter, campaign_settings or CampaignSettings())

    # --- share links -----------------------------------------------------------------------

    @app.get(
        "/s/{share_token}",
        tags=["share"],
        responses={
            **E(422),
            404: {
                **E(404)[404],
                "description": "No session has this share link (the page says so, or JSON)",
                "content": {"text/html": {}},
            },
            200: {
                "description": "The app read-only at t (HTML), or with Accept: "
                "application/json the session and its stream path",
                "content": {"text/html": {}, "application/json": {}},
            },
        },
    )
    async def share(
        request: Request,
        share_token: str,
        t: Annotated[float | None, Query(ge=0.0, le=1e9, description="s, where to open")] = None,
    ) -> Response:
        if "application/json" not in request.headers.get("accept", ""):
            # the page asks again with Accept: application/json and says what it was told
            try:
                manager.by_share(share_token)
            except SessionError:
                return index_page(status=404)
            return index_page()
        session = manager.by_share(share_token)
        stream = f"/api/sessions/{session.id}/stream"
        if t is not None:
            stream += f"?t={t}"
        # the token stays out of the URL: the client sends it in its auth message
        return JSONResponse({"session": session.info(), "stream": stream, "t": t})

    # --- the stream ------------------------------------------------------------------------

    @app.websocket("/api/sessions/{id}/stream")
    async def stream(ws: WebSocket, id: str) -> None:
        """Accepted first, so that every refusal reaches the client as a close code it can
        read (4401 needs a token, 4403 this token does not open it, 4404 no such session,
        4422 a bad parameter, 4429 over a quota)."""
        await counted(ws, serve_stream(ws, id))

    async def counted(ws: WebSocket, serve: Coroutine[Any, Any, None]) -> None:
        """Accept, count the socket against its address's quota (4429 past it), serve."""
        await ws.accept()
        client = client_of(ws)
        try:
            limiter.stream_opened(client)
        except SessionError as exc:
            serve.close()
            await ws.close(code=4429, reason=exc.detail[:120])
            return
        try:
            await serve
        finally:
            limiter.stream_closed(client)

    async def serve_stream(ws: WebSocket, id: str) -> None:
        origin = ws.headers.get("origin")
        if origin is not None and not guard.origin_allowed(origin, ws.headers.get("host", "")):
            log.warning("websocket origin refused", extra={"origin": origin[:100]})
            await ws.close(code=4403, reason="a page from another origin may not open streams")
            return
        query = ws.query_params
        if "token" in query:
            await ws.close(
                code=4422,
                reason="token: send it in an auth message or an Authorization header, "
                "never in the URL",
            )
            return
        try:
            want = number(query.get("rate"), "rate", 0.1, MAX_RATE, settings.frame_rate)
            t = number(query.get("t"), "t", 0.0, MAX_T, None)
            history = query.get("history", "run")
            if history not in ("run", "all"):
                raise ValueError(f"history: 'run' or 'all', not {history[:20]!r}")
        except ValueError as exc:
            await ws.close(code=4422, reason=str(exc)[:120])
            return
        session = manager.sessions.get(id)
        if session is None:
            await ws.close(code=4404, reason=f"no session {id[:40]}")
            return
        if "rate" not in query and session.source.kind == "live":
            # a live frame is news: each goes out as it is made, not decimated
            want = min(MAX_RATE, 1.0 / session.source.dt)
        try:
            token = bearer(ws.headers.get("authorization"))
        except SessionError as exc:
            await ws.close(code=4401, reason=exc.detail[:120])
            return
        first: str | None = None
        if token is None and not session.public:
            # a browser cannot set headers: the token comes in the first message
            try:
                first = await asyncio.wait_for(receive_text(ws), AUTH_TIMEOUT)
            except TimeoutError:
                await ws.close(code=4401, reason="private session: send an auth message")
                return
            if first is None:
                return
            auth = auth_message(first)
            token = auth.token if auth is not None else None
            if token is None:
                await ws.close(code=4401, reason="private session: give its owner or share token")
                return
        access = grants(session, token)
        if access is None:
            await ws.close(code=4403, reason=f"this token does not open session {id[:40]}")
            return
        watcher = session.watch(access, want, whole_history=history == "all")
        if t is not None:
            await session.show(watcher, t)
        sender = asyncio.create_task(_send(ws, watcher))
        try:
            while (text := await receive_text(ws)) is not None:
                await _answer(session, watcher, text)
                if watcher.closed:
                    break
        finally:
            session.unwatch(watcher)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender
            if watcher.overflowed and ws.client_state == WebSocketState.CONNECTED:
                with contextlib.suppress(Exception):
                    await ws.close(code=1008, reason="too slow: messages were left unread")

    # --- an external controller's channel ---------------------------------------------------

    @app.websocket("/api/sessions/{id}/control")
    async def control_channel(ws: WebSocket, id: str) -> None:
        """An external controller flies the session (control.source = external; messages in
        protocol/schema/ControllerMessage.json and TwinMessage.json). The owner token comes
        in the Authorization header or a first auth message; close codes as the stream's,
        and 4409 for a session its autopilot flies."""
        await counted(ws, serve_control(ws, id))

    async def serve_control(ws: WebSocket, id: str) -> None:
        origin = ws.headers.get("origin")
        if origin is not None and not guard.origin_allowed(origin, ws.headers.get("host", "")):
            await ws.close(code=4403, reason="a page from another origin may not fly sessions")
            return
        session = manager.sessions.get(id)
        if session is None:
            await ws.close(code=4404, reason=f"no session {id[:40]}")
            return
        if session.pilot is None:
            await ws.close(code=4409, reason="its autopilot flies this session")
            return
        try:
            token = bearer(ws.headers.get("authorization"))
        except SessionError as exc:
            await ws.close(code=4401, reason=exc.detail[:120])
            return
        # frames (binary) for a client whose auth is one, or that asks with the header's token
        binary = ws.query_params.get("format") == "uuvtwin"
        if token is None:
            try:
                first = await asyncio.wait_for(receive_message(ws), AUTH_TIMEOUT)
            except TimeoutError:
                await ws.close(code=4401, reason="send an auth message with the owner token")
                return
            if first is None:
                return
            token, binary = auth_token(first), isinstance(first, bytes)
            if token is None:
                await ws.close(code=4401, reason="give the session's owner token")
                return
        if grants(session, token) != "owner":
            await ws.close(code=4403, reason=f"only the owner's token flies session {id[:40]}")
            return
        await websocket_peer(ws, session.pilot, lambda: receive_message(ws), binary)

    # --- the front end ---------------------------------------------------------------------

    def index_page(status: int = 200) -> Response:
        index = frontend / "index.html" if frontend else None
        if index is not None and index.is_file():
            return FileResponse(
                index,
                status_code=status,
                media_type="text/html",
                headers={"Cache-Control": assets.REVALIDATE},
            )
        return HTMLResponse(
            "<!doctype html><title>uuvtwin</title><h1>uuvtwin</h1>"
            "<p>The front end is not built: run <code>scripts/setup</code>. "
            "The API is at <a href='/docs'>/docs</a>.</p>",
            status_code=status,
        )

    async def not_found(request: Request, exc: Exception) -> Response:
        """The front end's files, and its page for every path the app routes itself (a 404
        handler rather than a catch-all route, so that a wrong method on an API route still
        answers 405 with that route's Allow)."""
        path = request.url.path
        if request.method != "GET" or path.startswith("/api/"):
            detail = getattr(exc, "detail", None) or f"no route {path}"
            return errors.error(404, "not_found", str(detail))
        if frontend is not None and len(path) <= MAX_PATH and "\x00" not in path:
            root = frontend.resolve()
            try:
                candidate = (root / path.lstrip("/")).resolve()
                found = candidate.is_relative_to(root) and candidate.is_file()
            except (OSError, ValueError):
                found = False  # a name too long for the file system: no such file
            if found:
                return assets.file_response(request, candidate, root)
        return index_page()

    app.add_exception_handler(404, not_found)

    return app


def number(text: str | None, name: str, low: float, high: float, default: float | None):
    """A stream's query parameter as a finite number in [low, high]; ValueError naming it."""
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{name}: {text[:20]!r} is not a number") from None
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be {low:g}-{high:g}, got {text[:20]}")
    return value


async def receive_text(ws: WebSocket) -> str | None:
    """The next text message; None once the client has gone. A binary or empty message is
    answered with the protocol's error and skipped: the connection stays."""
    while True:
        message = await ws.receive()
        if message["type"] == "websocket.disconnect":
            return None
        text = message.get("text")
        if text:
            return str(text)
        what = (
            "binary messages are not part of this protocol"
            if message.get("bytes")
            else ("an empty message")
        )
        await ws.send_text(json.dumps({"type": "error", "error": "invalid", "detail": what}))


def auth_message(text: str) -> Auth | None:
    """The message as an auth message, if it is one."""
    try:
        message = _client_message.validate_json(text)
    except ValidationError:
        return None
    return message if isinstance(message, Auth) else None


def snapshot(path: Path, name: str) -> Response:
    """A file that is still growing, as the bytes it has now: a Content-Length taken from
    the open file and exactly that many bytes sent (an MCAP reader reads such a prefix)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    f = os.fdopen(fd, "rb")
    size = os.fstat(fd).st_size

    def chunks() -> Iterator[bytes]:
        left = size
        with f:
            while left > 0 and (chunk := f.read(min(left, 1 << 20))):
                left -= len(chunk)
                yield chunk

    return StreamingResponse(
        chunks(),
        media_type="application/octet-stream",
        headers={
            "Content-Length": str(size),
            "Content-Disposition": f'attachment; filename="{name}"',
        },
    )


async def _send(ws: WebSocket, watcher: Watcher) -> None:
    while (item := await watcher.next()) is not None:
        if isinstance(item, bytes):
            await ws.send_bytes(item)
        else:
            await ws.send_text(item)


async def _answer(session: Session, watcher: Watcher, text: str) -> None:
    """A client message: ping → pong, subscribe → camera on/off, auth → a fresh hello with
    what the token grants, anything else → error."""
    try:
        message = _client_message.validate_json(text)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "message"
        watcher.send(
            json.dumps({"type": "error", "error": "invalid", "detail": f"{where}: {first['msg']}"})
        )
        return
    if isinstance(message, Ping):
        watcher.send(json.dumps({"type": "pong", "id": message.id}))
    elif isinstance(message, Auth):
        access = grants(session, message.token) if message.token else "viewer"
        if access is None:
            detail = "this token does not open this session: you are still a viewer"
            watcher.send(json.dumps({"type": "error", "error": "forbidden", "detail": detail}))
            return
        watcher.access = access
        session.greet(watcher)
    else:
        await session.subscribe(watcher, message.camera)
