// A real patina-server (with one supervised patina-bake worker) on 127.0.0.1 over a fresh data
// directory, and headless Debian Chromium driven by playwright-core (SwiftShader, no GPU), for
// the web client's end-to-end tests and benchmarks. Paths come from the environment that
// tests/e2e/CMakeLists.txt sets (PATINA_SERVER, PATINA_WEB_DIST, PATINA_ARTIFACTS), with
// defaults for a run from the repo root against build/.
import { execFileSync, spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), '../..');
const require = createRequire(path.join(root, 'web-client/package.json'));

export const paths = {
  root,
  server: process.env.PATINA_SERVER ?? path.join(root, 'build/bin/patina-server'),
  web: process.env.PATINA_WEB_DIST ?? path.join(root, 'web-client/dist'),
  artifacts: process.env.PATINA_ARTIFACTS ?? path.join(root, 'build/test-artifacts'),
  shared: path.join(root, '../shared/data'),
  chromium: process.env.PATINA_CHROMIUM ?? '/usr/bin/chromium',
};

/** Fails with a message naming what is missing (never skips). */
export function requireFiles() {
  const need = [
    [paths.server, 'patina-server (build it: cmake --build build --target patina-server patina-bake)'],
    [path.join(paths.web, 'index.html'), 'web-client/dist (cd web-client && npm ci && npm run build)'],
    [path.join(paths.web, 'view.html'), 'web-client/dist/view.html'],
    [path.join(paths.shared, 'igea.ply'), '../shared/data/igea.ply (the shared test data)'],
    [path.join(paths.shared, 'stanford-bunny.obj'), '../shared/data/stanford-bunny.obj'],
    [paths.chromium, 'Debian chromium (apt-get install chromium)'],
  ];
  for (const [file, what] of need) {
    if (!fs.existsSync(file)) throw new Error(`missing ${file}: ${what}`);
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export class PatinaServer {
  /** workers: patina-bake processes; web: the bundle it serves (default paths.web); args: more server flags. */
  constructor({ workers = 1, web = paths.web, args = [] } = {}) {
    this.workers = workers;
    this.web = web;
    this.args = args;
    this.token = `e2e-admin-${process.pid}-${Date.now()}`;
    this.dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-'));
    this.log = '';
  }

  async start() {
    for (let attempt = 0; attempt < 5; ++attempt) {
      this.port = 20000 + Math.floor(Math.random() * 20000);
      this.process = spawn(paths.server, ['--data', this.dataDir, '--port', String(this.port), '--workers', String(this.workers), '--web', this.web, ...this.args], {
        env: { ...process.env, PATINA_ADMIN_TOKEN: this.token },
        stdio: ['ignore', 'pipe', 'pipe'],
      });
      this.process.stdout.on('data', (d) => (this.log += d));
      this.process.stderr.on('data', (d) => (this.log += d));
      const exited = new Promise((r) => this.process.once('exit', (code) => r(code)));
      const deadline = Date.now() + 15000;
      let code = null;
      exited.then((c) => (code = c));
      while (Date.now() < deadline && code === null) {
        try {
          const r = await fetch(`${this.url}/api/health`);
          if (r.ok) return this;
        } catch {
          // not listening yet
        }
        await sleep(100);
      }
      if (code === null) {
        this.process.kill('SIGKILL');
        throw new Error(`patina-server did not answer /api/health within 15 s:\n${this.log}`);
      }
      if (!/address|in use|bind/i.test(this.log)) throw new Error(`patina-server exited with ${code}:\n${this.log}`);
    }
    throw new Error(`patina-server could not bind a port:\n${this.log}`);
  }

  get url() {
    return `http://127.0.0.1:${this.port}`;
  }

  async api(method, p, body, headers = {}) {
    const r = await fetch(`${this.url}${p}`, {
      method,
      headers: { Authorization: `Bearer ${this.token}`, ...(body && !(body instanceof Uint8Array) ? { 'Content-Type': 'application/json' } : {}), ...headers },
      body: body instanceof Uint8Array ? body : body ? JSON.stringify(body) : undefined,
    });
    const text = await r.text();
    if (!r.ok) throw new Error(`${method} ${p}: ${r.status} ${text}`);
    return text ? JSON.parse(text) : null;
  }

  /** Uploads a file as tus 1.0 in 1 MiB pieces (as the upload page does); returns the upload id. */
  async tusUpload(file) {
    const bytes = new Uint8Array(fs.readFileSync(file));
    const created = await fetch(`${this.url}/api/uploads`, {
      method: 'POST',
      headers: { Authorization: `Bearer ${this.token}`, 'Tus-Resumable': '1.0.0', 'Upload-Length': String(bytes.length),
        'Upload-Metadata': `filename ${Buffer.from(path.basename(file)).toString('base64')}` },
    });
    if (created.status !== 201) throw new Error(`POST /api/uploads: ${created.status} ${await created.text()}`);
    const location = created.headers.get('Location');
    for (let offset = 0; offset < bytes.length;) {
      const end = Math.min(bytes.length, offset + 1024 * 1024);
      const r = await fetch(`${this.url}${location}`, {
        method: 'PATCH',
        headers: { Authorization: `Bearer ${this.token}`, 'Tus-Resumable': '1.0.0', 'Upload-Offset': String(offset), 'Content-Type': 'application/offset+octet-stream' },
        body: bytes.subarray(offset, end),
      });
      if (r.status !== 204) throw new Error(`PATCH ${location}: ${r.status} ${await r.text()}`);
      offset = Number(r.headers.get('Upload-Offset'));
    }
    return location.split('/').pop();
  }

  /**
   * Creates a model, uploads its photos and cameras (when given: { photos: [file], cameras: file }),
   * uploads and attaches the mesh, waits for the bake; returns {model, job, seconds}.
   */
  async bake(name, meshFile, scene, timeoutMs = 90000, { photos = [], cameras } = {}) {
    const started = Date.now();
    const model = await this.api('POST', '/api/models', { name, scene });
    for (const photo of photos) {
      await this.api('PUT', `/api/models/${model.id}/photos/${encodeURIComponent(path.basename(photo))}`, new Uint8Array(fs.readFileSync(photo)));
    }
    if (cameras) await this.api('PUT', `/api/models/${model.id}/cameras`, new Uint8Array(fs.readFileSync(cameras)));
    const upload = await this.tusUpload(meshFile);
    const attached = await this.api('POST', `/api/models/${model.id}/attach`, { upload, as: 'mesh', filename: path.basename(meshFile) });
    for (;;) {
      const job = await this.api('GET', `/api/jobs/${attached.job}`);
      if (job.state === 'done') return { model: await this.api('GET', `/api/models/${model.id}`), job, seconds: (Date.now() - started) / 1000 };
      if (job.state === 'failed' || job.state === 'cancelled') throw new Error(`bake of ${name} ${job.state}: ${job.error}`);
      if (Date.now() - started > timeoutMs) throw new Error(`bake of ${name} still ${job.state} (${job.stage}) after ${timeoutMs} ms:\n${this.log}`);
      await sleep(250);
    }
  }

  /**
   * Bakes a mesh made by `patina-bake generate` ({kind, triangles, seed}) under `scene`, as bake()
   * does; the generated file is removed afterwards.
   */
  async bakeGenerated(name, { kind = 'relief', triangles = 20000, seed = 3 }, scene, timeoutMs = 90000) {
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-generated-'));
    try {
      const mesh = path.join(dir, `${kind}.ply`);
      execFileSync(path.join(path.dirname(paths.server), 'patina-bake'),
        ['generate', '--kind', kind, '--triangles', String(triangles), '--seed', String(seed), '--out', mesh]);
      return await this.bake(name, mesh, scene, timeoutMs);
    } finally {
      fs.rmSync(dir, { recursive: true, force: true });
    }
  }

  async stop() {
    if (this.process && this.process.exitCode === null) {
      const exited = new Promise((r) => this.process.once('exit', r));
      this.process.kill('SIGTERM');
      const timer = setTimeout(() => this.process.kill('SIGKILL'), 10000);
      await exited;
      clearTimeout(timer);
    }
    fs.rmSync(this.dataDir, { recursive: true, force: true });
  }
}

// Chromium 156 preloads its omnibox popup (a WebUI page: chrome://omnibox-popup.top-chrome, its
// own renderer process) for every new browser window, and each Playwright context opens one: on
// the 2-core test machine that renderer parses ~1 s of browser-UI script while our page loads.
// A user's browser has done it once, long before they open a model, so the harness turns it off
// (docs/benchmarks.md "Web client": time to first frame 714 -> 427 ms median with it off, one alternating run).
export const browserUiFlag = '--disable-features=WebUIOmniboxPopup,WebUIOmniboxAimPopup,WebUIOmniboxFullPopup';
export const chromiumArgs = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader', browserUiFlag];

export async function launchChromium(args = chromiumArgs) {
  const { chromium } = require('playwright-core');
  return chromium.launch({ executablePath: paths.chromium, args });
}

/**
 * A page that records console errors and page errors into `page.errors` (and WebGL errors,
 * which Chromium logs as console warnings, into `page.webglWarnings`). `contextOptions` go to
 * Playwright's newContext (e.g. {hasTouch: true}).
 */
export async function openPage(browser, viewport = { width: 960, height: 640 }, contextOptions = {}) {
  const context = await browser.newContext({ viewport, ...contextOptions });
  // page-side helpers the tests' page.evaluate bodies share (a function passed to evaluate is
  // serialised alone, so it cannot import): the main canvas's pixels and waiting for frames
  await context.addInitScript(() => {
    window.patinaTest = {
      /** {w, h, px}: the canvas's RGBA bytes, GL rows (bottom first). */
      pixels(selector = 'canvas.main') {
        const gl = document.querySelector(selector).getContext('webgl2');
        const w = gl.drawingBufferWidth;
        const h = gl.drawingBufferHeight;
        const px = new Uint8Array(w * h * 4);
        gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
        return { w, h, px };
      },
      /** Resolves after `n` animation frames. */
      frames(n = 2) {
        return new Promise((resolve) => {
          const step = (left) => (left ? requestAnimationFrame(() => step(left - 1)) : resolve());
          step(n);
        });
      },
    };
  });
  const page = await context.newPage();
  page.errors = [];
  page.webglWarnings = [];
  page.on('console', (m) => {
    if (m.type() === 'error') page.errors.push(`console: ${m.text()}`);
    if (m.type() === 'warning' && /INVALID_|GL ERROR|CONTEXT_LOST/.test(m.text())) page.webglWarnings.push(m.text());
  });
  page.on('pageerror', (e) => page.errors.push(`pageerror: ${e.message}`));
  return page;
}

/**
 * Signs the page's browser context in with `token` (default the server's admin token): POST
 * /api/session through the context's own request API, whose cookie jar is the browser's, so the
 * pages then carry the session cookie as after signing in on /signin.html.
 */
export async function signIn(page, server, token = server.token) {
  const r = await page.context().request.post(`${server.url}/api/session`, { data: { token } });
  if (r.status() !== 204) throw new Error(`sign-in answered ${r.status()}: ${await r.text()}`);
}

export function artifact(name) {
  fs.mkdirSync(paths.artifacts, { recursive: true });
  return path.join(paths.artifacts, name);
}

/**
 * Pixel statistics of the viewer's main canvas, outside the mini-view inset: the share of pixels
 * that differ from the background colour, and the standard deviation of their luminance.
 */
export function canvasStatistics(page) {
  return page.evaluate(() => {
    const { w, h, px } = window.patinaTest.pixels();
    const bg = [0x2a, 0x2f, 0x36];
    let object = 0;
    let total = 0;
    let sum = 0;
    let sum2 = 0;
    for (let y = 0; y < h; ++y) {
      for (let x = 0; x < w; ++x) {
        if (x > w - 180 && y < 180) continue; // mini-view (bottom right; GL origin bottom-left)
        const i = (y * w + x) * 4;
        ++total;
        const d = Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]);
        if (d > 12) {
          ++object;
          const l = 0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2];
          sum += l;
          sum2 += l * l;
        }
      }
    }
    const mean = object ? sum / object : 0;
    return { coverage: object / total, luminanceStd: object ? Math.sqrt(Math.max(0, sum2 / object - mean * mean)) : 0, mean };
  });
}

/** The main canvas's pixels after `frames` more frames: {w, h, px (an Array)}, GL rows (bottom first). */
export function readCanvas(page, frames = 0) {
  return page.evaluate(async (frames) => {
    await window.patinaTest.frames(frames);
    const { w, h, px } = window.patinaTest.pixels();
    return { w, h, px: Array.from(px) };
  }, frames);
}

/** Waits until the viewer has nothing in flight and nothing decoding (and has drawn). */
export async function waitIdle(page, timeout = 20000) {
  await page.waitForFunction(() => window.patinaStats?.firstFrameMs && window.patinaStats.idle, null, { timeout, polling: 100 });
  // two frames more so the last resident chunks are drawn
  await page.evaluate(() => window.patinaTest.frames(2));
  return page.evaluate(() => ({ ...window.patinaStats }));
}

/**
 * Draws the viewer's model with `look` (ModelRenderer.setLook; {} keeps the current one) and term
 * `term` (uTerm: 0 the full shading, 1 the occlusion alone), the mini-view off, and measures the
 * main canvas: {w, h, coverage, clipped (share of object pixels with a channel at 255), nearWhite
 * (share with a luma >= 235 of 255: L* >= 93, where a plaster's detail is gone), meanL (mean
 * CIELAB L*), creaseContrast, isolated ([x, y, luma] of pixels > 40 darker than all 8 neighbours,
 * object all around: y from the top)}. creaseContrast is the ΔL* of the flat minus the crease
 * pixels, where creases are the 10 % of object pixels darkest in the last frame measured with
 * term 1 (the baked occlusion alone) and flats its brightest 50 %: how much of the occlusion the
 * look keeps visible (null before a term-1 frame). tests/bench/look_bench.mjs, docs/look.md.
 */
export function lookStatistics(page, look = {}, term = 0) {
  return page.evaluate(async ({ look, term }) => {
    const v = window.patinaViewer;
    v.miniViewShown = false;
    v.modelRenderer.setLook(look);
    v.modelRenderer.uniforms.uTerm.value = term;
    v.invalidate();
    await window.patinaTest.frames(2);
    const { w, h, px } = window.patinaTest.pixels();
    const bg = [0x2a, 0x2f, 0x36];
    const object = new Uint8Array(w * h);
    const luma = new Float32Array(w * h);
    const L = new Float32Array(w * h);
    // display sRGB luma (8-bit) -> CIELAB L*
    const lstar = (l8) => {
      const c = l8 / 255;
      const y = c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4;
      return y > 216 / 24389 ? 116 * Math.cbrt(y) - 16 : (24389 / 27) * y;
    };
    let clipped = 0;
    let nearWhite = 0;
    let count = 0;
    let sumL = 0;
    for (let i = 0; i < w * h; ++i) {
      const r = px[i * 4];
      const g = px[i * 4 + 1];
      const b = px[i * 4 + 2];
      luma[i] = 0.2126 * r + 0.7152 * g + 0.0722 * b;
      if (Math.abs(r - bg[0]) + Math.abs(g - bg[1]) + Math.abs(b - bg[2]) > 12) {
        object[i] = 1;
        ++count;
        if (Math.max(r, g, b) >= 255) ++clipped;
        if (luma[i] >= 235) ++nearWhite;
        L[i] = lstar(luma[i]);
        sumL += L[i];
      }
    }
    const isolated = [];
    for (let y = 1; y < h - 1; ++y) {
      for (let x = 1; x < w - 1; ++x) {
        const i = y * w + x;
        let darker = true;
        for (let dy = -1; dy <= 1 && darker; ++dy) {
          for (let dx = -1; dx <= 1; ++dx) {
            const j = i + dy * w + dx;
            if ((dx || dy) && (!object[j] || luma[j] - luma[i] <= 40)) darker = false;
          }
        }
        if (darker) isolated.push([x, h - 1 - y, Math.round(luma[i])]);
      }
    }
    let creaseContrast = null;
    if (term === 1) {
      window.patinaLookOcclusion = { object, L };
    } else if (window.patinaLookOcclusion) {
      const occlusion = window.patinaLookOcclusion;
      const order = [];
      for (let i = 0; i < w * h; ++i) if (object[i] && occlusion.object[i]) order.push(i);
      order.sort((a, b) => occlusion.L[a] - occlusion.L[b]);
      const mean = (ids) => ids.reduce((s, i) => s + L[i], 0) / ids.length;
      creaseContrast = mean(order.slice(Math.floor(order.length * 0.5))) - mean(order.slice(0, Math.floor(order.length * 0.1)));
    }
    return { w, h, coverage: count / (w * h), clipped: clipped / count, nearWhite: nearWhite / count, meanL: sumL / count, creaseContrast, isolated };
  }, { look, term });
}
