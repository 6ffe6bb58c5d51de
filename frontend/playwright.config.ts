import { defineConfig } from "@playwright/test";
import { execFileSync } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";

// One real server for the run, on a free loopback port, with a fresh data folder. The config
// is evaluated again in each worker; the environment carries the first choice to them.
if (!process.env.UUVTWIN_E2E_PORT) {
  process.env.UUVTWIN_E2E_PORT = execFileSync(
    process.execPath,
    ["-e", "const s=require('net').createServer().listen(0,'127.0.0.1',()=>{process.stdout.write(String(s.address().port));s.close()})"],
    { encoding: "utf8" },
  ).trim();
}
if (!process.env.UUVTWIN_E2E_DATA) process.env.UUVTWIN_E2E_DATA = mkdtempSync(path.join(tmpdir(), "uuvtwin-e2e-"));
const port = process.env.UUVTWIN_E2E_PORT;
const data = process.env.UUVTWIN_E2E_DATA;
const chromium = process.env.CHROMIUM ?? "/usr/bin/chromium";

export default defineConfig({
  testDir: "e2e",
  globalSetup: "./e2e/global-setup.ts",
  // one server and two cores: tests run one at a time
  workers: 1,
  fullyParallel: false,
  timeout: 120_000,
  expect: { timeout: 20_000 },
  reporter: [["list"]],
  outputDir: "test-results",
  use: {
    baseURL: `http://127.0.0.1:${port}`,
    viewport: { width: 1280, height: 720 },
    browserName: "chromium",
    launchOptions: {
      executablePath: chromium,
      // WebGL on the CPU: headless Chromium has no GPU here
      args: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
    },
    trace: "off",
    screenshot: "only-on-failure",
  },
  webServer: {
    command: `uv run --frozen --project ../backend uuvtwin serve --host 127.0.0.1 --port ${port} --data ${data} --frontend ../frontend/dist --no-demo`,
    url: `http://127.0.0.1:${port}/api/health`,
    timeout: 180_000,
    reuseExistingServer: false,
    stdout: "ignore",
    stderr: "ignore",
  },
});
