// End-to-end, issue 15 item 7 ("the default look shows the form"): a real patina-server bakes igea
// with everything it can have without photos (AO + SH occlusion), Debian Chromium opens it as a
// new user would (/view/ID, 1024x768, default error target), and the look it opens with is
// measured on the canvas (PatinaStack.js lookStatistics; docs/look.md has the numbers and the
// bench that chose the defaults). The old default kept the creases 19.7 L* below the flats and
// left the occlusion to a head-light-dominated sum; the bound below fails on it.
// And the up axis: a y-up OBJ opens with +y up on screen, the scene's `up` turns it, and staff
// store the current view as the layout's initial camera ("Use current view").
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, lookStatistics, openPage, paths, requireFiles, waitIdle, signIn } from './PatinaStack.js';
import { kDefaultLook, kLegacyLook } from '../../web-client/src/render/ModelRenderer.js';

let server;
let browser;

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

// the bound between the two looks on igea (docs/look.md: legacy 19.7, default 38.1 at the
// scene's default rays; 16 rays here move each by about 1)
const kMinCreaseContrast = 28;

test('igeaWithAoAndShOpensWithCreasesVisibleAndNoClippedWhites', async () => {
  const igea = await server.bake('igea everything', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'object', effects: { ambientOcclusion: { rays: 16 }, shOcclusion: { order: 1, rays: 16 } } });
  const page = await openPage(browser, { width: 1024, height: 768 });
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await waitIdle(page, 60000);
  const { shAmbient, ...look } = kDefaultLook;
  assert.deepEqual(await page.evaluate(() => window.patinaViewer.modelRenderer.look()), { ...look, ambient: shAmbient });
  assert.equal(await page.locator('input.exposure').inputValue(), String(kDefaultLook.exposure), 'the slider shows the exposure in effect');
  await lookStatistics(page, {}, 1); // the occlusion term alone: which pixels are creases
  const opened = await lookStatistics(page, {}, 0);
  await page.screenshot({ path: artifact('viewer-igea-default-look.png') });
  const legacy = await lookStatistics(page, kLegacyLook, 0);
  await page.screenshot({ path: artifact('viewer-igea-legacy-look.png') });
  assert.ok(opened.coverage > 0.05, `igea covers ${(opened.coverage * 100).toFixed(1)} % of the frame`);
  assert.ok(opened.creaseContrast > kMinCreaseContrast, `creases only ${opened.creaseContrast.toFixed(1)} L* below the flats`);
  assert.ok(legacy.creaseContrast < kMinCreaseContrast, `the old look's crease contrast ${legacy.creaseContrast.toFixed(1)} passes the bound: it no longer tells the looks apart`);
  assert.ok(opened.clipped < 0.001 && opened.nearWhite < 0.005, `whites clip: ${(opened.clipped * 100).toFixed(2)} % at 255, ${(opened.nearWhite * 100).toFixed(2)} % near white`);
  // not bought by darkening the whole head: its mean lightness stays within 5 L* of the old one
  assert.ok(Math.abs(opened.meanL - legacy.meanL) < 5, `mean L* ${opened.meanL.toFixed(1)} vs ${legacy.meanL.toFixed(1)}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

// A y-up "bust": a solid of revolution about +y (12 rings x 24 sectors, a narrow neck under a
// round head), nose-less but tall: 24 % taller than wide, so the test also sees it upright.
function writeYUpObj(file) {
  const rings = 12;
  const sectors = 24;
  const lines = [];
  for (let r = 0; r <= rings; ++r) {
    const t = r / rings;
    const y = -1 + 2.4 * t;
    const radius = r === 0 || r === rings ? 0 : 0.35 + 0.65 * Math.sin(Math.PI * t) * (t > 0.3 ? 1 : 0.6);
    for (let s = 0; s < sectors; ++s) {
      const a = (2 * Math.PI * s) / sectors;
      lines.push(`v ${(radius * Math.cos(a)).toFixed(6)} ${y.toFixed(6)} ${(radius * Math.sin(a)).toFixed(6)}`);
    }
  }
  const v = (r, s) => r * sectors + (s % sectors) + 1;
  for (let r = 0; r < rings; ++r) {
    for (let s = 0; s < sectors; ++s) {
      if (r > 0) lines.push(`f ${v(r, s)} ${v(r + 1, s)} ${v(r, s + 1)}`);
      if (r < rings - 1) lines.push(`f ${v(r, s + 1)} ${v(r + 1, s)} ${v(r + 1, s + 1)}`);
    }
  }
  fs.writeFileSync(file, `${lines.join('\n')}\n`);
}

// where the model's axis `axis` points on screen: [dx, dy] in NDC from the bounds' centre (y up)
function screenDirection(page, axis) {
  return page.evaluate((axis) => {
    const s = window.patinaStats;
    const b = window.patinaViewer.index.bounds;
    const c = [0, 1, 2].map((i) => (b.min[i] + b.max[i]) / 2);
    const project = (p) => {
      const m = s.view.matrix;
      const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
      const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
      const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
      return [x / w, y / w];
    };
    const a = project(c);
    const e = project(c.map((v, i) => v + axis[i] * 0.5));
    return [e[0] - a[0], e[1] - a[1]];
  }, axis);
}

test('aYUpObjOpensUprightTheScenesUpTurnsItAndStaffStoreTheCurrentView', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-up-'));
  const obj = path.join(dir, 'bust-y-up.obj');
  writeYUpObj(obj);
  const yUp = await server.bake('bust y-up', obj, { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 4 } } });
  const zUp = await server.bake('bust, up +z', obj, { version: 1, kind: 'print', up: '+z', effects: { ambientOcclusion: { rays: 4 } } });
  assert.deepEqual(zUp.model.scene.up, [0, 0, 1], 'the model keeps the scene\'s up');
  assert.equal(yUp.model.scene.up, undefined, 'absent stays absent');
  fs.rmSync(dir, { recursive: true, force: true });

  const page = await openPage(browser, { width: 800, height: 600 });
  await page.goto(`${server.url}/view/${yUp.model.id}`);
  await signIn(page, server);
  await page.reload();
  await waitIdle(page, 60000);
  const index = await page.evaluate(() => ({ up: window.patinaViewer.index.up, source: window.patinaViewer.index.upSource }));
  assert.deepEqual(index, { up: [0, 1, 0], source: 'format' }, 'an OBJ is y-up by its convention');
  const [ux, uy] = await screenDirection(page, [0, 1, 0]);
  assert.ok(uy > 0.1 && Math.abs(ux) < 1e-6, `+y points (${ux}, ${uy}) on screen, not up`);
  await page.screenshot({ path: artifact('viewer-bust-y-up.png') });

  // staff turn it and store the view: the layout has it, a fresh page opens there and resets to it
  const box = await page.locator('canvas.main').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 40, { steps: 4 });
  await page.mouse.up();
  const turned = await page.evaluate(() => window.patinaViewer.trackball.orientation.toArray());
  assert.ok(await page.locator('.save-view').isVisible(), 'staff see "Use current view"');
  await page.locator('.save-view').click();
  await page.waitForFunction(() => document.querySelector('.save-view').textContent.includes('✓'), null, { timeout: 10000 });
  const layout = await server.api('GET', `/api/models/${yUp.model.id}/layout`);
  for (let i = 0; i < 4; ++i) assert.ok(Math.abs(layout.camera.orientation[i] - turned[i]) < 1e-6, `stored ${layout.camera.orientation} vs ${turned}`);
  const visitor = await openPage(browser, { width: 800, height: 600 });
  await visitor.goto(`${server.url}/view/${yUp.model.id}`);
  await waitIdle(visitor, 60000);
  const opened = await visitor.evaluate(() => window.patinaViewer.trackball.orientation.toArray());
  for (let i = 0; i < 4; ++i) assert.ok(Math.abs(opened[i] - turned[i]) < 1e-6, `a visitor opens at ${opened}, stored ${turned}`);
  assert.equal(await visitor.locator('.save-view').isVisible(), false, 'a visitor has no "Use current view"');
  await visitor.context().close();

  // the scene says +z: the same file opens with +z up on screen
  await page.goto(`${server.url}/view/${zUp.model.id}`);
  await waitIdle(page, 60000);
  assert.deepEqual(await page.evaluate(() => window.patinaViewer.index.upSource), 'scene');
  const [zx, zy] = await screenDirection(page, [0, 0, 1]);
  assert.ok(zy > 0.1 && Math.abs(zx) < 1e-6, `+z points (${zx}, ${zy}) on screen, not up`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
