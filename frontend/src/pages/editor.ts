// The rule editor on a page of its own: /editor edits and saves rule sets (file, browser);
// /editor?session={id} starts from that session's rules and applies to it (owner only).

import { api } from "../api";
import { h } from "../dom";
import { formatClock } from "../format";
import { RuleEditor } from "../editor";
import { getTokens } from "../tokens";

export async function editorPage(root: HTMLElement, sessionId: string | null): Promise<void> {
  const owner = sessionId ? (getTokens(sessionId)?.owner ?? null) : null;
  let initial = null;
  let note = "Edits here are saved to a file or this browser; open from a session to apply.";
  if (sessionId && owner) {
    try {
      initial = (await api.parameters(sessionId, owner)).autopilot;
      note = `Applies to session ${sessionId}.`;
    } catch (e) {
      note = `Cannot read the rules of session ${sessionId}: ${(e as Error).message}`;
    }
  } else if (sessionId) {
    note = `Session ${sessionId} was not created in this browser: its rules can be edited and saved, not applied.`;
  }
  const editor = new RuleEditor({
    defaults: async () => (await api.scenario("docking")).autopilot ?? {},
    initial,
    apply:
      sessionId && owner
        ? async (settings) => {
            const applied = await api.patchParameters(sessionId, { autopilot: settings }, owner);
            return `Rules applied from t = ${formatClock(applied.t)} (${applied.event.message})`;
          }
        : undefined,
  });
  root.append(
    h(
      "div",
      { class: "app editor-page" },
      h(
        "header",
        { class: "topbar" },
        h("a", { href: "/", class: "brand" }, "uuvtwin"),
        h("span", { class: "session-title" }, "Fuzzy rule editor"),
        h("span", { class: "spacer" }),
        sessionId ? h("a", { class: "btn", href: `/session/${encodeURIComponent(sessionId)}` }, "Back to session") : "",
      ),
      h("main", { class: "editor-main" }, h("p", { class: "hint" }, note), editor.el),
    ),
  );
}
