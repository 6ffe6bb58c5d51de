// The timeline under the session: clock controls for the owner (pause, resume, step, speed,
// restart; play, pause, speed and scrub for a replay), the session's time over its duration,
// and a marker for every event (mode changes, parameter changes, docked or missed).

import type { ControlRequest, Event, SessionInfo } from "./protocol";
import { formatClock } from "./format";
import { h, s, setText, clear } from "./dom";

/** ms a seek's time stays on the scrubber at most while its frame is awaited. */
const SEEK_HOLD_MS = 3000;
/** s: a frame this close to a seek's time is its answer. */
const SEEK_NEAR = 0.05;

/** Small stroke icons: glyphs like ⏭ are missing from many system fonts. */
function icon(kind: "play" | "pause" | "step" | "restart"): SVGSVGElement {
  const paths: Record<string, string> = {
    play: "M4 2.5 L13 8 L4 13.5 Z",
    pause: "M4 2.5 H7 V13.5 H4 Z M9 2.5 H12 V13.5 H9 Z",
    step: "M3 2.5 L10 8 L3 13.5 Z M11 2.5 H13.5 V13.5 H11 Z",
    restart: "M12.5 8 A4.5 4.5 0 1 1 8 3.5 H10 M8.5 1 L11 3.5 L8.5 6",
  };
  const filled = kind !== "restart";
  return s(
    "svg",
    { viewBox: "0 0 16 16", width: 14, height: 14, class: "icon", "aria-hidden": "true" },
    s("path", { d: paths[kind], fill: filled ? "currentColor" : "none", stroke: filled ? "none" : "currentColor", "stroke-width": 1.6, "stroke-linecap": "round", "stroke-linejoin": "round" }),
  );
}

export const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 5, 10, 20, 50, 100];

export interface TimelineOptions {
  /** owner: controls shown; viewer: the timeline only */
  canControl: boolean;
  replay: boolean;
  control(req: Pick<ControlRequest, "action"> & Partial<ControlRequest>): Promise<void>;
}

const KIND_CLASS: Record<string, string> = {
  mode: "ev-mode",
  docked: "ev-docked",
  missed: "ev-missed",
  parameters: "ev-parameters",
  control: "ev-control",
  finished: "ev-finished",
  error: "ev-error",
  recovered: "ev-control",
};

export class Timeline {
  readonly el: HTMLElement;
  private readonly track = h("div", { class: "tl-track", "data-testid": "timeline-track" });
  private readonly markers = h("div", { class: "tl-markers" });
  private readonly progress = h("div", { class: "tl-progress" });
  private readonly head = h("div", { class: "tl-head" });
  private readonly scrub: HTMLInputElement;
  private readonly clock = h("span", { class: "tl-clock mono", "data-testid": "clock" });
  private readonly play: HTMLButtonElement;
  private readonly speed: HTMLSelectElement;
  private readonly log = h("ol", { class: "event-log", "data-testid": "event-log" });
  private readonly logBox: HTMLElement;
  private events: Event[] = [];
  private info: SessionInfo | null = null;
  private t = 0;
  private scrubbing = false;
  /** The time a seek asked for, shown on the scrubber until a frame there comes (or
   *  SEEK_HOLD_MS pass): the frames of before would put it back where it was. */
  private seeking: { t: number; since: number } | null = null;

  constructor(opts: TimelineOptions) {
    this.play = h("button", { class: "tl-btn", "data-testid": "play-pause", title: "pause or resume", "aria-label": "pause or resume" }, icon("pause"));
    this.speed = h("select", { class: "tl-speed", "data-testid": "speed-select", title: "time factor" });
    for (const s of SPEEDS) this.speed.append(h("option", { value: s }, `${s}×`));
    this.scrub = h("input", {
      type: "range",
      min: 0,
      max: 1,
      step: 0.1,
      value: 0,
      class: "tl-scrub",
      "data-testid": "scrubber",
      "aria-label": "seek",
    });
    this.scrub.disabled = !(opts.replay && opts.canControl);
    this.track.append(this.progress, this.markers, this.head, this.scrub);

    const controls = h("div", { class: "tl-controls" });
    if (opts.canControl) {
      controls.append(this.play);
      if (!opts.replay) {
        const step = h("button", { class: "tl-btn", "data-testid": "step", title: "one frame forward (paused)", "aria-label": "step" }, icon("step"));
        step.addEventListener("click", () => void opts.control({ action: "step", steps: 1 }));
        const restart = h("button", { class: "tl-btn", "data-testid": "restart", title: "restart the run", "aria-label": "restart" }, icon("restart"));
        restart.addEventListener("click", () => {
          if (confirm("Restart the run from t = 0?")) void opts.control({ action: "restart" });
        });
        controls.append(step, restart);
      }
      controls.append(this.speed);
      this.play.addEventListener("click", () => {
        const paused = this.info?.state === "paused" || this.info?.state === "finished";
        void opts.control({ action: paused ? "resume" : "pause" });
      });
      this.speed.addEventListener("change", () => void opts.control({ action: "speed", speed: Number(this.speed.value) }));
      this.scrub.addEventListener("input", () => {
        this.scrubbing = true;
        setText(this.clock, `${formatClock(Number(this.scrub.value))} / ${formatClock(this.duration())}`);
      });
      this.scrub.addEventListener("change", () => {
        this.scrubbing = false;
        const t = Number(this.scrub.value);
        this.seeking = { t, since: performance.now() };
        void opts.control({ action: "seek", t });
      });
    }
    const logToggle = h("button", { class: "tl-btn tl-log-btn", "data-testid": "events-button", title: "event log" }, "Events");
    this.logBox = h("div", { class: "event-log-box", hidden: true }, h("h4", {}, "Events"), this.log);
    logToggle.addEventListener("click", () => (this.logBox.hidden = !this.logBox.hidden));
    this.el = h("footer", { class: "timeline", "data-testid": "timeline" }, controls, this.clock, this.track, logToggle, this.logBox);
  }

  private duration(): number {
    const d = this.info?.duration;
    if (d && d > 0) return d;
    const lastEvent = this.events.length ? this.events[this.events.length - 1].t : 0;
    return Math.max(this.t, lastEvent, 1) * 1.1;
  }

  setSession(info: SessionInfo): void {
    this.info = info;
    const paused = info.state !== "running";
    this.play.replaceChildren(icon(paused ? "play" : "pause"));
    this.play.title = paused ? "resume" : "pause";
    this.el.dataset.state = info.state;
    const nearest = SPEEDS.reduce((a, b) => (Math.abs(b - info.speed) < Math.abs(a - info.speed) ? b : a));
    this.speed.value = String(nearest);
    this.scrub.max = String(this.duration());
    this.layout();
  }

  setEvents(events: Event[]): void {
    this.events = [...events].sort((a, b) => a.t - b.t);
    clear(this.log);
    for (const e of this.events) this.logLine(e);
    this.layout();
  }

  addEvent(ev: Event): void {
    this.events.push(ev);
    this.logLine(ev);
    this.layout();
  }

  get allEvents(): readonly Event[] {
    return this.events;
  }

  private logLine(e: Event): void {
    const li = h("li", { class: KIND_CLASS[e.kind] ?? "", "data-kind": e.kind }, h("span", { class: "mono" }, formatClock(e.t)), " ", h("b", {}, e.kind), " ", e.message);
    this.log.prepend(li);
  }

  setTime(t: number): void {
    this.t = t;
    const d = this.duration();
    const f = Math.min(1, Math.max(0, t / d));
    this.progress.style.width = `${(f * 100).toFixed(3)}%`;
    this.head.style.left = `${(f * 100).toFixed(3)}%`;
    const held = this.seeking;
    if (held && (Math.abs(t - held.t) < SEEK_NEAR || performance.now() - held.since > SEEK_HOLD_MS)) this.seeking = null;
    if (!this.scrubbing && !this.seeking) {
      this.scrub.value = String(t);
      setText(this.clock, `${formatClock(t)} / ${formatClock(this.info?.duration ?? null)}`);
    }
    this.el.dataset.t = t.toFixed(2);
  }

  private layout(): void {
    const d = this.duration();
    this.scrub.max = String(d);
    clear(this.markers);
    for (const e of this.events) {
      const f = Math.min(1, Math.max(0, e.t / d));
      const m = h("div", {
        class: `tl-marker ${KIND_CLASS[e.kind] ?? ""}`,
        style: `left:${(f * 100).toFixed(3)}%`,
        title: `${formatClock(e.t)} ${e.kind}: ${e.message}`,
        "data-kind": e.kind,
        "data-t": e.t.toFixed(2),
      });
      this.markers.append(m);
    }
  }
}
