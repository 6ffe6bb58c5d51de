// The sessions page: live sessions and recordings, a form to start a session, and the
// owner's actions (open, delete, copy share link) for sessions created in this browser.

import type { CreateSession, RecordingInfo, SessionInfo } from "../protocol";
import { api, ApiError } from "../api";
import { clear, copyText, h, toast } from "../dom";
import { formatBytes, formatClock, formatDate, stateHint, toRad } from "../format";
import { fillScenarios } from "../scenariopicker";
import { allTokens, forgetTokens, getTokens, saveTokens, sharePath } from "../tokens";
import { comparePanel, importPanel } from "./imports";

/** The overrides the form sends: current bounds in m/s and rad (CreateSession.overrides). */
export function currentOverrides(form: { speedMin: number; speedMax: number; dirMinDeg: number; dirMaxDeg: number }): Record<string, number> {
  return {
    "environment.current.speed_min": form.speedMin,
    "environment.current.speed_max": form.speedMax,
    "environment.current.direction_min": toRad(form.dirMinDeg),
    "environment.current.direction_max": toRad(form.dirMaxDeg),
  };
}

function numberField(label: string, name: string, value: number, unit: string, attrs: Record<string, string | number> = {}): HTMLElement {
  return h(
    "label",
    { class: "field" },
    h("span", {}, label),
    h("input", { type: "number", name, value, step: "any", required: true, ...attrs }),
    h("span", { class: "unit" }, unit),
  );
}

export async function sessionsPage(root: HTMLElement): Promise<void> {
  const liveBody = h("tbody", { "data-testid": "sessions" });
  const recBody = h("tbody", { "data-testid": "recordings" });
  const error = h("div", { class: "form-error", role: "alert", "data-testid": "create-error" });
  const scenarioSelect = h("select", { name: "scenario", "data-testid": "scenario" });
  const form = h(
    "form",
    { class: "create-form", "data-testid": "create-form" },
    h("h2", {}, "New session"),
    h("label", { class: "field" }, h("span", {}, "scenario"), scenarioSelect),
    h("label", { class: "field" }, h("span", {}, "name"), h("input", { name: "name", maxlength: 80, placeholder: "optional" })),
    numberField("seed", "seed", 1, "", { min: 0, max: 4294967295, step: 1 }),
    numberField("time factor", "speed", 1, "×", { min: 0.1, max: 100 }),
    h("h3", {}, "Current"),
    numberField("speed min", "speed_min", 0, "m/s", { min: 0 }),
    numberField("speed max", "speed_max", 0.25, "m/s", { min: 0 }),
    numberField("direction min", "dir_min", 0, "°", { min: 0, max: 360 }),
    numberField("direction max", "dir_max", 360, "°", { min: 0, max: 360 }),
    h("label", { class: "check" }, h("input", { type: "checkbox", name: "public" }), " public (anyone may watch read-only)"),
    error,
    h("button", { type: "submit", class: "primary", "data-testid": "create" }, "Create and open"),
  );
  root.append(
    h(
      "div",
      { class: "app list-page" },
      h("header", { class: "topbar" }, h("a", { href: "/", class: "brand" }, "uuvtwin"), h("span", { class: "session-title" }, "Sessions"), h("span", { class: "spacer" }), h("a", { href: "/campaigns", class: "btn", "data-testid": "campaigns-link" }, "Campaigns"), h("a", { href: "/editor", class: "btn" }, "Rule editor")),
      h(
        "main",
        { class: "list-grid" },
        h(
          "section",
          {},
          h("h2", {}, "Sessions"),
          h(
            "table",
            { class: "list" },
            h("thead", {}, h("tr", {}, ...["name", "scenario", "source", "state", "t / duration", "outcome", "created", ""].map((x) => h("th", {}, x)))),
            liveBody,
          ),
          h("h2", {}, "Recordings"),
          h("table", { class: "list" }, h("thead", {}, h("tr", {}, ...["session", "scenario / source", "duration", "outcome", "date", ""].map((x) => h("th", {}, x)))), recBody),
        ),
        h("div", { class: "side-column" }, importPanel(), form, comparePanel()),
      ),
    ),
  );

  await fillScenarios(scenarioSelect, error);

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    error.textContent = "";
    const data = new FormData(form);
    const num = (k: string) => Number(data.get(k));
    const body: Partial<CreateSession> = {
      scenario: String(data.get("scenario")),
      seed: Math.round(num("seed")),
      speed: num("speed"),
      public: data.get("public") === "on",
      name: String(data.get("name") ?? "").trim() || null,
      overrides: currentOverrides({ speedMin: num("speed_min"), speedMax: num("speed_max"), dirMinDeg: num("dir_min"), dirMaxDeg: num("dir_max") }),
    };
    try {
      const created = await api.createSession(body);
      saveTokens(created.session.id, { owner: created.owner_token, share: created.share_token });
      location.href = `/session/${encodeURIComponent(created.session.id)}`;
    } catch (e) {
      error.textContent = e instanceof ApiError ? e.detail : String(e);
    }
  });

  const refresh = async () => {
    try {
      const { sessions, recordings } = await listing();
      renderSessions(liveBody, sessions, refresh);
      renderRecordings(recBody, recordings, sessions);
    } catch (e) {
      toast(`cannot list sessions: ${(e as Error).message}`, "error");
    }
  };
  await refresh();
  setInterval(() => void refresh(), 3000);
}

/** A recording and the token that opens it (null: public). */
interface Listed {
  recording: RecordingInfo;
  token: string | null;
}

/** What this browser may see: the public sessions and recordings, and those its tokens open
 * (the server lists a private one only to its token). */
async function listing(): Promise<{ sessions: SessionInfo[]; recordings: Listed[] }> {
  const owned = allTokens();
  const [sessions, recordings, ...mine] = await Promise.all([
    api.sessions(),
    api.recordings(),
    ...owned.map(async ([id, t]) => {
      const [session, recs] = await Promise.all([api.session(id, t.owner).catch(() => null), api.recordings(t.owner).catch(() => [])]);
      return { session, recs, token: t.owner };
    }),
  ]);
  const byId = new Map(sessions.map((x) => [x.id, x]));
  const recs = new Map<string, Listed>(recordings.map((r) => [r.name, { recording: r, token: null }]));
  for (const m of mine) {
    if (m.session) byId.set(m.session.id, m.session);
    for (const r of m.recs) if (!recs.has(r.name)) recs.set(r.name, { recording: r, token: m.token });
  }
  return { sessions: [...byId.values()], recordings: [...recs.values()] };
}

function renderSessions(body: HTMLElement, sessions: SessionInfo[], refresh: () => Promise<void>): void {
  clear(body);
  if (!sessions.length) body.append(h("tr", {}, h("td", { colspan: 8, class: "empty" }, "no sessions")));
  for (const s of sessions.sort((a, b) => b.created - a.created)) {
    const tokens = getTokens(s.id);
    const open = h("a", { href: `/session/${encodeURIComponent(s.id)}`, class: "btn", "data-testid": `open-${s.id}` }, "Open");
    const actions = h("td", { class: "actions" }, open);
    if (tokens) {
      const share = h("button", { class: "btn", title: "copy a read-only link" }, "Share");
      share.addEventListener("click", async () => {
        const url = new URL(sharePath(tokens.share, null), location.origin).toString();
        await copyText(url);
        toast(`Read-only link copied: ${url}`);
      });
      const del = h("button", { class: "btn danger", "data-testid": `delete-${s.id}` }, "Delete");
      del.addEventListener("click", async () => {
        if (!confirm(`Delete session "${s.name}"? Its recording stays.`)) return;
        try {
          await api.deleteSession(s.id, tokens.owner);
          forgetTokens(s.id);
          await refresh();
        } catch (e) {
          toast(e instanceof ApiError ? e.detail : String(e), "error");
        }
      });
      actions.append(share, del);
    }
    body.append(
      h(
        "tr",
        { "data-session": s.id },
        h("td", {}, s.name, tokens ? h("span", { class: "badge owner", title: "created in this browser" }, "owner") : ""),
        h("td", {}, s.scenario, s.seed != null ? h("small", {}, ` seed ${s.seed}`) : ""),
        h("td", {}, h("span", { class: `badge src-${s.source}` }, s.source)),
        h("td", {}, h("span", { class: `badge state-${s.state}`, title: stateHint(s.state) }, s.state)),
        h("td", { class: "mono" }, `${formatClock(s.t)} / ${formatClock(s.duration)}`),
        h("td", {}, s.outcome ? h("span", { class: `badge outcome-${s.outcome}` }, s.outcome) : "—"),
        h("td", { class: "mono" }, formatDate(s.created)),
        actions,
      ),
    );
  }
}

function renderRecordings(body: HTMLElement, recordings: Listed[], sessions: SessionInfo[]): void {
  clear(body);
  if (!recordings.length) body.append(h("tr", {}, h("td", { colspan: 6, class: "empty" }, "no recordings")));
  const byId = new Map(sessions.map((x) => [x.id, x]));
  for (const { recording: r, token } of recordings.sort((a, b) => b.recording.created - a.recording.created)) {
    // the server names what wrote it; a session still here fills what the file lacks
    const writer = r.session ? byId.get(r.session) : undefined;
    const title = r.title ?? writer?.name ?? r.name;
    const scenario = r.scenario ?? writer?.scenario ?? null;
    const source = r.source ?? writer?.source ?? null;
    const outcome = r.outcome ?? writer?.outcome ?? null;
    const replay = h("button", { class: "btn", "data-testid": `replay-${r.name}`, disabled: !r.complete, title: r.complete ? "open as a replay session" : "still being written" }, "Replay");
    replay.addEventListener("click", async () => {
      try {
        const created = await api.replay(r.name, { name: `Replay of ${title}`, public: false }, token);
        saveTokens(created.session.id, { owner: created.owner_token, share: created.share_token });
        location.href = `/session/${encodeURIComponent(created.session.id)}`;
      } catch (e) {
        toast(e instanceof ApiError ? e.detail : String(e), "error");
      }
    });
    const download = h("button", { class: "btn", title: `${r.name}, ${formatBytes(r.size)}` }, "MCAP");
    download.addEventListener("click", async () => {
      try {
        const url = URL.createObjectURL(await api.download(r.name, token));
        const a = h("a", { href: url, download: r.name });
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(url), 1000);
      } catch (e) {
        toast(e instanceof ApiError ? e.detail : String(e), "error");
      }
    });
    body.append(
      h(
        "tr",
        { "data-recording": r.name },
        h("td", { "data-testid": "rec-title" }, title, h("br", {}), h("small", { class: "mono" }, `${r.name} · ${formatBytes(r.size)}`)),
        h("td", { "data-testid": "rec-scenario" }, scenario ?? "—", source ? h("span", { class: `badge src-${source}` }, source) : ""),
        h("td", { class: "mono", "data-testid": "rec-duration" }, r.complete ? formatClock(r.duration) : `${formatClock(r.duration)} (writing)`),
        h("td", { "data-testid": "rec-outcome" }, outcome ? h("span", { class: `badge outcome-${outcome}` }, outcome) : "—"),
        h("td", { class: "mono", "data-testid": "rec-date" }, formatDate(r.created)),
        h("td", { class: "actions" }, replay, download),
      ),
    );
  }
}
