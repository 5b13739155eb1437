// Compare view benchmark (not a test): frame time of /compare with two 1M-triangle models sharing
// a 2M-triangle budget against /view of one 2M-triangle model with a 2M budget, in one run on a
// real patina-server on 127.0.0.1 and headless Chromium. SwiftShader rasterizes on the CPU, so
// the numbers are CPU-bound: compare the configurations, not the absolutes.
// The models are generated reliefs (patina-bake generate --kind relief), baked without effects.
// The camera turns 3 px per frame (the compare view's left side; the right one follows through
// the camera link); the frame time is the interval between animation frames, each of which
// draws every side once. Configurations alternate, `--runs` rounds.
// Usage: PATINA_SERVER=build/bin/patina-server node tests/bench/compare_bench.mjs [--runs 3] [--error 0.01] [--frames 40]
// (a round takes ~10 min on the loaded 2-core machine: streaming 2M triangles at 0.01 px dominates)
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, launchChromium, openPage, paths } from '../e2e/PatinaStack.js';

const args = process.argv.slice(2);
const option = (name, fallback) => (args.includes(name) ? Number(args[args.indexOf(name) + 1]) : fallback);
const runs = option('--runs', 3);
const error = option('--error', 0.01);
const frameCount = option('--frames', 40);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

const server = await new PatinaServer({ workers: 1 }).start();
const browser = await launchChromium();
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-compare-bench-'));
try {
  const bake = path.join(path.dirname(paths.server), 'patina-bake');
  const models = {};
  for (const [name, triangles, seed] of [['relief-1m-a', 1000000, 1], ['relief-1m-b', 1000000, 2], ['relief-2m', 2000000, 1]]) {
    const file = path.join(dir, `${name}.ply`);
    execFileSync(bake, ['generate', '--kind', 'relief', '--triangles', String(triangles), '--seed', String(seed), '--out', file], { stdio: 'inherit' });
    const baked = await server.bake(name, file, { version: 1, kind: 'object', effects: {} }, 900000);
    models[name] = baked.model;
    console.log(`${name}: ${baked.model.stats.triangles} triangles, baked in ${baked.seconds.toFixed(1)} s`);
  }
  const configs = [
    { label: 'compare, 2 x 1M models, shared 2M budget', url: `/compare?left=${models['relief-1m-a'].id}&right=${models['relief-1m-b'].id}&triangles=2000000&error=${error}`, compare: true, frames: [], triangles: [] },
    { label: 'single view, 2M model, 2M budget', url: `/view/${models['relief-2m'].id}?triangles=2000000&error=${error}`, compare: false, frames: [], triangles: [] },
  ];
  for (let run = 0; run < runs; ++run) {
    for (const c of configs) {
      const page = await openPage(browser, { width: 1280, height: 800 });
      await page.goto(`${server.url}${c.url}`);
      // every side opened and idle (all chunks of the cut resident)
      await page.waitForFunction((compare) => {
        const viewers = compare ? (window.patinaCompare?.ready ? window.patinaCompare.sides.map((s) => s.viewer) : []) : [window.patinaViewer].filter(Boolean);
        return viewers.length > 0 && viewers.every((v) => v.firstFrameMs && v.pageStats.idle);
      }, c.compare, { timeout: 600000, polling: 250 });
      const r = await page.evaluate(({ compare, count }) => new Promise((resolve) => {
        const viewers = compare ? window.patinaCompare.sides.map((s) => s.viewer) : [window.patinaViewer];
        const times = [];
        let last = performance.now();
        for (const v of viewers) v.continuous = true;
        const step = (t) => {
          times.push(t - last);
          last = t;
          if (times.length < count) {
            viewers[0].trackball.rotate(3, 0);
            requestAnimationFrame(step);
          } else {
            for (const v of viewers) v.continuous = false;
            resolve({ times: times.slice(5), triangles: viewers.map((v) => v.pageStats.triangles) });
          }
        };
        requestAnimationFrame(step);
      }), { compare: c.compare, count: frameCount });
      c.frames.push(median(r.times));
      c.triangles.push(r.triangles);
      console.log(`run ${run + 1} ${c.label}: median frame ${median(r.times).toFixed(1)} ms over ${r.times.length} frames, triangles drawn ${r.triangles.join(' + ')}`);
      await page.context().close();
    }
  }
  console.log(`\n| configuration | triangles drawn | frame time, median of run medians (ms) | runs |`);
  console.log('|---|---|---|---|');
  for (const c of configs) {
    const last = c.triangles[c.triangles.length - 1];
    console.log(`| ${c.label} | ${last.map((t) => t.toLocaleString('en-US')).join(' + ')} | ${median(c.frames).toFixed(1)} | ${c.frames.map((f) => f.toFixed(0)).join(', ')} |`);
  }
  console.log(`ratio compare / single: ${(median(configs[0].frames) / median(configs[1].frames)).toFixed(2)}`);
} finally {
  await browser.close();
  await server.stop();
  fs.rmSync(dir, { recursive: true, force: true });
}
