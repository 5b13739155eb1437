// End-to-end (issue 15 items 3-5): a real patina-server bakes igea twice (two versions), Debian
// Chromium (headless, SwiftShader) opens the staff page and the viewer: a roll back made on the
// staff page is what the viewer and the model list show, any version opens by URL; hot-spot
// markers are depth-tested and an occluded one is dimmed, the list panel and keyboard navigate
// them, an image upload refuses a non-image (400) and an oversized file (413); a kiosk layout
// hides the chrome and returns to the initial view after its idle time.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { PatinaServer, artifact, canvasStatistics, launchChromium, openPage, paths, requireFiles, waitIdle, signIn } from './PatinaStack.js';

let server;
let browser;
let model;

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  // version 1: geometry and ambient occlusion; version 2: geometry only (another scene)
  const baked = await server.bake('igea', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 8 } } }, 180000);
  const rebake = await server.api('POST', `/api/models/${baked.model.id}/bake`, { scene: { version: 1, kind: 'print', effects: {} } });
  const deadline = Date.now() + 180000;
  for (;;) {
    const job = await server.api('GET', `/api/jobs/${rebake.job}`);
    if (job.state === 'done') break;
    if (job.state === 'failed' || job.state === 'cancelled' || Date.now() > deadline) throw new Error(`re-bake ${job.state}: ${job.error}`);
    await new Promise((r) => setTimeout(r, 250));
  }
  model = await server.api('GET', `/api/models/${baked.model.id}`);
  assert.equal(model.version, 2);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function staffPage() {
  const page = await openPage(browser);
  await page.goto(`${server.url}/`);
  await signIn(page, server);
  return page;
}

test('rollBackOnTheStaffPageIsWhatTheViewerAndTheModelListShowAndAnyVersionOpensByUrl', async () => {
  const page = await staffPage();
  await page.goto(`${server.url}/view/${model.id}`);
  let stats = await waitIdle(page, 60000);
  assert.equal(stats.version, 2);
  assert.match(stats.indexUrl, new RegExp(`/api/models/${model.id}/versions/2/index.json$`));

  await page.goto(`${server.url}/staff.html?model=${model.id}`);
  await page.waitForSelector('table.versions tr[data-version="2"].current', { timeout: 10000 });
  assert.equal(await page.locator('table.versions tbody tr').count(), 2);
  assert.match(await page.locator('tr[data-version="1"]').textContent(), /ambientOcclusion/);
  assert.match(await page.locator('tr[data-version="1"]').textContent(), /triangles/);
  await page.screenshot({ path: artifact('staff-versions.png') });
  await page.click('tr[data-version="1"] button.make-current');
  await page.waitForSelector('table.versions tr[data-version="1"].current', { timeout: 10000 });
  assert.equal(await page.locator('tr[data-version="2"].current').count(), 0);

  // the viewer opens version 1 now, with its attributes (AO), and the list says version 1
  await page.goto(`${server.url}/view/${model.id}`);
  stats = await waitIdle(page, 60000);
  assert.equal(stats.version, 1);
  assert.match(stats.indexUrl, /\/versions\/1\/index\.json$/);
  assert.equal(await page.locator('.toolbar .version').textContent(), 'version 1');
  assert.ok(await page.evaluate(() => window.patinaViewer.index.attributes.some((a) => a.name === 'ao')), 'version 1 has its AO');
  const pixels = await canvasStatistics(page);
  assert.ok(pixels.coverage > 0.08, `object covers ${(pixels.coverage * 100).toFixed(1)}% of the frame`);
  await page.goto(`${server.url}/`);
  await page.waitForSelector('table.models tbody tr td');
  const row = await page.locator('table.models tbody tr', { hasText: 'igea' }).first().textContent();
  assert.match(row, /ready\s*1/, `the model list row: ${row}`);

  // version 2 still opens by URL, labelled as not the one served
  await page.goto(`${server.url}/view/${model.id}?version=2`);
  stats = await waitIdle(page, 60000);
  assert.equal(stats.version, 2);
  assert.match(stats.indexUrl, /\/versions\/2\/index\.json$/);
  assert.equal(await page.locator('.toolbar .version').textContent(), 'version 2 (serving 1)');
  assert.equal(await page.evaluate(() => window.patinaViewer.index.attributes.some((a) => a.name === 'ao')), false);
  await page.screenshot({ path: artifact('viewer-version-2.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('anOccludedHotSpotMarkerIsDimmedAndNotDrawnThroughAndTheKeyboardNavigatesTheList', async () => {
  const page = await staffPage();
  await page.goto(`${server.url}/view/${model.id}`);
  await waitIdle(page, 60000);
  // the back: the last surface hit of the ray through the centre; the front: the first hit of a
  // ray a little to the left (so that its marker does not cover the back one's pixel)
  const spots = await page.evaluate(async ({ id, token }) => {
    const v = window.patinaViewer;
    const r = v.canvas.getBoundingClientRect();
    const hits = v.pickSurfaceAll(r.left + r.width / 2, r.top + r.height / 2);
    const front = v.pickSurfaceAll(r.left + r.width * 0.46, r.top + r.height * 0.45)[0];
    const back = hits[hits.length - 1];
    const post = (h, title) => fetch(`/api/models/${id}/hotspots`, {
      method: 'POST', headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' },
      body: JSON.stringify({ position: h.point, normal: h.normal, title, body: `${title} of the head`, kind: 'text', ordinal: title === 'front' ? 1 : 2 }),
    }).then((res) => res.json());
    return { hits: hits.length, front: await post(front, 'front'), back: await post(back, 'back') };
  }, { id: model.id, token: server.token });
  assert.ok(spots.hits >= 2, `the central ray hits the surface ${spots.hits} times`);
  await page.reload();
  await waitIdle(page, 60000);
  await page.waitForFunction(() => window.patinaStats.hotspots?.length === 2 && window.patinaStats.hotspots.every((h) => h.occluded !== null), null, { timeout: 20000 });
  const states = await page.evaluate(() => window.patinaStats.hotspots);
  const front = states.find((h) => h.title === 'front');
  const back = states.find((h) => h.title === 'back');
  assert.equal(front.occluded, false);
  assert.equal(back.occluded, true);
  assert.ok(back.opacity < front.opacity / 2, `occluded opacity ${back.opacity} vs ${front.opacity}`);
  assert.ok(front.depthTest && back.depthTest, 'markers are depth-tested');
  // pixels: the front marker shows its colour, the back one does not show through the head
  const colours = await page.evaluate(() => {
    const v = window.patinaViewer;
    const gl = v.canvas.getContext('webgl2');
    const at = (marker) => {
      const p = marker.position.clone().project(v.camera);
      const x = Math.round(((p.x + 1) / 2) * gl.drawingBufferWidth);
      const y = Math.round(((p.y + 1) / 2) * gl.drawingBufferHeight);
      const px = new Uint8Array(4);
      gl.readPixels(x, y, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      return [...px];
    };
    const find = (title) => v.hotSpots.group.children.find((m) => m.userData.hotspot.title === title);
    return { front: at(find('front')), back: at(find('back')) };
  });
  const cyan = ([r, g, b]) => b > 150 && g > 120 && r < 90;
  assert.ok(cyan(colours.front), `front marker pixel ${colours.front}`);
  assert.ok(!cyan(colours.back), `the occluded marker is drawn through the object: ${colours.back}`);
  await page.screenshot({ path: artifact('viewer-hotspots-occlusion.png') });
  // the list panel: both, the occluded one dimmed; '.' goes to the next, ',' to the previous
  assert.equal(await page.locator('.hotspot-list button').count(), 2);
  assert.equal(await page.locator('.hotspot-list button.occluded').count(), 1);
  assert.equal(await page.locator('.hotspot-list button.occluded').textContent(), 'back');
  await page.keyboard.press('.');
  await page.waitForSelector('.hotspot-panel:not([hidden])');
  assert.equal(await page.locator('.hotspot-panel h3').textContent(), 'front');
  await page.keyboard.press('.');
  assert.equal(await page.locator('.hotspot-panel h3').textContent(), 'back');
  await page.waitForFunction(() => !window.patinaViewer.trackball.animating, null, { timeout: 5000 });
  const target = await page.evaluate(() => window.patinaViewer.trackball.target.toArray());
  const stored = spots.back.position;
  assert.ok(Math.hypot(target[0] - stored[0], target[1] - stored[1], target[2] - stored[2]) < 1e-6, 'the view turned to the hot spot');
  // seen along its normal, the back hot spot is no longer occluded
  await waitIdle(page);
  await page.waitForFunction(() => window.patinaStats.hotspots.find((h) => h.title === 'back').occluded === false, null, { timeout: 10000 });
  await page.keyboard.press(',');
  assert.equal(await page.locator('.hotspot-panel h3').textContent(), 'front');
  await page.keyboard.press('Escape');
  assert.equal(await page.locator('.hotspot-panel').isHidden(), true);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('anImageUploadOnTheStaffPageRefusesANonImageAndAnOversizedFileAndTheViewerShowsAnImage', async () => {
  const page = await staffPage();
  // (the refused uploads log their 4xx as console errors: page.errors is not checked here)
  await page.goto(`${server.url}/staff.html?model=${model.id}`);
  await page.waitForSelector('table.hotspots tr[data-hotspot]', { timeout: 10000 });
  const row = page.locator('table.hotspots tr[data-hotspot]').first();
  await row.locator('input[type=file]').setInputFiles({ name: 'notes.txt', mimeType: 'image/png', buffer: Buffer.from('plain text, not an image') });
  await row.locator('button').click();
  await page.waitForSelector('.hotspot-error:not([hidden])');
  assert.match(await page.locator('.hotspot-error').textContent(), /400 invalid_argument: image: not a PNG, JPEG or WebP file \(by its first bytes\)/);
  const big = Buffer.alloc(8 * 1024 * 1024 + 1);
  Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]).copy(big);
  await row.locator('input[type=file]').setInputFiles({ name: 'huge.png', mimeType: 'image/png', buffer: big });
  await row.locator('button').click();
  await page.waitForFunction(() => /413/.test(document.querySelector('.hotspot-error').textContent), null, { timeout: 10000 });
  assert.match(await page.locator('.hotspot-error').textContent(), /413 resource_exhausted: request body exceeds 8388608 bytes/);
  // a real PNG (1x1, red) becomes the hot spot's image
  const png = Buffer.from('iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8DwHwAFBQIAX8jx0gAAAABJRU5ErkJggg==', 'base64');
  await row.locator('input[type=file]').setInputFiles({ name: 'detail.png', mimeType: 'image/png', buffer: png });
  await row.locator('button').click();
  await page.waitForFunction(() => document.querySelector('table.hotspots tr[data-hotspot] select')?.value === 'image', null, { timeout: 10000 });
  const list = await server.api('GET', `/api/models/${model.id}/hotspots`);
  const spot = list.hotspots.find((h) => h.kind === 'image');
  assert.match(spot.target, new RegExp(`^/api/models/${model.id}/images/[0-9a-f]{64}\\.png$`));
  await page.goto(`${server.url}/view/${model.id}`);
  await waitIdle(page, 60000);
  await page.waitForFunction(() => window.patinaViewer.hotSpots?.list.length >= 1);
  await page.evaluate((id) => window.patinaViewer.hotSpots.goTo(window.patinaViewer.hotSpots.list.findIndex((h) => h.id === id)), spot.id);
  await page.waitForFunction(() => document.querySelector('.hotspot-panel img')?.complete && document.querySelector('.hotspot-panel img').naturalWidth === 1, null, { timeout: 10000 });
  await page.context().close();
});

test('aKioskLayoutHidesTheChromeAndReturnsToTheInitialViewAfterIdle', async () => {
  const layout = {
    version: 1, title: 'Igea', credit: 'Scan: the Patina test data', background: '#102030',
    kiosk: { enabled: true, idleResetSeconds: 5 },
  };
  await server.api('PUT', `/api/models/${model.id}/layout`, layout);
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${model.id}`);
  await waitIdle(page, 60000);
  for (const sel of ['.toolbar', '.stats', 'canvas.light', '.status']) {
    assert.equal(await page.locator(sel).isVisible(), false, `${sel} is hidden in kiosk mode`);
  }
  assert.equal(await page.locator('.caption').isVisible(), true);
  assert.equal(await page.locator('.caption-title').textContent(), 'Igea');
  const view = () => page.evaluate(() => {
    const t = window.patinaViewer.trackball;
    return { q: t.orientation.toArray(), target: t.target.toArray(), distance: t.distance };
  });
  const initial = await page.evaluate(() => {
    const home = window.patinaViewer.trackball.home;
    return { q: home.orientation.toArray(), target: home.target.toArray(), distance: home.distance };
  });
  const box = await page.locator('canvas.main').boundingBox();
  await page.mouse.move(box.x + box.width * 0.4, box.y + box.height * 0.5);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.6, box.y + box.height * 0.45, { steps: 6 });
  await page.mouse.up();
  const moved = await view();
  assert.ok(Math.hypot(...moved.q.map((c, i) => c - initial.q[i])) > 1e-3, 'the drag turned the view');
  // (a reset may already have happened while igea loaded: count from here)
  const resets = await page.evaluate(() => window.patinaViewer.layout.kiosk.resets);
  // no input for 5 s: back to the initial view
  await page.waitForFunction((n) => window.patinaViewer.layout.kiosk.resets === n + 1 && !window.patinaViewer.trackball.animating, resets, { timeout: 20000, polling: 100 });
  const reset = await view();
  for (let i = 0; i < 4; ++i) assert.ok(Math.abs(reset.q[i] - initial.q[i]) < 1e-6, `orientation ${reset.q} vs ${initial.q}`);
  for (let i = 0; i < 3; ++i) assert.ok(Math.abs(reset.target[i] - initial.target[i]) < 1e-6);
  assert.ok(Math.abs(reset.distance - initial.distance) < 1e-6 * initial.distance);
  await page.screenshot({ path: artifact('viewer-kiosk.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
