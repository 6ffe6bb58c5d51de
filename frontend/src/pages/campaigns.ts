// The campaigns page: start a docking campaign on the server (the CLI's `uuvtwin campaign`),
// watch its progress, read its results and open any run as a replay. A campaign's tokens are
// kept beside the sessions' (under campaign-<id>): the owner's cancels, resumes and removes
// it; a private campaign is read with it, since the server lists it to no one else.

import { ApiError, request } from "../api";
import {
  type CampaignInfo,
  type CampaignRun,
  type CampaignStarted,
  type CreateCampaign,
  type SortKey,
  lines,
  parseSettings,
  progressText,
  sortRuns,
  successText,
  varySpecs,
} from "../campaign";
import { clear, h, toast } from "../dom";
import { formatDate } from "../format";
import { fillScenarios } from "../scenariopicker";
import { allTokens, getTokens, saveTokens } from "../tokens";
import "../campaigns.css";

const POLL_MS = 1000;
const PREFIX = "campaign-";
const VARY_ROWS: Array<[string, string, string]> = [
  ["environment.current.speed_max", "0", "0.5"],
  ["", "", ""],
  ["", "", ""],
];

const tokenOf = (id: string) => getTokens(PREFIX + id);
const path = (id: string, rest = "") => `/api/campaigns/${encodeURIComponent(id)}${rest}`;

const campaigns = {
  list: (token: string | null = null) => request<CampaignInfo[]>("GET", "/api/campaigns", undefined, token),
  get: (id: string, token: string | null) => request<CampaignInfo>("GET", path(id), undefined, token),
  start: (body: CreateCampaign) => request<CampaignStarted>("POST", "/api/campaigns", body),
  runs: (id: string, token: string | null) => request<CampaignRun[]>("GET", path(id, "/runs"), undefined, token),
  remove: (id: string, token: string) => request<CampaignInfo | undefined>("DELETE", path(id), undefined, token),
  resume: (id: string, token: string) => request<CampaignInfo>("POST", path(id, "/resume"), undefined, token),
  replay: (id: string, seed: number, token: string | null) =>
    request<{ session: { id: string }; owner_token: string; share_token: string; reproduced: boolean; differences: string[] }>(
      "POST",
      path(id, `/runs/${seed}/session`),
      {},
      token,
    ),
  report: async (id: string, token: string | null): Promise<Blob> => {
    const res = await fetch(path(id, "/report"), { headers: token ? { Authorization: `Bearer ${token}` } : {}, cache: "no-store" });
    if (!res.ok) throw new ApiError(res.status, res.statusText, `the report could not be read (${res.status})`);
    return res.blob();
  },
};

function field(label: string, input: HTMLElement, unit = ""): HTMLElement {
  return h("label", { class: "field" }, h("span", {}, label), input, unit ? h("span", { class: "unit" }, unit) : null);
}

export async function campaignsPage(root: HTMLElement, id: string | null): Promise<void> {
  const listBody = h("tbody", { "data-testid": "campaigns" });
  const detail = h("section", { class: "campaign-detail", "data-testid": "campaign-detail" });
  root.append(
    h(
      "div",
      { class: "app list-page" },
      h("header", { class: "topbar" }, h("a", { href: "/", class: "brand" }, "uuvtwin"), h("span", { class: "session-title" }, "Campaigns"), h("span", { class: "spacer" }), h("a", { href: "/", class: "btn" }, "Sessions")),
      h(
        "main",
        { class: "list-grid" },
        h(
          "section",
          {},
          id ? detail : h("p", { class: "hint" }, "A campaign flies many runs of a scenario over varied settings on the server's workers, as `uuvtwin campaign` does. Start one on the right, or open one below."),
          h("h2", {}, "Campaigns"),
          h("table", { class: "list" }, h("thead", {}, h("tr", {}, ...["name", "scenario", "state", "runs", "docked", "created", ""].map((x) => h("th", {}, x)))), listBody),
        ),
        h("div", { class: "side-column" }, await startForm()),
      ),
    ),
  );
  const refreshList = async () => {
    try {
      renderList(listBody, await listing(), id);
    } catch (e) {
      toast(`cannot list campaigns: ${(e as Error).message}`, "error");
    }
  };
  await refreshList();
  setInterval(() => void refreshList(), 5000);
  if (id) await watch(detail, id);
}

/** The public campaigns and those this browser holds tokens for. */
async function listing(): Promise<CampaignInfo[]> {
  const held = allTokens().filter(([key]) => key.startsWith(PREFIX));
  const [shown, ...mine] = await Promise.all([campaigns.list(), ...held.map(([key, t]) => campaigns.get(key.slice(PREFIX.length), t.owner).catch(() => null))]);
  const byId = new Map(shown.map((c) => [c.id, c]));
  for (const c of mine) if (c) byId.set(c.id, c);
  return [...byId.values()].sort((a, b) => b.created - a.created);
}

function renderList(body: HTMLElement, list: CampaignInfo[], current: string | null): void {
  clear(body);
  if (!list.length) body.append(h("tr", {}, h("td", { colspan: 7, class: "empty" }, "no campaigns")));
  for (const c of list) {
    const p = c.progress;
    body.append(
      h(
        "tr",
        { "data-campaign": c.id, class: c.id === current ? "current" : null },
        h("td", {}, c.name, tokenOf(c.id) ? h("span", { class: "badge owner" }, "owner") : "", c.public ? "" : h("span", { class: "badge" }, "private")),
        h("td", {}, c.scenario),
        h("td", {}, h("span", { class: `badge campaign-${c.state}` }, c.state)),
        h("td", { class: "mono" }, `${p.done} / ${p.total}`),
        h("td", { class: "mono" }, String(p.docked)),
        h("td", { class: "mono" }, formatDate(c.created)),
        h("td", { class: "actions" }, h("a", { class: "btn", href: `/campaigns/${encodeURIComponent(c.id)}`, "data-testid": `open-campaign-${c.id}` }, "Open")),
      ),
    );
  }
}

async function startForm(): Promise<HTMLElement> {
  const error = h("div", { class: "form-error", role: "alert", "data-testid": "campaign-error" });
  const scenario = h("select", { name: "scenario", "data-testid": "campaign-scenario" });
  const vary = VARY_ROWS.map(([key, lo, hi], i) =>
    h(
      "div",
      { class: "vary-row" },
      h("input", { name: `vary_key_${i}`, value: key, placeholder: "dotted.setting", "aria-label": "setting to vary" }),
      h("input", { name: `vary_lo_${i}`, value: lo, placeholder: "low", "aria-label": "low end" }),
      h("input", { name: `vary_hi_${i}`, value: hi, placeholder: "high", "aria-label": "high end" }),
    ),
  );
  const text = (name: string, placeholder: string) => h("textarea", { name, rows: 3, placeholder, spellcheck: "false", "data-testid": `campaign-${name}` });
  const form = h(
    "form",
    { class: "create-form campaign-form", "data-testid": "campaign-form" },
    h("h2", {}, "New campaign"),
    field("scenario", scenario),
    field("name", h("input", { name: "name", maxlength: 80, placeholder: "optional" })),
    field("runs", h("input", { type: "number", name: "runs", value: 20, min: 1, step: 1, required: true, "data-testid": "campaign-runs" }), "per grid cell"),
    field("first seed", h("input", { type: "number", name: "seed_start", value: 1, min: 0, step: 1, required: true })),
    h("h3", {}, "Vary (uniform in low – high, drawn from each run's seed)"),
    ...vary,
    h("h3", {}, "Fixed settings (dotted.path=VALUE a line)"),
    text("set", "environment.waves.amplitude=0.2"),
    h("h3", {}, "Grid (KEY=V1,V2,... a line)"),
    text("grid", "mission.approach_speed=1.2,1.5"),
    h("h3", {}, "Faults (KIND,key=value,... a line)"),
    text("faults", "rudder_stuck,start=300"),
    h("label", { class: "check" }, h("input", { type: "checkbox", name: "public" }), " public (anyone may read it and replay its runs)"),
    error,
    h("button", { type: "submit", class: "primary", "data-testid": "campaign-start" }, "Start campaign"),
  );
  await fillScenarios(scenario, error);
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    error.textContent = "";
    const data = new FormData(form);
    const str = (k: string) => String(data.get(k) ?? "");
    try {
      const body: CreateCampaign = {
        scenario: str("scenario"),
        runs: Math.round(Number(str("runs"))),
        seed_start: Math.round(Number(str("seed_start"))),
        overrides: parseSettings(str("set")),
        vary: varySpecs(vary.map((_, i) => ({ key: str(`vary_key_${i}`), lo: str(`vary_lo_${i}`), hi: str(`vary_hi_${i}`) }))),
        grid: lines(str("grid")),
        faults: lines(str("faults")),
        name: str("name").trim() || null,
        public: data.get("public") === "on",
      };
      const started = await campaigns.start(body);
      saveTokens(PREFIX + started.campaign.id, { owner: started.owner_token, share: started.share_token });
      location.href = `/campaigns/${encodeURIComponent(started.campaign.id)}`;
    } catch (e) {
      error.textContent = e instanceof ApiError ? e.detail : (e as Error).message;
    }
  });
  return form;
}

/** One campaign: its progress while it flies, then its results; polled until it stops. */
async function watch(host: HTMLElement, id: string): Promise<void> {
  const tokens = tokenOf(id);
  const token = tokens?.owner ?? null;
  const title = h("h2", { "data-testid": "campaign-title" });
  const state = h("span", { class: "badge", "data-testid": "campaign-state" });
  const bar = h("progress", { max: 1, value: 0, "data-testid": "campaign-progress" });
  const line = h("div", { class: "mono progress-line", "data-testid": "campaign-progress-text" });
  const actions = h("div", { class: "campaign-actions" });
  const results = h("div", { "data-testid": "campaign-results" });
  const runsHost = h("div", {});
  host.append(h("div", { class: "campaign-head" }, title, state), bar, line, actions, results, runsHost);
  let sort: { key: SortKey; ascending: boolean } = { key: "seed", ascending: true };
  let runs: CampaignRun[] = [];
  let shownDone = -1;
  let last: CampaignInfo | null = null;

  const drawRuns = () => renderRuns(runsHost, id, token, runs, Object.keys(runs[0]?.settings ?? {}), sort, (key) => {
    sort = { key, ascending: sort.key === key ? !sort.ascending : true };
    drawRuns();
  });

  const draw = async (c: CampaignInfo) => {
    last = c;
    title.textContent = c.name;
    state.textContent = c.state;
    state.className = `badge campaign-${c.state}`;
    const flying = c.state === "running" || c.state === "cancelling";
    bar.max = Math.max(1, c.progress.total);
    bar.value = c.progress.done;
    line.textContent = progressText(c.progress, flying);
    renderActions(actions, c, tokens?.owner ?? null, token, () => void poll());
    renderResults(results, c, (seed) => void openRun(id, seed, token));
    if (c.progress.done !== shownDone) {
      shownDone = c.progress.done;
      runs = await campaigns.runs(id, token);
      drawRuns();
    }
  };

  let timer: ReturnType<typeof setTimeout> | undefined;
  const poll = async () => {
    clearTimeout(timer);
    try {
      await draw(await campaigns.get(id, token));
    } catch (e) {
      const detail = e instanceof ApiError ? e.detail : String(e);
      if (!last) {
        clear(host);
        host.append(h("h2", {}, "Cannot open this campaign"), h("p", { "data-testid": "campaign-refused" }, detail));
        return;
      }
      toast(detail, "error");
    }
    const flying = last?.state === "running" || last?.state === "cancelling";
    timer = setTimeout(() => void poll(), flying ? POLL_MS : 5 * POLL_MS);
  };
  await poll();
}

function renderActions(host: HTMLElement, c: CampaignInfo, owner: string | null, token: string | null, changed: () => void): void {
  clear(host);
  const act = (label: string, testid: string, run: () => Promise<unknown>, kind = "btn") => {
    const b = h("button", { class: kind, "data-testid": testid }, label);
    b.addEventListener("click", async () => {
      b.disabled = true;
      try {
        await run();
        changed();
      } catch (e) {
        toast(e instanceof ApiError ? e.detail : String(e), "error");
        b.disabled = false;
      }
    });
    host.append(b);
  };
  if (owner && c.state === "running") act("Cancel", "campaign-cancel", () => campaigns.remove(c.id, owner), "btn danger");
  if (owner && ["cancelled", "interrupted", "failed"].includes(c.state)) act("Resume", "campaign-resume", () => campaigns.resume(c.id, owner));
  if (c.report) {
    act("Report", "campaign-report", async () => {
      const url = URL.createObjectURL(await campaigns.report(c.id, token));
      window.open(url, "_blank");
      setTimeout(() => URL.revokeObjectURL(url), 60_000);
    });
  }
  if (owner && ["finished", "cancelled", "interrupted", "failed"].includes(c.state)) {
    act("Delete", "campaign-delete", async () => {
      if (!confirm(`Delete campaign "${c.name}" and its results?`)) return;
      await campaigns.remove(c.id, owner);
      location.href = "/campaigns";
    }, "btn danger");
  }
  if (c.error) host.append(h("div", { class: "form-error" }, c.error));
}

function renderResults(host: HTMLElement, c: CampaignInfo, open: (seed: number) => void): void {
  clear(host);
  const s = c.summary;
  if (!s) return;
  const stat = (label: string, d: { median: number; p95: number } | null, unit: string, digits: number) =>
    d ? h("li", {}, `${label}: median ${d.median.toFixed(digits)} ${unit}, p95 ${d.p95.toFixed(digits)} ${unit}`) : null;
  host.append(
    h("h3", {}, s.complete ? "Results" : `Results of the ${s.runs} runs kept`),
    h("p", { class: "success", "data-testid": "success-rate" }, successText(s)),
    h("ul", { class: "stats" }, stat("terminal radial error", s.terminal_radial_error_m, "m", 3), stat("terminal heading error", s.terminal_heading_error_deg, "°", 2), stat("time to dock", s.time_to_dock_s, "s", 1)),
  );
  const causes = Object.entries(s.failures);
  const list = h("ul", { class: "failures", "data-testid": "failures" });
  if (!causes.length) list.append(h("li", { class: "hint" }, "no failures"));
  for (const [cause, f] of causes) {
    const seeds = f.seeds.map((seed) => {
      const b = h("button", { class: "btn seed", title: `open seed ${seed} as a replay` }, String(seed));
      b.addEventListener("click", () => open(seed));
      return b;
    });
    list.append(h("li", { "data-cause": cause }, h("strong", {}, cause), ` × ${f.count}: seeds `, ...seeds));
  }
  host.append(h("h3", {}, "Failures by cause"), list);
}

const COLUMNS: Array<[SortKey, string, (r: CampaignRun) => string]> = [
  ["seed", "seed", (r) => String(r.seed)],
  ["outcome", "outcome", (r) => r.outcome ?? r.failure_cause ?? "—"],
  ["terminal_radial_error_m", "radial error m", (r) => num(r.terminal_radial_error_m, 3)],
  ["terminal_heading_error_deg", "heading error °", (r) => num(r.terminal_heading_error_deg, 2)],
  ["time_to_dock_s", "time to dock s", (r) => num(r.time_to_dock_s, 1)],
  ["sim_time_s", "flown s", (r) => num(r.sim_time_s, 1)],
];

function num(v: number | null, digits: number): string {
  return v == null ? "—" : v.toFixed(digits);
}

function renderRuns(
  host: HTMLElement,
  id: string,
  token: string | null,
  runs: CampaignRun[],
  settings: string[],
  sort: { key: SortKey; ascending: boolean },
  sortBy: (key: SortKey) => void,
): void {
  clear(host);
  const columns: Array<[SortKey, string, (r: CampaignRun) => string]> = [
    ...COLUMNS.slice(0, 2),
    ...settings.map((k): [SortKey, string, (r: CampaignRun) => string] => [`setting:${k}`, k.split(".").slice(-2).join("."), (r) => shown(r.settings[k])]),
    ...COLUMNS.slice(2),
  ];
  const head = h(
    "tr",
    {},
    ...columns.map(([key, label]) => {
      const arrow = sort.key === key ? (sort.ascending ? " ▲" : " ▼") : "";
      const th = h("th", { class: "sortable", "data-sort": key, title: "sort by this column" }, label + arrow);
      th.addEventListener("click", () => sortBy(key));
      return th;
    }),
    h("th", {}, ""),
  );
  const body = h("tbody", { "data-testid": "runs" });
  for (const r of sortRuns(runs, sort.key, sort.ascending)) {
    const open = h("button", { class: "btn", "data-testid": `replay-seed-${r.seed}`, disabled: r.outcome == null && r.docked == null, title: r.replay ? "open its recording as a replay" : "fly it again into a recording and open it as a replay" }, "Replay");
    open.addEventListener("click", () => void openRun(id, r.seed, token, open));
    const outcome = r.outcome ?? r.failure_cause;
    body.append(
      h(
        "tr",
        { "data-seed": r.seed },
        ...columns.map(([key, , text]) => (key === "outcome" ? h("td", {}, h("span", { class: `badge outcome-${r.docked ? "docked" : "missed"}`, "data-testid": "run-outcome" }, outcome ?? "—")) : h("td", { class: "mono" }, text(r)))),
        h("td", { class: "actions" }, open),
      ),
    );
  }
  host.append(h("h3", {}, `Runs (${runs.length})`), h("table", { class: "list runs" }, h("thead", {}, head), body));
}

function shown(v: unknown): string {
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(3);
  return v == null ? "—" : typeof v === "string" ? v : JSON.stringify(v);
}

/** Fly a run again (the first time) and open its replay as its owner. */
async function openRun(id: string, seed: number, token: string | null, button?: HTMLButtonElement): Promise<void> {
  if (button) {
    button.disabled = true;
    button.textContent = "Flying…";
  }
  try {
    const made = await campaigns.replay(id, seed, token);
    if (!made.reproduced) toast(`seed ${seed} flown again differs from its row in ${made.differences.join(", ")}`, "error");
    saveTokens(made.session.id, { owner: made.owner_token, share: made.share_token });
    location.href = `/session/${encodeURIComponent(made.session.id)}`;
  } catch (e) {
    toast(e instanceof ApiError ? e.detail : String(e), "error");
    if (button) {
      button.disabled = false;
      button.textContent = "Replay";
    }
  }
}
