// Shared pieces of the browser tests: the static server, headless Debian chromium through
// playwright-core (flags of shared/TOOLCHAIN.md), pixel statistics of screenshots, the CLI.
import { spawn, execFileSync } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const ARTIFACTS = join(ROOT, 'target', 'browser-artifacts');
export const CLI = join(ROOT, 'target', 'release', 'repose');
mkdirSync(ARTIFACTS, { recursive: true });

const BASE_FLAGS = [
  '--headless',
  '--no-sandbox',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];
const GPU_FLAGS = ['--use-angle=swiftshader', '--enable-features=Vulkan', '--use-vulkan=swiftshader'];

/** webgpu: true adds --enable-unsafe-webgpu (WebGPU on SwiftShader); false leaves WebGL2 only. */
export async function launch({ webgpu = true } = {}) {
  const args = [...BASE_FLAGS, ...(webgpu ? ['--enable-unsafe-webgpu'] : []), ...GPU_FLAGS];
  return chromium.launch({ executablePath: '/usr/bin/chromium', headless: true, args });
}

/** Starts scripts/serve.mjs on a free port; returns {url, close()}. */
export function serve() {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, [join(ROOT, 'scripts', 'serve.mjs'), '0', process.env.REPOSE_WWW || join(ROOT, 'www')], {
      stdio: ['ignore', 'pipe', 'inherit'],
    });
    let out = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = /http:\/\/127\.0\.0\.1:\d+\//.exec(out);
      if (m) resolve({ url: m[0], close: () => child.kill('SIGTERM') });
    });
    child.on('exit', (code) => reject(new Error(`server exited with ${code}: ${out}`)));
  });
}

/** A new page that records console errors and page errors. */
export async function openPage(browser, url, { viewport = { width: 1280, height: 800 } } = {}) {
  const context = await browser.newContext({ viewport, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console.error: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
  await page.goto(url);
  return { page, context, problems };
}

export async function waitReady(page, timeout = 120000) {
  await page.waitForFunction(() => window.repose && window.repose.ready, null, { timeout });
  await page.evaluate(
    (t) =>
      Promise.race([
        window.repose.ready,
        new Promise((_, rej) => setTimeout(() => rej(new Error('repose.ready timed out')), t)),
      ]),
    timeout,
  );
}

/** Pixel statistics of a PNG (decoded in the page): share of pixels that differ from the corner colour. */
export async function pixelStats(page, png) {
  return page.evaluate(async (b64) => {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const bmp = await createImageBitmap(new Blob([bytes], { type: 'image/png' }));
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const g = c.getContext('2d');
    g.drawImage(bmp, 0, 0);
    const d = g.getImageData(0, 0, bmp.width, bmp.height).data;
    const bg = [d[0], d[1], d[2]];
    let differ = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      const dist = Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]);
      if (dist > 24) {
        differ++;
        // shading: distinct colours (4 bits per channel) among the foreground pixels
        colours.add((d[i] >> 4) * 256 + (d[i + 1] >> 4) * 16 + (d[i + 2] >> 4));
      }
    }
    return { width: bmp.width, height: bmp.height, background: bg, foreground: differ / (d.length / 4), colours: colours.size };
  }, png.toString('base64'));
}

/** Share of pixels that differ between two PNGs of the same size. */
export async function pixelDiff(page, a, b) {
  return page.evaluate(async ([a64, b64]) => {
    const load = async (s) => {
      const bin = atob(s);
      const bytes = new Uint8Array(bin.length);
      for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
      const bmp = await createImageBitmap(new Blob([bytes], { type: 'image/png' }));
      const c = new OffscreenCanvas(bmp.width, bmp.height);
      const g = c.getContext('2d');
      g.drawImage(bmp, 0, 0);
      return g.getImageData(0, 0, bmp.width, bmp.height).data;
    };
    const [da, db] = [await load(a64), await load(b64)];
    let n = 0;
    for (let i = 0; i < da.length; i += 4) {
      if (Math.abs(da[i] - db[i]) + Math.abs(da[i + 1] - db[i + 1]) + Math.abs(da[i + 2] - db[i + 2]) > 24) n++;
    }
    return n / (da.length / 4);
  }, [a.toString('base64'), b.toString('base64')]);
}

export function saveArtifact(name, data) {
  const path = join(ARTIFACTS, name);
  writeFileSync(path, data);
  return path;
}

export function cli(args) {
  return execFileSync(CLI, args, { cwd: ROOT, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
}

/** Node coordinates of a *NODE include (fixed width 8+16+16+16, or comma separated, or long format). */
export function parseNodes(text) {
  const out = [];
  let inNode = false;
  for (const line of text.split(/\r?\n/)) {
    if (line.startsWith('*')) {
      inNode = /^\*NODE\s*$/i.test(line.trim()) || /^\*NODE\s*%?$/i.test(line.trim());
      continue;
    }
    if (!inNode || line.startsWith('$') || !line.trim()) continue;
    let f;
    if (line.includes(',')) f = line.split(',').map((s) => s.trim());
    else if (line.length > 90) f = [line.slice(0, 20), line.slice(20, 40), line.slice(40, 60), line.slice(60, 80)];
    else f = [line.slice(0, 8), line.slice(8, 24), line.slice(24, 40), line.slice(40, 56)];
    out.push([Number(f[0]), Number(f[1]), Number(f[2]), Number(f[3])]);
  }
  return out;
}
