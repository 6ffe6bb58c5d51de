import { api } from "./api";
import { h } from "./dom";

/** Fill a form's scenario list from the server's (the docking preset chosen); a failure is
 *  said in `error`. The sessions and campaigns forms share it. */
export async function fillScenarios(select: HTMLSelectElement, error: HTMLElement): Promise<void> {
  try {
    for (const s of await api.scenarios()) select.append(h("option", { value: s, selected: s === "docking" }, s));
  } catch (e) {
    error.textContent = `cannot list scenarios: ${(e as Error).message}`;
  }
}
