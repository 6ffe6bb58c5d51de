import { defineConfig } from "vitest/config";

// The FastAPI server serves dist/ and answers every non-/api path with index.html, so the
// bundle uses absolute asset paths and the dev server proxies the API to a local backend.
const backend = process.env.UUVTWIN_BACKEND ?? "http://127.0.0.1:8000";

export default defineConfig({
  base: "/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    target: "es2022",
    chunkSizeWarningLimit: 900,
    reportCompressedSize: true,
    rollupOptions: {
      // bench.html is the scene benchmark's page (bench/bench_scene.mjs); it shares the
      // scene's chunk with the app, so the app's own bundle does not grow
      input: { index: "index.html", bench: "bench.html" },
    },
  },
  server: {
    proxy: {
      "/api": { target: backend, ws: true, changeOrigin: false },
    },
  },
  test: {
    include: ["test/**/*.test.ts"],
    environment: "node",
  },
});
