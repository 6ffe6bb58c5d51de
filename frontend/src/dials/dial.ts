// What every monitoring dial shares: a titled box, readouts, and the age line of the sensor
// that feeds it, greyed when that reading is stale.

import type { Frame } from "../protocol";
import { formatAge, isStale } from "../format";
import { h, setText } from "../dom";

export interface Dial {
  readonly el: HTMLElement;
  update(frame: Frame, frameStale: boolean): void;
}

/** Age (s) of the sensor a value comes from, and whether the value should be greyed. */
export function sensorAge(frame: Frame, sensor: string): { age: number | null; stale: boolean } {
  const st = frame.sensors[sensor];
  if (!st) return { age: null, stale: frame.mode !== 0 };
  // on the truth (mode 0) values are exact whatever the sensors do
  if (frame.mode === 0) return { age: st.age, stale: false };
  return { age: st.age, stale: isStale(st.age) };
}

export class AgeLine {
  readonly el = h("div", { class: "age" });

  constructor(private readonly label: string) {}

  set(age: number | null, stale: boolean): void {
    setText(this.el, `${this.label} ${formatAge(age)}`);
    this.el.classList.toggle("stale", stale);
  }
}

/** A dial's box; the age of its reading sits at the right of the title line. */
export function dialBox(title: string, testid: string, age: AgeLine | null, ...children: Node[]): HTMLElement {
  return h("section", { class: "dial", "data-testid": testid }, h("h3", {}, h("span", {}, title), age?.el ?? null), ...children);
}
