// A live session for real: a server of this test's own declares a MAVLink link on a UDP port
// of loopback, and `uuvtwin emit` flies a vehicle and speaks ArduSub's MAVLink to it. The
// page shows the vehicle (an ROV: ArduSub's HEARTBEAT says SUBMARINE), the dials and the
// link's counters; killing emit raises the communication-lost banner within 3.5 s (3 s of
// silence, as QGroundControl and Cockpit have it), and emit's return clears it.

import { expect, test, type Page } from "@playwright/test";
import type { ChildProcess } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";
import type { SessionInfo } from "../src/protocol";
import { freePort, healthy, kill, serve, uuvtwin } from "./servers";

/** The docking preset's origin and its dock 1000 m north and east of it, 25 m deep. */
const PLACE = "origin=30,122.2&dock=30.009020587,122.210365105,25,0";

function emit(udp: number): ChildProcess {
  return uuvtwin("emit", "--scenario", "docking", "--seed", "3", "--format", "mavlink", "--to", `udp://127.0.0.1:${udp}`);
}

// SwiftShader draws the scene on the CPU, at 2 to 5 frames a second at 1280x720 when other jobs
// load the two cores, and a frame being drawn holds the page's timers back: a smaller window
// leaves the banner's clock the time it needs, as a GPU would
test.use({ viewport: { width: 800, height: 600 } });

async function count(page: Page, testid: string): Promise<number> {
  return Number(await page.getByTestId(testid).textContent());
}

test("a live session from emit: vehicle, dials and counters; the banner when emit dies and gone when it is back", async ({ page }) => {
  test.setTimeout(300_000);
  const port = await freePort();
  const udp = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const data = mkdtempSync(path.join(tmpdir(), "uuvtwin-e2e-live-"));
  const server = serve(port, data, "--link", `bluerov=udp://127.0.0.1:${udp}?format=mavlink&${PLACE}`);
  const emits: ChildProcess[] = [];
  try {
    await healthy(base);
    const sessions = (await (await fetch(`${base}/api/sessions`)).json()) as SessionInfo[];
    const live = sessions.find((s) => s.source === "live");
    expect(live?.link?.state).toBe("waiting");
    await page.goto(`${base}/session/${live!.id}`);
    await expect(page.getByTestId("link-panel")).toBeVisible({ timeout: 60_000 });
    await expect(page.getByTestId("link-state")).toHaveText("waiting");
    await expect(page.getByTestId("link-age")).toHaveText("never");
    // nothing was ever received: no banner, and the dials say unknown rather than zero
    await expect(page.getByTestId("link-banner")).toBeHidden();
    await page.waitForFunction(() => window.__uuvtwin?.dialT != null, null, { timeout: 60_000 });
    await expect(page.getByTestId("heading")).toHaveText("—");
    await expect(page.getByTestId("roll")).toHaveText("—");
    await expect(page.getByTestId("latitude")).toHaveText("—");
    await expect(page.getByTestId("longitude")).toHaveText("—");

    emits.push(emit(udp));
    // emit's first report may wait for its flight to compile
    await expect(page.getByTestId("link-state")).toHaveText("running", { timeout: 180_000 });
    await page.waitForFunction(() => window.__uuvtwin?.scene?.estimate != null, null, { timeout: 30_000 });
    await expect(page.getByTestId("scene")).toHaveAttribute("data-vehicle", "rov");
    expect(await page.evaluate(() => window.__uuvtwin!.lastFrame!.truth)).toBeNull();
    // the dials show what the vehicle sent: its position near the origin, heading, the dock
    await expect(page.getByTestId("latitude")).toContainText("30°");
    await expect(page.getByTestId("heading")).toHaveText(/\d+\.\d°/);
    await expect(page.getByTestId("distance-to-dock")).toHaveText(/\d/);
    const frame = await page.evaluate(() => window.__uuvtwin!.lastFrame!);
    expect(frame.estimate).not.toBeNull();
    expect(Math.hypot(frame.estimate!.position[0], frame.estimate!.position[1])).toBeLessThan(200);
    // the counters: messages of ArduSub's kinds, none damaged, and they grow
    await expect(page.getByTestId("link-kinds")).toContainText("ATTITUDE");
    await expect(page.getByTestId("link-kinds")).toContainText("HEARTBEAT");
    await expect(page.getByTestId("link-transport")).toHaveText("udp · mavlink");
    for (const id of ["link-checksum", "link-framing", "link-skipped"]) await expect(page.getByTestId(id)).toHaveText("0");
    const before = await count(page, "link-messages");
    await expect.poll(() => count(page, "link-messages"), { timeout: 10_000 }).toBeGreaterThan(before);
    await expect(page.getByTestId("link-bytes")).toHaveText(/\(\d+\)$/);
    await expect(page.getByTestId("link-banner")).toBeHidden();

    // emit dies: communication lost after 3 s of silence, shown within 3.5 s. The page notes
    // when it raises the banner: the time is the page's, not that of Playwright's next look
    // (which polls, and waits longer still while SwiftShader draws a frame)
    await page.getByTestId("link-banner").evaluate((banner: HTMLElement) => {
      const seen = new MutationObserver(() => {
        if (banner.hidden) return;
        banner.dataset.shownAt = String(Date.now());
        seen.disconnect();
      });
      seen.observe(banner, { attributes: true, attributeFilter: ["hidden"] });
    });
    kill(emits[0]);
    const killed = Date.now();
    await expect(page.getByTestId("link-banner")).toBeVisible({ timeout: 10_000 });
    const shown = (Number(await page.getByTestId("link-banner").getAttribute("data-shown-at")) - killed) / 1000;
    expect(shown).toBeGreaterThan(2.5);
    expect(shown).toBeLessThan(3.5);
    await expect(page.getByTestId("link-banner")).toContainText("Communication lost: no message from bluerov");
    console.log(`banner ${shown.toFixed(2)} s after emit was killed`);

    // emit is back: the first message clears it
    emits.push(emit(udp));
    await expect(page.getByTestId("link-banner")).toBeHidden({ timeout: 60_000 });
    await expect(page.getByTestId("link-state")).toHaveText("running");
  } finally {
    for (const e of emits) kill(e);
    kill(server);
  }
});
