// Web client benchmark (not a test): a real patina-server on 127.0.0.1 and headless Chromium
// (SwiftShader: a CPU renderer, so compare configurations, not absolutes).
//   1. time to first frame of igea on loopback (fresh browser context each run: cold cache), with
//      the median of each `patina:` timing mark (ViewerHeadStart.js) so the breakdown is visible;
//      with --baseline-web DIR a second server serves another build of the bundle (e.g. the
//      previous commit's) and the runs alternate between the two, so both see the same load;
//   2. bytes and time to reach the error target for three fixed views, versus the bytes of the
//      ideal cut (the cut CutSelector picks for that view with every chunk resident);
//   3. frame time with a 2M-triangle budget on a generated 2M-triangle relief vs a 0.5M budget.
//      With --browser-ui-ab a second Chromium that keeps its omnibox-popup preload (PatinaStack.js
//      `browserUiFlag`, off in every other test) opens the same model alternately, to show what
//      that browser-UI work costs the page on this machine.
// Usage: node tests/bench/web_client_bench.mjs [--runs 5] [--skip-large] [--ttff-only] [--baseline-web DIR] [--browser-ui-ab]
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, browserUiFlag, chromiumArgs, launchChromium, openPage, paths, requireFiles, waitIdle } from '../e2e/PatinaStack.js';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';

const args = process.argv.slice(2);
const runs = Number(args[args.indexOf('--runs') + 1] || 5) || 5;
const skipLarge = args.includes('--skip-large');
const ttffOnly = args.includes('--ttff-only');
const baselineWeb = args.includes('--baseline-web') ? path.resolve(args[args.indexOf('--baseline-web') + 1]) : null;
const browserUiAb = args.includes('--browser-ui-ab');
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

requireFiles();
const server = await new PatinaServer({ workers: 1 }).start();
const browser = await launchChromium();
const browserWithUi = browserUiAb ? await launchChromium(chromiumArgs.filter((a) => a !== browserUiFlag)) : null;
try {
  const igea = await server.bake('igea', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 16 } } });
  console.log(`igea baked in ${igea.seconds.toFixed(1)} s: ${igea.model.stats.nodes} nodes, ${(igea.model.stats.bytes / 1048576).toFixed(2)} MB`);
  const indexUrl = `${server.url}${igea.model.index}`;
  const index = PatchIndex.parse(await (await fetch(indexUrl)).json(), indexUrl, indexUrl);

  // 1. time to first frame
  const configs = [{ label: 'this bundle', server, model: igea, browser, ttff: [], marks: {} }];
  if (browserWithUi) configs.push({ label: 'this bundle, browser UI preload on', server, model: igea, browser: browserWithUi, ttff: [], marks: {} });
  let baselineServer = null;
  if (baselineWeb) {
    baselineServer = await new PatinaServer({ workers: 1, web: baselineWeb }).start();
    const model = await baselineServer.bake('igea', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 16 } } });
    configs.push({ label: `baseline ${baselineWeb}`, server: baselineServer, model, browser, ttff: [], marks: {} });
  }
  for (let i = 0; i < runs; ++i) {
    for (const c of configs) {
      const page = await openPage(c.browser);
      await page.goto(`${c.server.url}/view/${c.model.model.id}`);
      await page.waitForFunction(() => window.patinaStats?.firstFrameMs, null, { timeout: 20000 });
      const r = await page.evaluate(() => {
        const marks = { ...window.patinaStats.marks };
        const bundle = performance.getEntriesByType('resource').find((e) => /\/assets\/Viewer-[^/]*\.js$/.test(e.name));
        if (bundle) marks['viewer bundle received'] = bundle.responseEnd;
        return { firstFrameMs: window.patinaStats.firstFrameMs, marks };
      });
      c.ttff.push(r.firstFrameMs);
      for (const [k, v] of Object.entries(r.marks)) (c.marks[k] ??= []).push(v);
      await page.context().close();
    }
  }
  for (const c of configs) {
    console.log(`time to first frame (ms, from navigation start), ${c.label}: median ${median(c.ttff).toFixed(0)}, runs ${c.ttff.map((t) => t.toFixed(0)).join(' ')}`);
    const rows = Object.entries(c.marks).map(([k, v]) => [k, median(v)]).sort((a, b) => a[1] - b[1]);
    console.log(`  marks (median ms): ${rows.map(([k, v]) => `${k} ${v.toFixed(0)}`).join(', ')}`);
  }
  await baselineServer?.stop();

  // 2. bytes to target for three fixed views
  if (!ttffOnly) {
    const home = index.node(index.roots[0]).sphere;
    const r = home[3];
    const fov = (40 * Math.PI) / 180;
    const homeDistance = (r / Math.sin(fov / 2)) * 1.05;
    const q = (axis, angle) => [...axis.map((a) => a * Math.sin(angle / 2)), Math.cos(angle / 2)];
    const views = [
      ['whole object', [home[0], home[1], home[2], homeDistance, 0, 0, 0, 1]],
      ['zoom x3, centre', [home[0], home[1], home[2], homeDistance / 3, 0, 0, 0, 1]],
      ['zoom x8, off-centre, turned 40°', [home[0] + r * 0.25, home[1] + r * 0.2, home[2], homeDistance / 8, ...q([0, 1, 0], (40 * Math.PI) / 180)]],
    ];
    const rows = [];
    for (const [name, camera] of views) {
      const page = await openPage(browser);
      const started = Date.now();
      await page.goto(`${server.url}/view/${igea.model.id}?camera=${camera.join(',')}`);
      const s = await waitIdle(page, 60000);
      const seconds = (Date.now() - started) / 1000;
      if (!s.targetReached) throw new Error(`${name}: the target was never reached (${s.errorReached} px)`);
      const view = ViewFrustum.fromMatrix(s.view);
      const selector = new CutSelector(index, { targetError: s.errorTarget, triangleBudget: 2e6, gpuBudget: 512 * 1048576 });
      const ideal = selector.select(view, () => true);
      const idealBytes = [...ideal.selected].reduce((sum, id) => sum + index.node(id).bytes, 0);
      rows.push({ name, bytes: s.targetReached.bytes, idleBytes: s.bytesLoaded, idealBytes, ratio: s.targetReached.bytes / idealBytes,
        seconds: s.targetReached.ms / 1000, idleSeconds: seconds, reached: s.errorReached, target: s.errorTarget, nodes: s.nodes });
      await page.context().close();
    }
    console.log('| view | bytes at target | ideal cut bytes | ratio | time to target (s, from navigation) | bytes when idle (with prefetch) | error reached / target (px) | nodes |');
    console.log('|---|---|---|---|---|---|---|---|');
    for (const x of rows) {
      console.log(`| ${x.name} | ${x.bytes} | ${x.idealBytes} | ${x.ratio.toFixed(2)} | ${x.seconds.toFixed(2)} | ${x.idleBytes} | ${x.reached.toFixed(2)} / ${x.target} | ${x.nodes} |`);
    }
  }

  // 3. frame time at a 2M-triangle budget
  if (!skipLarge && !ttffOnly) {
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-bench-'));
    const relief = path.join(dir, 'relief-2m.ply');
    const bake = path.join(path.dirname(paths.server), 'patina-bake');
    execFileSync(bake, ['generate', '--kind', 'relief', '--triangles', '2000000', '--seed', '1', '--out', relief], { stdio: 'inherit' });
    const big = await server.bake('relief-2m', relief, { version: 1, kind: 'object', effects: {} }, 600000);
    console.log(`relief baked in ${big.seconds.toFixed(1)} s: ${big.model.stats.triangles} triangles`);
    for (const budget of [2e6, 1e6, 5e5]) {
      const page = await openPage(browser, { width: 1280, height: 800 });
      await page.goto(`${server.url}/view/${big.model.id}?triangles=${budget}&error=0.05`);
      const s = await waitIdle(page, 300000);
      const frames = await page.evaluate(() => new Promise((resolve) => {
        const times = [];
        let last = performance.now();
        window.patinaViewer.continuous = true;
        const step = (t) => {
          times.push(t - last);
          last = t;
          if (times.length < 40) {
            window.patinaViewer.trackball.rotate(3, 0);
            requestAnimationFrame(step);
          } else {
            window.patinaViewer.continuous = false;
            resolve(times.slice(5));
          }
        };
        requestAnimationFrame(step);
      }));
      console.log(`budget ${budget}: ${s.triangles} triangles drawn, frame time median ${median(frames).toFixed(1)} ms (${frames.length} frames, 1280x800)`);
      await page.context().close();
    }
    fs.rmSync(dir, { recursive: true, force: true });
  }
} finally {
  await browserWithUi?.close();
  await browser.close();
  await server.stop();
}
