"""The WebSocket protocol: every message a session sends to a browser, defined once.

These pydantic models are the single source of the protocol. ``protocol/schema/*.json`` is
their JSON Schema and ``frontend/src/protocol.ts`` the TypeScript types generated from that
schema (``uuvtwin protocol export``); a test fails when either is stale, so the two sides
cannot drift.

Conventions as everywhere: NED world frame, FRD body frame, SI units, radians (latitude and
longitude too), ``t`` in seconds since the session started, ``log_time`` in integer
nanoseconds since the Unix epoch (``start_ns + round(t * 1e9)``, never a float).

Text messages are JSON objects with a ``type``: ``hello``, ``frame``, ``event``, ``state``,
``error``, ``pong``. Camera images are binary messages (see :class:`CameraHeader`).
"""

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, JsonValue, StrictBool

from uuvtwin.core.control.autopilot import AutopilotSettings
from uuvtwin.core.environment.current import CurrentSettings

Vec3 = tuple[float, float, float]
Angles = tuple[float | None, float | None, float | None]
"""rad, roll, pitch, heading (as a Pose's attitude), each null where unknown"""
SENSORS = ("ins", "dvl", "depth", "gps", "usbl", "camera", "photodetector")
"""The sensors whose validity and age each frame reports, in display order."""
SourceKind = Literal["simulated", "replay", "live"]
SessionState = Literal["starting", "running", "paused", "finished", "failed"]
"""starting: running, but its first frame is still being made (on a cold cache the first
flight compiles the simulation's kernels, a minute or two)."""


class Message(BaseModel):
    # On the wire every field is present, defaults included: the schema says so.
    model_config = ConfigDict(extra="forbid", json_schema_serialization_defaults_required=True)


class Pose(Message):
    position: Vec3 = Field(description="m, NED")
    attitude: Vec3 = Field(description="rad, roll phi, pitch theta, heading psi (Euler ZYX)")


class SensorStatus(Message):
    valid: bool = Field(description="the sensor's last message was valid")
    age: float | None = Field(
        description="s since the sensor's last valid message; null: never valid yet"
    )
    in_use: bool = Field(description="the navigation mode fuses this sensor")


class Control(Message):
    n: float = Field(description="rad/s, propeller speed")
    delta_s: float = Field(description="rad, stern planes (positive: trailing edge down)")
    delta_r: float = Field(description="rad, rudder (positive: trailing edge to port)")


class Setpoint(Message):
    heading: float | None = Field(description="rad, heading the autopilot steers to")
    pitch: float | None = Field(description="rad, pitch the autopilot steers to")
    speed: float | None = Field(description="m/s, speed of the mission's target point")


LIVE_FIELDS = (
    "position",
    "attitude",
    "velocity",
    "velocity_ned",
    "speed",
    "depth",
    "altitude",
    "actuators",
)
"""The parts of a live frame whose origin and age it reports."""


class FieldStatus(Message):
    source: Literal["fused", "filter", "sensor"] = Field(
        description="fused: the vehicle's own navigation solution (an INS, an autopilot's "
        "EKF), shown as it came; filter: the twin's navigation over raw sensors; sensor: one "
        "raw sensor's measurement, shown as it came"
    )
    age: float = Field(description="s since the newest message that fed it")


class Frame(Message):
    """The twin's state at one instant; the same for every source."""

    type: Literal["frame"] = "frame"
    t: float = Field(description="s since the session started")
    log_time: int = Field(description="ns since the Unix epoch")
    wall_time: int | None = Field(
        None, description="ns since the Unix epoch when the server made the frame (latency)"
    )
    truth: Pose | None = Field(description="the vehicle's true pose; null for live telemetry")
    estimate: Pose | None = Field(
        description="the navigation's pose; null without navigation, or (live) while the "
        "horizontal position is unknown"
    )
    attitude: Angles | None = Field(
        None,
        description="live frames: rad, roll, pitch, heading (as a Pose's) as far as known, each "
        "null where not (a compass alone: roll and pitch null), with or without a position "
        "(estimate needs one: a vehicle without a positioning system has this and depth, "
        "estimate null); null: nothing known, or simulated (its poses carry it)",
    )
    velocity: tuple[float, float, float, float, float, float] | None = Field(
        description="body velocity nu = [u, v, w] m/s and [p, q, r] rad/s (of the estimate "
        "where it has one: u, v, w; else the truth); null: not known (live); a live frame's "
        "p, q, r are 0 where the vehicle sends no rates"
    )
    velocity_ned: Vec3 | None = Field(description="m/s, velocity over ground, NED; null: unknown")
    speed: float | None = Field(description="m/s, speed over ground; null: unknown")
    latitude: float | None = Field(
        description="rad, WGS84, of the pose the dials show; null: no position yet (live)"
    )
    longitude: float | None = Field(
        description="rad, WGS84, of the pose the dials show; null: no position yet (live)"
    )
    depth: float | None = Field(description="m, below the mean surface; null: unknown (live)")
    altitude: float | None = Field(description="m above the seabed (DVL); null: no bottom lock")
    mode: int = Field(ge=0, le=4, description="navigation mode 1-4 (I-IV); 0: on the truth")
    distance_to_dock: float | None = Field(description="m, estimated distance to the dock entry")
    sensors: dict[str, SensorStatus] = Field(description=f"keyed by sensor: {', '.join(SENSORS)}")
    control: Control | None = Field(
        description="the command U the autopilot gives; null: unknown (live)"
    )
    actuators: Control | None = Field(
        description="the actuators' actual positions; null: unknown (live)"
    )
    setpoint: Setpoint | None = Field(description="null: the autopilot's aims are unknown (live)")
    current: Vec3 | None = Field(
        description="m/s, water velocity at the vehicle, NED; null: unknown (live)"
    )
    dock: Pose | None = Field(description="the dock's entry now (it sways); null: no dock")
    position_error: float | None = Field(description="m, |estimate - truth|; null without both")
    fields: dict[str, FieldStatus] | None = Field(
        None,
        description="live frames: where each shown field comes from and how old it is, keyed "
        f"by {', '.join(LIVE_FIELDS)}; a field never received is absent. Null: simulated",
    )


class Event(Message):
    type: Literal["event"] = "event"
    t: float = Field(description="s since the session started")
    log_time: int = Field(description="ns since the Unix epoch")
    kind: str = Field(
        description="what happened: mode, docked, missed, parameters, control, finished, "
        "recovered, error, vehicle (a live link says which body to draw: data.vehicle), "
        "fault (a scenario's fault starts or ends, or the navigation lost or got back a "
        "sensor), controller (an external controller came or went: data.returned), "
        "failsafe (the external controller fell silent), gap (an imported log's silence)"
    )
    message: str = Field(description="one line for people")
    data: dict[str, object] = Field(default_factory=dict, description="the event's details")


class LinkStatus(Message):
    """A live session's telemetry link and what its decoder made of the bytes."""

    name: str
    format: str = Field(description="nmea, wl-dvl, mavlink or uuvtwin")
    transport: str = Field(description="serial, tcp, tcp-listen, udp or a pyserial URL scheme")
    state: Literal["waiting", "running", "stale", "reconnecting"] = Field(
        description="waiting: no bytes yet; stale: none for 3 s (communication lost); "
        "reconnecting: the device, peer or port is gone and is retried"
    )
    error: str | None = Field(description="why the link last went away")
    bytes: int
    messages: int = Field(description="messages decoded, whatever their kind")
    kinds: dict[str, int] = Field(description="messages decoded, by the format's kind")
    checksum_errors: int
    framing_errors: int
    skipped: int = Field(description="bytes thrown away between frames")
    last_message_age: float | None = Field(description="s since the newest message; null: none")
    vehicle: Literal["remus", "rov"] = Field(
        description="the body to draw: the REMUS unless the link says otherwise (vehicle= in "
        "its URL, or a MAVLink HEARTBEAT of an ArduSub ROV); an ROV has no fins"
    )


class ControllerLink(Message):
    """An externally controlled session's controller, as the twin sees it."""

    mode: Literal["lockstep", "free"]
    period: float = Field(description="s, control period (a tick each)")
    connected: int = Field(description="controllers linked now (WebSocket, TCP, UDP, serial)")
    listening: list[str] = Field(description="the session's own TCP/UDP addresses")
    commands: int = Field(description="commands accepted this run")
    rejected: int = Field(description="messages answered with an error this run")
    rate: float = Field(description="Hz, commands accepted over the last 2 s of wall time")
    age: float | None = Field(description="s of wall time since the last command; null: none")
    latency: float | None = Field(
        description="s of wall time from a tick to the command answering it (median of the "
        "last 100); null: none yet"
    )
    failsafe: bool = Field(description="the failsafe acts: propeller stopped, fins centred")
    failsafes: int = Field(description="failsafes this run")
    waiting: bool = Field(description="lockstep: the run waits for the answer to a tick")


class SessionInfo(Message):
    """A session as the REST API lists it."""

    id: str
    name: str
    source: SourceKind
    scenario: str = Field(description="scenario preset or recording name")
    seed: int | None
    state: SessionState
    speed: float = Field(description="time factor: simulated seconds per wall second")
    t: float = Field(description="s, the session's time now")
    duration: float | None = Field(description="s, length of the run or the recording")
    outcome: str | None = Field(description="docked, missed, or null while undecided")
    recovered: bool = Field(description="its recording was recovered after a crash")
    created: float = Field(description="s since the Unix epoch")
    recording: str | None = Field(description="name of the session's MCAP recording")
    link: LinkStatus | None = Field(None, description="a live session's link; else null")
    controller: ControllerLink | None = Field(
        None, description="an externally controlled session's controller; else null"
    )


class Seabed(Message):
    north0: float = Field(description="m, north of node [0][0]")
    east0: float = Field(description="m, east of node [0][0]")
    cell_size: float = Field(description="m, between nodes (decimated for drawing)")
    depth: list[list[float]] = Field(description="m, positive down, rows north, columns east")


class Waves(Message):
    """The Gerstner field the backend integrates; component (i, j): frequency i, direction j."""

    amplitude: list[list[float]] = Field(description="m")
    wavenumber: list[float] = Field(description="rad/m")
    omega: list[float] = Field(description="rad/s")
    direction: list[float] = Field(description="rad, toward, clockwise from north")
    phase: list[list[float]] = Field(description="rad")


class Fins(Message):
    x: float = Field(description="m, body x of the fins' post")
    span: float
    chord: float
    root_radius: float
    max_angle: float = Field(description="rad")


class Propeller(Message):
    x: float = Field(description="m, body x")
    diameter: float


class VehicleGeometry(Message):
    length: float = Field(description="m")
    diameter: float = Field(description="m")
    profile: list[tuple[float, float]] = Field(description="(body x m, radius m), nose first")
    fins: Fins
    propeller: Propeller


class DockGeometry(Message):
    pose: Pose = Field(description="surveyed entry pose; frames carry the swaying one")
    funnel_radius: float = Field(description="m")
    light_offset: float = Field(description="m along the axis into the dock")


class Origin(Message):
    latitude: float = Field(description="rad")
    longitude: float = Field(description="rad")
    height: float = Field(description="m above WGS84")


class Hello(Message):
    """The first message on every connection: everything the scene needs."""

    type: Literal["hello"] = "hello"
    session: SessionInfo
    access: Literal["owner", "viewer"]
    scenario: dict[str, object] = Field(description="the full scenario (see Scenario's schema)")
    origin: Origin
    start_ns: int = Field(description="log_time of t = 0")
    frame_rate: float = Field(description="Hz, the decimated stream this client gets")
    seabed: Seabed | None
    dock: DockGeometry | None
    vehicle: VehicleGeometry
    waves: Waves | None
    path: list[Vec3] = Field(description="m, NED, the planned path, sampled every metre")
    mode_distances: tuple[float, float, float] = Field(
        description="m, hand-over distances to modes II, III, IV"
    )
    events: list[Event] = Field(description="every event so far")


class State(Message):
    """Sent when the session's clock changes: pause, resume, speed, seek, restart, end."""

    type: Literal["state"] = "state"
    session: SessionInfo


class Error(Message):
    type: Literal["error"] = "error"
    error: str
    detail: str


class Pong(Message):
    type: Literal["pong"] = "pong"
    id: int | str | None = None


class HistorySample(Message):
    """The fields of a frame the plots and trails draw; each as in Frame."""

    t: float = Field(description="s since the session started")
    truth: Pose | None
    estimate: Pose | None
    attitude: Angles | None = None
    velocity_ned: Vec3 | None
    speed: float | None
    latitude: float | None = Field(description="rad")
    longitude: float | None = Field(description="rad")
    mode: int = Field(ge=0, le=4)
    setpoint: Setpoint | None
    position_error: float | None


class History(Message):
    """After the hello, after a seek and once a replay's recording is read: the run up to
    ``t``, decimated, so that a joining client's plots are complete at once. A client
    replaces what it plotted with it."""

    type: Literal["history"] = "history"
    t: float = Field(description="s, the session's time: samples reach up to it")
    spacing: float = Field(description="s between samples (it doubles as a run grows)")
    frames: list[HistorySample]


ServerMessage = Annotated[
    Hello | Frame | Event | State | Error | Pong | History, Field(discriminator="type")
]


class Subscribe(Message):
    """Client to server: turn the binary camera stream on or off."""

    type: Literal["subscribe"] = "subscribe"
    camera: bool


class Ping(Message):
    type: Literal["ping"] = "ping"
    id: int | str | None = None


class Auth(Message):
    """Client to server, first on a stream: the owner or share token (none for a public
    session). Tokens never travel in a URL; a client that can set headers may instead send
    ``Authorization: Bearer <token>`` with the handshake."""

    type: Literal["auth"] = "auth"
    token: str | None = Field(None, max_length=200)


ClientMessage = Annotated[Subscribe | Ping | Auth, Field(discriminator="type")]


class CameraHeader(Message):
    """Binary camera message: 4-byte big-endian header length L, L bytes of this header as
    UTF-8 JSON, then the JPEG. The header says where image navigation found the light."""

    type: Literal["camera"] = "camera"
    t: float
    log_time: int
    width: int
    height: int
    detected: bool = Field(description="image navigation found the light")
    centroid: tuple[float, float] | None = Field(description="px, (column, row) of the light")
    bearing: tuple[float, float] | None = Field(description="rad, horizontal and vertical")


# The control channel (/api/sessions/{id}/control, and the TCP, UDP and serial ones): an
# external controller flies the session. One JSON object a WebSocket message, a datagram, or
# a line (TCP, serial). The first message is an auth with the session's owner token.


class Finite(BaseModel):
    """A controller's message: NaN, infinities and unknown fields are refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Actuators(Finite):
    """Controller to twin: the actuators from the control period at ``t`` on."""

    type: Literal["actuators"] = "actuators"
    seq: int = Field(ge=0, strict=True, description="the controller's own count, increasing")
    t: float = Field(ge=0.0, description="s, the simulation time (a tick's) it answers")
    n: float = Field(description="rad/s, propeller speed (the vehicle's n_min..n_max)")
    delta_s: float = Field(description="rad, stern planes (within the fins' limit)")
    delta_r: float = Field(description="rad, rudder (within the fins' limit)")


class Setpoints(Finite):
    """Controller to twin: what the built-in autopilot's channels steer to, from ``t`` on;
    give depth (m, the pitch then follows it) or pitch (rad), not both."""

    type: Literal["setpoints"] = "setpoints"
    seq: int = Field(ge=0, strict=True)
    t: float = Field(ge=0.0)
    heading: float = Field(ge=-7.0, le=7.0, description="rad, clockwise from north")
    speed: float = Field(ge=0.0, le=3.0, description="m/s, over ground along the heading")
    depth: float | None = Field(None, ge=0.0, le=6000.0, description="m")
    pitch: float | None = Field(None, ge=-1.2, le=1.2, description="rad, nose up positive")


class PoseEstimate(Finite):
    """Controller to twin, with navigation = external: the vehicle's pose from the
    controller's own filter at ``t`` (a tick's time); the built-in autopilot flies on it,
    carried on by its velocity until the next."""

    type: Literal["pose"] = "pose"
    seq: int = Field(ge=0, strict=True)
    t: float = Field(ge=0.0)
    position: Vec3 = Field(description="m, NED")
    attitude: Vec3 = Field(description="rad, roll, pitch, heading")
    velocity: Vec3 = Field(description="m/s, over ground, NED")


class Heartbeat(Finite):
    """Either way, once a second: the other end is alive."""

    type: Literal["heartbeat"] = "heartbeat"
    t: float | None = Field(None, description="s, the twin's newest tick (twin to controller)")


ControllerMessage = Annotated[
    Actuators | Setpoints | PoseEstimate | Heartbeat | Auth, Field(discriminator="type")
]


class Linked(Message):
    """Twin to controller, once its auth is accepted: what it flies and how."""

    type: Literal["linked"] = "linked"
    session: str
    mode: Literal["lockstep", "free"]
    period: float = Field(description="s between ticks")
    dt: float = Field(description="s, the simulation's step")
    n_min: float = Field(description="rad/s, the propeller's range")
    n_max: float
    fin_max: float = Field(description="rad, the stern planes' and rudder's limit")
    dock: Pose | None = Field(description="the dock's entry as surveyed; null: no dock")
    t: float = Field(description="s, the newest tick")


class SensorMessage(BaseModel):
    """Twin to controller: one sensor message as it is measured, as a session publishes it
    (``sensor``, ``seq`` per sensor, ``time`` s since the Unix epoch, then the sensor
    module's fields, null when not measured; the INS at each tick)."""

    model_config = ConfigDict(extra="allow")

    type: Literal["sensor"] = "sensor"
    sensor: Literal["ins", "dvl", "depth", "gps", "usbl", "camera", "photodetector"]
    seq: int
    t: float
    time: float


class Tick(Message):
    """Twin to controller, at each control period: the time a command should answer, after
    the vehicle's sensors at that time."""

    type: Literal["tick"] = "tick"
    t: float
    mode: Literal["lockstep", "free"]


class Ack(Message):
    """Twin to controller: the command ``seq`` acts from ``t`` (s)."""

    type: Literal["ack"] = "ack"
    seq: int
    t: float


class Finished(Message):
    """Twin to controller: the run has ended (no more ticks until a restart)."""

    type: Literal["finished"] = "finished"
    t: float
    outcome: str | None = Field(description="docked, missed, or null (no dock)")
    summary: dict[str, JsonValue] = Field(description="the run's summary, as its end event's")


TwinMessage = Annotated[
    Linked | SensorMessage | Tick | Ack | Heartbeat | Finished | Error,
    Field(discriminator="type"),
]


# REST bodies. The API validates with these and the front end types its calls with them.


class ExternalControl(Message):
    """Who flies a simulated session: the built-in autopilot, or a controller of the user's
    over ``/api/sessions/{id}/control`` (actuator commands or setpoints)."""

    source: Literal["autopilot", "external"] = "autopilot"
    navigation: Literal["builtin", "external"] = Field(
        "builtin",
        description="external: the controller sends poses (type pose) and the vehicle flies "
        "on them instead of its own estimate",
    )
    mode: Literal["lockstep", "free"] = Field(
        "lockstep",
        description="lockstep: the run waits at each control period for the command that "
        "answers it; free: the run keeps its clock and the last command holds",
    )
    period: float = Field(0.1, ge=0.02, le=1.0, strict=True, description="s, control period")
    deadline: float = Field(
        5.0, gt=0.0, le=60.0, description="s of wall time lockstep waits before its failsafe"
    )
    silence: float = Field(
        1.0, gt=0.0, le=3.0, description="s of wall time without a command: failsafe (free)"
    )
    listen: list[Annotated[str, Field(max_length=100)]] = Field(
        default_factory=list,
        max_length=4,
        description="the session's own control sockets, tcp://127.0.0.1:PORT or "
        "udp://127.0.0.1:PORT (loopback only; PORT 0: any free one, shown in the session's "
        "controller.listening); serial lines and other addresses are the operator's: "
        "serve --control NAME=URL",
    )


class CreateSession(Message):
    scenario: str = Field("docking", description="preset name (GET /api/scenarios)")
    seed: int = Field(1, ge=0, le=2**32 - 1, strict=True)
    overrides: dict[str, JsonValue] = Field(
        default_factory=dict,
        description="dotted setting path to value, e.g. environment.current.speed_max: 0.1 "
        "or initial.position: [900, 900, 25]",
    )
    name: str | None = Field(None, max_length=80, description="shown in the session list")
    public: StrictBool = Field(False, description="anyone may watch without a token (read-only)")
    speed: float = Field(1.0, ge=0.1, le=100.0, strict=True, description="time factor to start")
    control: ExternalControl = ExternalControl()
    publish: list[Annotated[str, Field(max_length=200)]] = Field(
        default_factory=list,
        max_length=8,
        description="sensor channels out, e.g. udp://127.0.0.1:8080?only=ins&format=json "
        "(loopback only; other destinations are the operator's: serve --publish)",
    )


class CreateReplay(Message):
    name: str | None = Field(None, max_length=80)
    public: StrictBool = False


class Created(Message):
    """The tokens are shown once: the server keeps only their hashes."""

    session: SessionInfo
    owner_token: str = Field(description="may control the session; send as Bearer token")
    share_token: str = Field(description="read-only; what a share link carries")
    share_url: str = Field(description="path of the read-only link, /s/{share_token}")


class ControlRequest(Message):
    action: Literal["pause", "resume", "step", "speed", "restart", "seek"]
    speed: float | None = Field(None, ge=0.1, le=100.0, strict=True, description="for speed")
    steps: int = Field(1, ge=1, le=10_000, strict=True, description="for step: how many frames")
    t: float | None = Field(None, ge=0.0, strict=True, description="s, for seek (replay only)")


class Parameters(Message):
    """What may change while a simulated session runs; applied at the next control tick."""

    current: CurrentSettings | None = None
    autopilot: AutopilotSettings | None = None


class Applied(Message):
    t: float = Field(description="s, session time from which the change acts")
    event: Event


class RecordingInfo(Message):
    name: str
    size: int = Field(description="bytes")
    duration: float | None = Field(description="s")
    complete: bool = Field(description="has its index (false while being written)")
    session: str | None = Field(description="the session that wrote it, while it exists")
    created: float = Field(description="s since the Unix epoch")
    title: str | None = Field(None, description="the writing session's name, or the file's")
    source: str | None = Field(
        None, description="simulated, replay, live, upload, or file (put there by the operator)"
    )
    scenario: str | None = Field(None, description="the writing session's scenario")
    outcome: str | None = Field(None, description="docked, missed, or null")


class Uploaded(Message):
    """An upload is its uploader's: the tokens are shown once, as for a session."""

    recording: RecordingInfo
    owner_token: str = Field(description="may delete the recording; opens it like a share")
    share_token: str = Field(description="may download and replay it")


class SeabedInfo(Message):
    name: str = Field(description="what environment.seabed.path names in a scenario")
    size: int = Field(description="bytes")


class ErrorBody(Message):
    """Every 4xx and 5xx answer of the REST API."""

    error: str = Field(description="machine-readable kind, e.g. not_found")
    detail: str = Field(description="what is wrong and where")


class ImportJob(Message):
    """A field log uploaded to ``POST /api/recordings`` being made a recording; its progress
    and its end from ``GET /api/imports/{id}`` (with the owner token)."""

    id: str
    file: str = Field(description="the uploaded file's name")
    format: str = Field(description="found from the content, or the one the upload gave")
    state: Literal["queued", "importing", "done", "failed"]
    bytes: int = Field(description="bytes uploaded (the browser counts them as they go)")
    fraction: float = Field(description="0..1, how much of the file has been decoded")
    decoded: int = Field(description="messages decoded so far")
    report: dict[str, object] | None = Field(
        None, description="once done: what uuvtwin import prints (messages by kind, problems)"
    )
    recording: RecordingInfo | None = Field(None, description="once done")
    error: ErrorBody | None = Field(None, description="once failed: why")
    found: dict[str, str] | None = Field(
        None, description="when it failed for holding nothing to show: topic or kind -> type"
    )
    needs: str | None = Field(None, description="when it failed so: what the twin can show")


class ImportStarted(Message):
    """The answer (202) to an upload of a field log: the job, and the tokens of the
    recording it will make (shown once; the owner token also reads the job)."""

    job: ImportJob
    owner_token: str
    share_token: str


class RecordingRef(Message):
    name: str = Field(description="a recording's file name")
    token: str | None = Field(None, description="a token that opens it (none: public)")


class CompareRequest(Message):
    """Two recordings of one docking side by side (as ``uuvtwin compare A B``)."""

    a: RecordingRef
    b: RecordingRef
    by: Literal["time", "distance"] = Field(
        "time", description="match by time since start, or along the approach by distance"
    )
    offset: float = Field(0.0, ge=-1e6, le=1e6, description="s added to A's times (by time)")


class Difference(Message):
    mean: float | None
    rms: float | None
    max_abs: float | None
    at: float | None = Field(description="x (s, or m to the dock) of the largest difference")


class Comparison(Message):
    """B minus A over A's frames: horizontal, north, east, depth in m, heading in degrees."""

    a: str
    b: str
    by: Literal["time", "distance"]
    offset: float | None
    x: str = Field(description="what the series' x is")
    matched: int = Field(description="frames of A that B has a match for")
    of: int
    summary: dict[str, Difference]
    notes: list[str]
    series: dict[str, list[float | None]] = Field(
        description="x and each difference, at most 2000 points (evenly thinned); null where "
        "unknown (a log without positions has depth and heading differences only)"
    )
