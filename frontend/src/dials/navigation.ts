// Navigation mode I-IV (paper Fig. 7) with the sensors each fuses, and every sensor's state:
// in use, valid, age (greyed when stale).

import type { Frame } from "../protocol";
import { formatAge, formatMode, isStale } from "../format";
import { h, setText } from "../dom";
import type { Dial } from "./dial";

/** Display order, as the backend's SENSORS. */
export const SENSORS = ["ins", "dvl", "depth", "gps", "usbl", "camera", "photodetector"] as const;
const SENSOR_NAMES: Record<string, string> = {
  ins: "INS",
  dvl: "DVL",
  depth: "Depth",
  gps: "GPS",
  usbl: "USBL",
  camera: "CCD camera",
  photodetector: "Photodetector",
};
const MODES: Array<[number, string]> = [
  [1, "Remote · INS + DVL"],
  [2, "Mid-long · USBL"],
  [3, "Mid-short · camera"],
  [4, "Final · light"],
];

/** The four modes as a strip, the current one lit; it sits over the scene. */
export class ModeStrip {
  readonly el = h("div", { class: "mode-strip", "data-testid": "mode-strip", role: "status", "aria-label": "navigation mode" });
  private readonly boxes = new Map<number, HTMLElement>();

  constructor() {
    for (const [m, label] of MODES) {
      const box = h("div", { class: "mode", "data-mode": m, title: label }, h("b", {}, formatMode(m)), h("small", {}, label.split(" · ")[1]));
      this.boxes.set(m, box);
      this.el.append(box);
    }
  }

  update(frame: Frame): void {
    for (const [m, box] of this.boxes) box.classList.toggle("active", m === frame.mode);
  }
}

export class NavigationPanel implements Dial {
  readonly el: HTMLElement;
  readonly strip = new ModeStrip();
  private readonly modeText = h("span", { class: "value big", "data-testid": "nav-mode" });
  private readonly rows = new Map<string, { row: HTMLElement; use: HTMLElement; valid: HTMLElement; age: HTMLElement }>();
  private readonly body = h("tbody");
  private readonly modeName = h("span", { class: "mode-name" });

  constructor() {
    for (const key of SENSORS) this.ensureRow(key);
    this.el = h(
      "section",
      { class: "dial nav-panel", "data-testid": "dial-navigation" },
      h("h3", {}, h("span", {}, "Navigation mode ", this.modeText, this.modeName)),
      h(
        "table",
        { class: "sensors" },
        h("thead", {}, h("tr", {}, h("th", {}, "sensor"), h("th", {}, "in use"), h("th", {}, "valid"), h("th", {}, "age"))),
        this.body,
      ),
    );
  }

  private ensureRow(key: string) {
    let r = this.rows.get(key);
    if (!r) {
      const use = h("td", { class: "use" });
      const valid = h("td", { class: "valid" });
      const age = h("td", { class: "age-cell" });
      const row = h("tr", { "data-sensor": key }, h("td", {}, SENSOR_NAMES[key] ?? key), use, valid, age);
      this.body.append(row);
      r = { row, use, valid, age };
      this.rows.set(key, r);
    }
    return r;
  }

  update(frame: Frame, frameStale: boolean): void {
    setText(this.modeText, frame.mode === 0 ? "truth" : formatMode(frame.mode));
    this.strip.update(frame);
    setText(this.modeName, frame.mode === 0 ? "" : ` · ${MODES[frame.mode - 1]?.[1] ?? ""}`);
    for (const [key, st] of Object.entries(frame.sensors)) {
      const r = this.ensureRow(key);
      setText(r.use, st.in_use ? "●" : "○");
      r.use.classList.toggle("on", st.in_use);
      setText(r.valid, st.valid ? "valid" : "invalid");
      r.valid.classList.toggle("ok", st.valid);
      r.valid.classList.toggle("bad", !st.valid);
      setText(r.age, formatAge(st.age));
      r.row.classList.toggle("stale", frameStale || isStale(st.age));
      r.row.classList.toggle("in-use", st.in_use);
    }
  }
}
