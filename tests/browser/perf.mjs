#!/usr/bin/env node
// Browser timings of the viewer: prepare (in the worker), pose update per slider move and frame time,
// for the coarse and standard reference bodies, on WebGPU and WebGL2. Headless Debian chromium renders
// in software here (SwiftShader), so frame times are CPU-rendering figures, not a GPU's.
// Writes target/browser-artifacts/perf.json and prints a table. Run: scripts/web.sh perf [coarse|standard ...]
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { launch, serve, openPage, waitReady, ARTIFACTS } from './harness.mjs';

const models = process.argv.slice(2).length ? process.argv.slice(2) : ['coarse', 'standard'];
const backends = ['webgpu', 'webgl'];
const MOVES = 40;

const median = (a) => {
  const s = a.filter(Number.isFinite).sort((x, y) => x - y);
  if (!s.length) return null;
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

const server = await serve();
const rows = [];
try {
  for (const backend of backends) {
    // WebGL2: a browser without WebGPU (the fallback path users without WebGPU take).
    const browser = await launch({ webgpu: backend === 'webgpu' });
    try {
      for (const model of models) {
        const { page, context, problems } = await openPage(browser, `${server.url}?model=${model}`);
        const t0 = Date.now();
        await waitReady(page, 600000);
        const wall = Date.now() - t0;
        const got = await page.evaluate(() => window.repose.backend());
        const t = await page.evaluate(() => window.repose.timings());
        const bench = await page.evaluate((n) => window.repose.benchSlider('knee_r.flexion', n, 0, 40), MOVES);
        const info = await page.evaluate(() => ({ nodes: window.repose.info().nodes, elements: window.repose.info().elements }));
        // quality after a posture change (the page debounces it; here called at once)
        const q = await page.evaluate(() => {
          window.repose.setPosture({ 'knee_r.flexion': 10 });
          const t = performance.now();
          const r = window.repose.quality();
          return { evaluated: r.evaluated_ms, call: performance.now() - t };
        });
        // "Refine for export" at knee flexion 90 deg (stepped by 10 deg, untangled; wasm is one
        // thread, so the two candidates of the refinement run one after the other)
        const refine = await page.evaluate(async () => {
          window.repose.setPosture({ 'knee_r.flexion': 90 });
          const t = performance.now();
          const s = await window.repose.refine(10);
          return { ms: performance.now() - t, steps: s.steps, relaxed: s.relaxed };
        });
        const row = {
          model,
          backend: got,
          nodes: info.nodes,
          elements: info.elements,
          open_to_ready_ms: wall,
          load_ms: t.load,
          prepare_ms: t.prepare,
          prepare_worker_ms: t.prepareWorker ?? null,
          pose_ms_median: median(bench.pose),
          frame_work_ms_median: median(bench.work),
          frame_interval_ms_median: median(bench.interval),
          quality_ms: q.evaluated,
          quality_call_ms: q.call,
          refine_knee90_ms: refine.ms,
          refine_relaxed: refine.relaxed,
          console_errors: problems.length,
        };
        rows.push(row);
        console.error(JSON.stringify(row));
        await context.close();
      }
    } finally {
      await browser.close();
    }
  }
} finally {
  server.close();
}

const out = {
  note: 'headless Debian chromium, software rendering (SwiftShader) on this machine; pose = WebHandle.pose() per slider move (forward kinematics + blend table + position upload); frame work = JS time of the animation frame (set_angle + pose + render); frame interval = time between consecutive animation frames while a slider moves every frame',
  chromium: 'see chromium --version',
  rows,
};
writeFileSync(join(ARTIFACTS, 'perf.json'), `${JSON.stringify(out, null, 2)}\n`);
const f = (v) => (v === null || v === undefined ? '–' : v < 10 ? v.toFixed(2) : v.toFixed(0));
console.log('| model | backend | nodes | load ms | prepare ms | pose ms | frame work ms | frame interval ms | quality ms | refine knee 90 ms |');
console.log('|---|---|---:|---:|---:|---:|---:|---:|---:|---:|');
for (const r of rows) {
  console.log(`| ${r.model} | ${r.backend} | ${r.nodes} | ${f(r.load_ms)} | ${f(r.prepare_ms)} | ${f(r.pose_ms_median)} | ${f(r.frame_work_ms_median)} | ${f(r.frame_interval_ms_median)} | ${f(r.quality_ms)} | ${f(r.refine_knee90_ms)} |`);
}
