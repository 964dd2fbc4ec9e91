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
  assert.ok(s.colours > 12, `${name}: only ${s.colours} distinct colours in the body (flat, not shaded?)`);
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

test('slider moves upload only the nodes that moved, and the picture is what a full upload draws', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  // Each move poses again and uploads only the nodes on segments that moved.
  for (const angles of [{ 'knee_r.flexion': 20 }, { 'knee_r.flexion': 45 }, { 'knee_r.flexion': 45, 'elbow_l.flexion': 60 }]) {
    await page.evaluate((a) => window.repose.setPosture(a), angles);
  }
  const moved = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  const partial = await canvasShot(page, 'upload-partial.png');
  // Rotation-aware on and off poses every node and uploads them all: the same positions, drawn.
  const toggle = (on) =>
    page.evaluate((v) => {
      const c = document.getElementById('rotation-aware');
      c.checked = v;
      c.dispatchEvent(new Event('change', { bubbles: true }));
    }, on);
  await toggle(true);
  const aware = await canvasShot(page, 'upload-rotation-aware.png');
  await toggle(false);
  const full = await canvasShot(page, 'upload-full.png');
  assert.deepEqual(await page.evaluate(() => Array.from(window.repose.nodePositions())), moved);
  assert.ok((await pixelDiff(page, partial, aware)) > 0, 'rotation-aware draws another pose (the test sees a change)');
  assert.equal(await pixelDiff(page, partial, full), 0, 'partial uploads draw what a full upload draws');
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

test('a failed prepare shows an error and the model stays poseable (tissue rigid)', async () => {
  const { mkdtempSync, writeFileSync } = await import('node:fs');
  const dir = mkdtempSync(join(tmpdir(), 'repose-badprep-'));
  cli(['body', '--level', 'coarse', '-o', join(dir, 'body.k')]);
  // A binding segment that no joint moves: the model loads, its preparation is refused.
  const binding = JSON.parse(readFileSync(join(dir, 'body.binding.json'), 'utf8'));
  binding.segments.tail = { parts: [2] };
  writeFileSync(join(dir, 'body.binding.json'), JSON.stringify(binding));
  const { page, context } = await openPage(gpu, url());
  await waitReady(page);
  await page.locator('#file-input').setInputFiles([join(dir, 'body.k'), join(dir, 'body.binding.json')]);
  await page.waitForFunction(() => /Prepare failed/.test(document.getElementById('banner-text').textContent), null, { timeout: 120000 });
  const text = await page.locator('#banner-text').textContent();
  assert.match(text, /tail/);
  assert.equal(await page.evaluate(() => window.repose.info().prepared), false);
  const before = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  await page.evaluate(() => window.repose.setPosture({ 'elbow_r.flexion': 40 }));
  const after = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  assert.ok(after.some((v, i) => v !== before[i]), 'the bones still move');
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/failed-prepare.png') });
  await context.close();
});

test('a lost WebGL2 context shows an error in the page', async () => {
  const { page, context } = await openPage(gl, url('&backend=webgl'));
  await waitReady(page);
  assert.equal(await page.evaluate(() => window.repose.backend()), 'webgl');
  await page.evaluate(() => document.getElementById('view').getContext('webgl2').getExtension('WEBGL_lose_context').loseContext());
  await page.waitForFunction(() => /context was lost/.test(document.getElementById('banner-text').textContent), null, { timeout: 30000 });
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/lost-context.png') });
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
  // The presets count from the anatomical position: on the A-pose body the sliders take its
  // reference posture off (the knee, a hinge, exactly; the shoulders, solved for, come down from
  // their 42 deg of abduction).
  const reference = (await page.evaluate(() => window.repose.info())).reference;
  assert.ok(Math.abs(seated['knee_r.flexion'] - (90 - reference['knee_r.flexion'])) < 1e-3, `seated knee ${seated['knee_r.flexion']}`);
  assert.ok(reference['shoulder_r.abduction'] > 40 && seated['shoulder_r.abduction'] < -30, `seated shoulder ${seated['shoulder_r.abduction']}`);
  await page.evaluate(() => window.repose.setPosture({ 'shoulder_r.abduction': 40 }));
  await page.click('#mirror');
  const m = (await page.evaluate(() => window.repose.posture())).angles;
  assert.deepEqual(m, { 'shoulder_l.abduction': 40 });
  await page.locator('#m-shoulder_l-abduction').focus();
  await page.waitForFunction(() => document.getElementById('teach-body').textContent.includes('shoulder_l.abduction'));
  // Normal ranges are anatomical: from the A-pose body's reference posture, shoulder abduction's
  // 0-180 deg runs from minus the reference abduction to 180 minus it.
  const rangeText = await page.locator('.motion[data-motion="shoulder_l.abduction"] .range').textContent();
  const [lo, hi] = rangeText.replace('°', '').split('…').map(Number);
  assert.ok(lo < -20 && Math.abs(hi - lo - 180) < 0.11, `shoulder_l.abduction from the reference posture: ${rangeText}`);
  assert.match(await page.locator('#teach-body').textContent(), /from here/);
  await canvasShot(page, 'teaching-shoulder.png');
  await page.screenshot({ path: join(ROOT, 'target/browser-artifacts/teaching-page.png') });
  const q = await page.evaluate(() => window.repose.quality());
  for (const key of ['min_jacobian', 'min_scaled_jacobian', 'max_warpage', 'inverted', 'min_time_step']) assert.ok(key in q, key);
  assert.deepEqual(problems, []);
  await context.close();
});

test('high-DPI: the canvas has device pixels and follows a window resize', async () => {
  const context = await gpu.newContext({ viewport: { width: 1100, height: 720 }, deviceScaleFactor: 2 });
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => m.type() === 'error' && problems.push(m.text()));
  page.on('pageerror', (e) => problems.push(e.message));
  await page.goto(url());
  await waitReady(page);
  const size = () =>
    page.evaluate(() => {
      const c = document.getElementById('view');
      return { w: c.width, h: c.height, cw: c.clientWidth, ch: c.clientHeight, dpr: devicePixelRatio };
    });
  let s = await size();
  assert.equal(s.dpr, 2);
  assert.ok(Math.abs(s.w - s.cw * 2) <= 2 && Math.abs(s.h - s.ch * 2) <= 2, `canvas ${s.w}x${s.h} for ${s.cw}x${s.ch} CSS px at DPR 2`);
  await page.setViewportSize({ width: 900, height: 600 });
  await page.waitForFunction((old) => document.getElementById('view').clientWidth !== old, s.cw);
  await page.waitForFunction(() => {
    const c = document.getElementById('view');
    return Math.abs(c.width - c.clientWidth * 2) <= 2;
  });
  s = await size();
  assert.ok(Math.abs(s.h - s.ch * 2) <= 2, `after resize: canvas ${s.w}x${s.h} for ${s.cw}x${s.ch}`);
  await assertBody(page, 'webgpu-dpr2-resized.png');
  assert.deepEqual(problems, []);
  await context.close();
});

/** Node and element counts of the coarse body, as `repose info` reads them. */
function coarseCounts() {
  const text = cli(['info', 'www/models/coarse.glb']);
  const count = (what) => Number((text.match(new RegExp(`^\\s*${what}\\s+(\\d+)`, 'm')) || [])[1]);
  return { nodes: count('nodes'), elements: count('elements') };
}

test('?model=<url of a .glb> loads that model', async () => {
  const { page, context, problems } = await openPage(gpu, `${server.url}?model=${encodeURIComponent('models/coarse.glb')}#pose=elbow_r.flexion:45`);
  await waitReady(page);
  const info = await page.evaluate(() => window.repose.info());
  assert.equal(info.nodes, coarseCounts().nodes);
  assert.ok(info.nodes > 20000);
  assert.equal((await page.evaluate(() => window.repose.posture())).angles['elbow_r.flexion'], 45);
  assert.match(await page.locator('#model-picker').inputValue(), /coarse\.glb/);
  assert.deepEqual(problems, []);
  await context.close();
});

test('exports download: glb, *NODE, posture, quality CSV, PNG of the view', async () => {
  const { page, context, problems } = await openPage(gpu, url('', '#pose=knee_l.flexion:25'));
  await waitReady(page);
  const grab = async (id) => {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click(id)]);
    const path = await dl.path();
    return { name: dl.suggestedFilename(), bytes: readFileSync(path) };
  };
  const glb = await grab('#ex-glb');
  assert.match(glb.name, /\.glb$/);
  assert.ok(glb.bytes.equals(Buffer.from(await page.evaluate(() => Array.from(window.repose.exportGlb())))));
  const k = await grab('#ex-k');
  assert.equal(k.bytes.toString('utf8'), await page.evaluate(() => window.repose.exportNodesK()));
  const posture = await grab('#ex-posture');
  assert.deepEqual(JSON.parse(posture.bytes.toString('utf8')).angles, { 'knee_l.flexion': 25 });
  const csv = await grab('#ex-csv');
  const lines = csv.bytes.toString('utf8').trim().split('\n');
  assert.match(lines[0], /scaled_jacobian/);
  assert.equal(lines.length - 1, coarseCounts().elements, 'one row per element');
  const png = await grab('#ex-png');
  assert.match(png.name, /\.png$/);
  saveArtifact('export-view.png', png.bytes);
  const st = await pixelStats(page, png.bytes);
  assert.ok(st.foreground > 0.03, `the exported PNG is blank (${st.foreground})`);
  assert.equal(await page.locator('#ex-deck').isVisible(), false, 'no deck export for a glb');
  assert.deepEqual(problems, []);
  await context.close();
});

test('animate through range moves the motion and comes back', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  await page.locator('#m-wrist_r-radial_deviation').focus();
  await page.click('#animate');
  await page.waitForFunction(() => Math.abs(window.repose.posture().angles['wrist_r.radial_deviation'] ?? 0) > 5, null, { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('animate').textContent.includes('Animate'), null, { timeout: 30000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  assert.equal((await page.evaluate(() => window.repose.posture())).angles['wrist_r.radial_deviation'] ?? 0, 0);
  assert.deepEqual(problems, []);
  await context.close();
});

test('an LS-DYNA deck with an include and a binding opens; the whole-deck export equals `repose pose --deck`', async () => {
  const { mkdtempSync, mkdirSync, writeFileSync, readdirSync } = await import('node:fs');
  const dir = mkdtempSync(join(tmpdir(), 'repose-deck-'));
  cli(['body', '--level', 'coarse', '-o', join(dir, 'body.k')]);
  // Split the node block into an include under a sub-folder, as HBM decks do.
  const lines = readFileSync(join(dir, 'body.k'), 'utf8').split('\n');
  const s = lines.indexOf('*NODE');
  let e = s + 1;
  while (!lines[e].startsWith('*')) e++;
  mkdirSync(join(dir, 'in', 'mesh'), { recursive: true });
  writeFileSync(join(dir, 'in', 'main.k'), [...lines.slice(0, s), '*INCLUDE', 'mesh/nodes.k', ...lines.slice(e)].join('\n'));
  writeFileSync(join(dir, 'in', 'mesh', 'nodes.k'), ['*KEYWORD', ...lines.slice(s, e), '*END', ''].join('\n'));
  writeFileSync(join(dir, 'in', 'main.binding.json'), readFileSync(join(dir, 'body.binding.json')));
  const pose = '#pose=knee_r.flexion:20,shoulder_l.abduction:30';
  cli(['pose', join(dir, 'in', 'main.k'), '--posture', pose, '--deck', '-o', join(dir, 'out', 'main.k')]);
  const cliFiles = {};
  const walk = (d, prefix = '') => {
    for (const f of readdirSync(d, { withFileTypes: true })) {
      if (f.isDirectory()) walk(join(d, f.name), `${prefix}${f.name}/`);
      else cliFiles[`${prefix}${f.name}`] = readFileSync(join(d, f.name));
    }
  };
  walk(join(dir, 'out'));

  const { page, context, problems } = await openPage(gpu, url('', pose));
  await waitReady(page);
  await page.locator('#file-input').setInputFiles([join(dir, 'in', 'main.k'), join(dir, 'in', 'mesh', 'nodes.k'), join(dir, 'in', 'main.binding.json')]);
  await page.waitForFunction(() => /main\.k: ready/.test(document.getElementById('status').textContent), null, { timeout: 120000 });
  assert.equal(await page.locator('#ex-deck').isVisible(), true);
  assert.deepEqual((await page.evaluate(() => window.repose.posture())).angles, { 'knee_r.flexion': 20, 'shoulder_l.abduction': 30 });
  const pageFiles = await page.evaluate(() => {
    const out = {};
    for (const [name, bytes] of window.repose.exportDeck()) {
      let s = '';
      for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
      out[name] = btoa(s);
    }
    return out;
  });
  assert.deepEqual(Object.keys(pageFiles).sort(), Object.keys(cliFiles).filter((n) => !n.endsWith('.json')).sort());
  for (const [name, b64] of Object.entries(pageFiles)) {
    assert.ok(Buffer.from(b64, 'base64').equals(cliFiles[name]), `${name} equals the CLI's`);
  }
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#ex-deck')]);
  assert.match(dl.suggestedFilename(), /\.zip$/);
  await canvasShot(page, 'deck-posed.png');
  assert.deepEqual(problems, []);
  await context.close();
});

test('offline once loaded: the page opens again without the network', async () => {
  const { page, context, problems } = await openPage(gpu, url());
  await waitReady(page);
  // The service worker takes control after the first load; the second load fills its cache.
  await page.evaluate(() => navigator.serviceWorker.ready);
  await page.reload();
  await page.waitForFunction(() => !!navigator.serviceWorker.controller);
  await waitReady(page);
  // the cache writes finish (the wasm and the model are the last and largest)
  await page.evaluate(async () => {
    const names = [location.href, 'main.js', 'worker.js', 'pkg/repose.js', 'pkg/repose_bg.wasm', 'models/coarse.glb'];
    for (let i = 0; i < 200; i++) {
      const c = await caches.open('repose-viewer-v1');
      const hits = await Promise.all(names.map((n) => c.match(new URL(n, location.href).href)));
      if (hits.every(Boolean)) return;
      await new Promise((r) => setTimeout(r, 100));
    }
    throw new Error('the service worker did not cache the page');
  });
  await context.setOffline(true);
  await page.goto(url('', '#pose=knee_r.flexion:15'));
  await waitReady(page);
  assert.equal((await page.evaluate(() => window.repose.posture())).angles['knee_r.flexion'], 15);
  await assertBody(page, 'offline-reload.png');
  await context.setOffline(false);
  assert.deepEqual(problems, []);
  await context.close();
});

test('the rotation-aware toggle poses as `repose pose --rotation-aware`', async () => {
  const pose = '#pose=knee_r.flexion:40,elbow_l.flexion:60';
  const k = join(tmpdir(), `repose-browser-ra-${process.pid}.k`);
  cli(['pose', 'www/models/coarse.glb', '--posture', pose, '--rotation-aware', '-o', k]);
  const cliNodes = parseNodes(readFileSync(k, 'utf8'));
  const { page, context, problems } = await openPage(gpu, url('', pose));
  await waitReady(page);
  const plain = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  await page.locator('#rotation-aware').check();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const pos = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  let worst = 0;
  let changed = 0;
  for (let i = 0; i < cliNodes.length; i++) {
    for (let c = 0; c < 3; c++) {
      worst = Math.max(worst, Math.abs(pos[3 * i + c] - cliNodes[i][c + 1]));
      if (Math.abs(pos[3 * i + c] - plain[3 * i + c]) > 1e-6) changed++;
    }
  }
  assert.ok(changed > 0, 'the toggle changes the soft tissue');
  assert.ok(worst <= 1e-4, `largest difference from the CLI's --rotation-aware: ${worst} mm`);
  assert.deepEqual(problems, []);
  await context.close();
});

test('"Refine for export" equals `repose pose --stepped 10 --untangle`, and a later change drops it', async () => {
  const pose = '#pose=knee_r.flexion:70';
  const k = join(tmpdir(), `repose-browser-refine-${process.pid}.k`);
  const out = cli(['pose', 'www/models/coarse.glb', '--posture', pose, '--stepped', '10', '--untangle', '-o', k]);
  const kText = readFileSync(k, 'utf8');
  const { page, context, problems } = await openPage(gpu, url('', pose));
  await waitReady(page);
  const plainK = await page.evaluate(() => window.repose.exportNodesK());
  assert.notEqual(plainK, kText, 'refining changes the mesh at knee 70');
  const summary = await page.evaluate(() => window.repose.refine(10));
  assert.equal(summary.steps, 7);
  assert.equal(summary.rotation_aware, false, 'the first kriged try is kept');
  assert.ok(summary.inverted_after <= summary.inverted_before, JSON.stringify(summary));
  assert.match(String(out), new RegExp(`inverted ${summary.inverted_before} -> ${summary.inverted_after}`));
  assert.match(await page.locator('#refine-state').textContent(), /Refined in 7 steps/);
  const refinedK = await page.evaluate(() => window.repose.exportNodesK());
  assert.ok(refinedK === kText, 'the refined *NODE export equals the CLI .k text');
  await page.evaluate(() => window.repose.setPosture({ 'knee_r.flexion': 69 }));
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  assert.match(await page.locator('#refine-state').textContent(), /posture changed/);
  assert.notEqual(await page.evaluate(() => window.repose.exportNodesK()), kText);
  assert.deepEqual(problems, []);
  await context.close();
});

test('a glb prepared by `repose prepare` opens ready to pose, without the worker', async () => {
  const pose = '#pose=knee_r.flexion:30';
  const prepared = join(tmpdir(), `repose-browser-prepared-${process.pid}.glb`);
  const k = join(tmpdir(), `repose-browser-prepared-${process.pid}.k`);
  cli(['prepare', 'www/models/coarse.glb', '-o', prepared]);
  cli(['pose', prepared, '--posture', pose, '-o', k]);
  const cliNodes = parseNodes(readFileSync(k, 'utf8'));
  const { page, context, problems } = await openPage(gpu, url('', pose));
  await waitReady(page);
  await page.locator('#file-input').setInputFiles(prepared);
  await page.waitForFunction((n) => document.getElementById('status').textContent.startsWith(`${n}: ready`), prepared.split('/').pop(), { timeout: 60000 });
  const t = await page.evaluate(() => window.repose.timings());
  assert.equal(t.prepare, null, 'no prepare in the worker');
  assert.equal((await page.evaluate(() => window.repose.info())).prepared, true);
  const pos = await page.evaluate(() => Array.from(window.repose.nodePositions()));
  let worst = 0;
  for (let i = 0; i < cliNodes.length; i++) {
    for (let c = 0; c < 3; c++) worst = Math.max(worst, Math.abs(pos[3 * i + c] - cliNodes[i][c + 1]));
  }
  assert.ok(worst <= 1e-4, `largest difference from the CLI: ${worst} mm`);
  assert.equal(await page.locator('#banner').isVisible(), false);
  assert.deepEqual(problems, []);
  await context.close();
});
