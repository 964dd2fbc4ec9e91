// Browser tests of the viewer (www/): headless Debian chromium driven by playwright-core, the coarse
// reference body. Run by `scripts/web.sh test` (after `scripts/web.sh build`). Screenshots are kept in
// target/browser-artifacts/.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { launch, serve, openPage, waitReady, pixelStats, pixelDiff, saveArtifact, cli, parseNodes, ROOT } from './harness.mjs';

const POSE = '#pose=knee_r.flexion:30,hip_l.abduction:15';
let server;
let gpu; // chromium with WebGPU (SwiftShader)
let gl; // chromium without WebGPU: the page must fall back to WebGL2

before(async () => {
  server = await serve();
  gpu = await launch({ webgpu: true });
  gl = await launch({ webgpu: false });
});
after(async () => {
  await gpu?.close();
  await gl?.close();
  server?.close();
});

const url = (q = '', frag = '') => `${server.url}?model=coarse${q}${frag}`;

async function canvasShot(page, name) {
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const png = await page.locator('#view').screenshot();
  saveArtifact(name, png);
  return png;
}

async function assertBody(page, name) {
  const png = await canvasShot(page, name);
  const s = await pixelStats(page, png);
  // The body covers a good part of the view and is shaded (many colours), not a flat clear colour.
  assert.ok(s.foreground > 0.03, `${name}: only ${(s.foreground * 100).toFixed(2)}% of the view differs from the background`);
  assert.ok(s.colours > 20, `${name}: only ${s.colours} distinct colours`);
  return s;
}

test('WebGPU: the coarse body renders (non-blank) with no console errors', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  assert.equal(await page.evaluate(() => window.repose.backend()), 'webgpu');
  await assertBody(page, 'webgpu-coarse.png');
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/webgpu-page.png') });
  const t = await page.evaluate(() => window.repose.timings());
  assert.ok(t.prepare > 0 && t.pose >= 0, `timings: ${JSON.stringify(t)}`);
  assert.equal(await page.locator('#banner').isVisible(), false, 'no banner in normal use');
  assert.deepEqual(problems, []);
  await context.close();
});

test('WebGL2 fallback: no WebGPU in the browser, the body still renders', async () => {
  const { page, context, problems } = await openPage(gl, url());
  await waitReady(page);
  assert.equal(await page.evaluate(() => window.repose.backend()), 'webgl');
  await assertBody(page, 'webgl-fallback-coarse.png');
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/webgl-page.png') });
  assert.deepEqual(problems, []);
  await context.close();
});

test('?backend=webgl forces WebGL2 where WebGPU exists', async () => {
  const { page, context, problems } = await openPage(gpu, url('&backend=webgl'));
  await waitReady(page);
  assert.equal(await page.evaluate(() => window.repose.backend()), 'webgl');
  await assertBody(page, 'webgl-forced-coarse.png');
  assert.deepEqual(problems, []);
  await context.close();
});

test('a slider change moves the mesh and the picture', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  await page.evaluate(() => window.repose.setPosture({}));
  const before = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  const shot0 = await canvasShot(page, 'slider-before.png');
  await page.evaluate(() => {
    const s = document.getElementById('m-knee_r-flexion');
    s.value = '60';
    s.dispatchEvent(new Event('input', { bubbles: true }));
    s.dispatchEvent(new Event('change', { bubbles: true }));
  });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const posture = await page.evaluate(() => window.repose.posture());
  assert.equal(posture.angles['knee_r.flexion'], 60);
  const afterPos = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  assert.equal(afterPos.length, before.length);
  let moved = 0;
  let maxd = 0;
  for (let i = 0; i < before.length; i += 3) {
    const d = Math.hypot(afterPos[i] - before[i], afterPos[i + 1] - before[i + 1], afterPos[i + 2] - before[i + 2]);
    if (d > 1e-6) moved++;
    maxd = Math.max(maxd, d);
  }
  assert.ok(moved > 100 && maxd > 50, `knee flexion 60 moved ${moved} nodes, at most ${maxd.toFixed(1)} mm`);
  const shot1 = await canvasShot(page, 'slider-knee60.png');
  const diff = await pixelDiff(page, shot0, shot1);
  assert.ok(diff > 0.002, `the picture changed in only ${(diff * 100).toFixed(3)}% of the pixels`);
  await page.waitForFunction(() => location.hash.includes('knee_r.flexion:60'));
  // the quality panel follows (debounced)
  await page.waitForFunction(() => document.getElementById('q-min_scaled_jacobian').textContent !== '–');
  assert.deepEqual(problems, []);
  await context.close();
});

test('a link with a posture fragment reproduces `repose pose` (positions 1e-4 mm, .k text, .glb bytes)', async () => {
  const k = join(tmpdir(), `repose-browser-${process.pid}.k`);
  const glb = join(tmpdir(), `repose-browser-${process.pid}.glb`);
  cli(['pose', 'www/models/coarse.glb', '--posture', POSE, '-o', k]);
  cli(['pose', 'www/models/coarse.glb', '--posture', POSE, '-o', glb]);
  const kText = readFileSync(k, 'utf8');
  const cliNodes = parseNodes(kText);
  const { page, context, problems } = await openPage(gpu, url('', POSE));
  await waitReady(page);
  assert.deepEqual((await page.evaluate(() => window.repose.posture())).angles, { 'knee_r.flexion': 30, 'hip_l.abduction': 15 });
  const pos = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  assert.equal(pos.length, cliNodes.length * 3, 'node count');
  let worst = 0;
  for (let i = 0; i < cliNodes.length; i++) {
    for (let c = 0; c < 3; c++) worst = Math.max(worst, Math.abs(pos[3 * i + c] - cliNodes[i][c + 1]));
  }
  assert.ok(worst <= 1e-4, `largest difference from the CLI: ${worst} mm`);
  const pageK = await page.evaluate(() => window.repose.exportNodesK());
  assert.ok(pageK === kText, 'exportNodesK() equals the CLI .k text');
  const pageGlb = Buffer.from(await page.evaluate(() => Array.from(window.repose.exportGlb())));
  const cliGlb = readFileSync(glb);
  assert.equal(pageGlb.length, cliGlb.length, 'glb length');
  assert.ok(pageGlb.equals(cliGlb), 'exportGlb() equals the CLI .glb bytes');
  await canvasShot(page, 'link-knee30-hip15.png');
  assert.deepEqual(problems, []);
  await context.close();
});

test('a link with an unknown motion and a bad value opens with the rest applied and a message', async () => {
  const { page, context } = await openPage(gpu, url('', '#pose=knee_r.flexion:20,elbow_x.flexion:5,hip_r.flexion:abc'));
  await waitReady(page);
  const angles = (await page.evaluate(() => window.repose.posture())).angles;
  assert.equal(angles['knee_r.flexion'], 20);
  assert.equal(angles['hip_r.flexion'] ?? 0, 0);
  const banner = page.locator('#banner');
  await banner.waitFor({ state: 'visible' });
  const text = await banner.textContent();
  assert.match(text, /elbow_x\.flexion/);
  assert.match(text, /hip_r\.flexion/);
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/bad-link.png') });
  await context.close();
});

test('a bad file shows an error in the page and the model stays', async () => {
  const { page, context } = await openPage(gpu, url());
  await waitReady(page);
  await page.locator('#file-input').setInputFiles({ name: 'broken.glb', mimeType: 'model/gltf-binary', buffer: Buffer.from('this is not a glTF file at all') });
  const banner = page.locator('#banner');
  await banner.waitFor({ state: 'visible' });
  assert.match(await banner.textContent(), /broken\.glb/);
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/bad-file.png') });
  // still usable
  await page.evaluate(() => window.repose.setPosture({ 'knee_l.flexion': 10 }));
  assert.equal((await page.evaluate(() => window.repose.posture())).angles['knee_l.flexion'], 10);
  // a file that is no model at all
  await page.locator('#file-input').setInputFiles({ name: 'notes.txt', mimeType: 'text/plain', buffer: Buffer.from('hello') });
  await page.waitForFunction(() => document.getElementById('banner-text').textContent.includes('notes.txt'));
  await context.close();
});

test('sliders work from the keyboard; undo and redo', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  const slider = page.locator('#m-elbow_l-flexion');
  await slider.focus();
  const outline = await slider.evaluate((el) => getComputedStyle(el).outlineStyle);
  assert.notEqual(outline, 'none', 'a focused slider shows an outline');
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowRight');
  await page.waitForFunction(() => (window.repose.posture().angles['elbow_l.flexion'] ?? 0) > 0);
  const v = (await page.evaluate(() => window.repose.posture())).angles['elbow_l.flexion'];
  assert.ok(v > 0, `elbow_l.flexion after ArrowRight: ${v}`);
  await page.waitForFunction((deg) => location.hash.includes(`elbow_l.flexion:${deg}`), v);
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/keyboard-focus.png') });
  // the label names the slider
  const label = await page.locator('label[for="m-elbow_l-flexion"]').textContent();
  assert.match(label, /Flexion/i);
  await page.keyboard.press('Tab'); // the number field: focus leaves the slider
  await page.keyboard.press('Shift+Tab');
  await page.keyboard.press('Control+z');
  await page.waitForFunction(() => (window.repose.posture().angles['elbow_l.flexion'] ?? 0) < 1);
  await page.keyboard.press('Control+Shift+z');
  await page.waitForFunction((deg) => window.repose.posture().angles['elbow_l.flexion'] === deg, v);
  assert.deepEqual(problems, []);
  await context.close();
});

test('presets, mirror and the teaching panel', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  const presets = await page.locator('#preset option').allTextContents();
  assert.ok(presets.some((p) => /seated/.test(p)), `presets: ${presets}`);
  await page.selectOption('#preset', 'seated_occupant');
  const seated = (await page.evaluate(() => window.repose.posture())).angles;
  assert.equal(seated['knee_r.flexion'], 90);
  await page.evaluate(() => window.repose.setPosture({ 'shoulder_r.abduction': 40 }));
  await page.click('#mirror');
  const m = (await page.evaluate(() => window.repose.posture())).angles;
  assert.deepEqual(m, { 'shoulder_l.abduction': 40 });
  await page.locator('#m-shoulder_l-abduction').focus();
  await page.waitForFunction(() => document.getElementById('teach-body').textContent.includes('shoulder_l.abduction'));
  await canvasShot(page, 'teaching-shoulder.png');
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/teaching-page.png') });
  const q = await page.evaluate(() => window.repose.quality());
  for (const key of ['min_jacobian', 'min_scaled_jacobian', 'max_warpage', 'inverted', 'min_time_step']) assert.ok(key in q, key);
  assert.deepEqual(problems, []);
  await context.close();
});
