// End-to-end: a real patina-server bakes igea and the bunny, Debian Chromium (headless,
// SwiftShader) opens the web client. Screenshots go to build/test-artifacts/.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, canvasStatistics, launchChromium, openPage, paths, requireFiles, waitIdle } from './PatinaStack.js';

let server;
let browser;
let igea;

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  igea = await server.bake('igea', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 16 } } });
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

test('viewerShowsIgeaWithinTenSecondsStreamsFinerNodesOnZoomAndRecentresFromTheMiniView', async () => {
  const page = await openPage(browser);
  const opened = Date.now();
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await page.waitForFunction(() => window.patinaStats?.firstFrameMs, null, { timeout: 10000 });
  const first = await waitIdle(page, 10000 - (Date.now() - opened) + 5000);
  const pixels = await canvasStatistics(page);
  await page.screenshot({ path: artifact('viewer-igea.png') });
  assert.ok(pixels.coverage > 0.08 && pixels.coverage < 0.95, `object covers ${(pixels.coverage * 100).toFixed(1)}% of the frame`);
  assert.ok(pixels.luminanceStd > 8, `image is flat: luminance std ${pixels.luminanceStd.toFixed(2)}`);
  assert.ok(first.errorReached <= first.errorTarget, `reached ${first.errorReached} px > target ${first.errorTarget}`);
  assert.equal(first.transport, 'websocket', 'chunks come over the WebSocket');

  // zoom towards the centre: finer nodes load, the finest error drawn drops
  const box = await page.locator('canvas.main').boundingBox();
  await page.mouse.move(box.width * 0.45, box.height * 0.45);
  for (let i = 0; i < 6; ++i) {
    await page.mouse.wheel(0, -250);
    await page.waitForTimeout(60);
  }
  const zoomed = await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-igea-zoomed.png') });
  assert.ok(zoomed.distance < first.distance * 0.5, 'the wheel zoomed in');
  assert.ok(zoomed.bytesLoaded > first.bytesLoaded, 'zooming loaded more chunks');
  assert.ok(zoomed.finestError < first.finestError, `finest drawn error ${zoomed.finestError} !< ${first.finestError}`);
  assert.ok(zoomed.errorReached <= zoomed.errorTarget, `zoomed: reached ${zoomed.errorReached} px`);

  // a click on the mini-view (bottom right inset, 160 px) recentres the target there
  const before = zoomed.target;
  await page.mouse.click(box.width - 10 - 80 + 25, box.height - 10 - 80 - 20);
  await page.waitForFunction((t) => {
    const s = window.patinaStats.target;
    return Math.hypot(s[0] - t[0], s[1] - t[1], s[2] - t[2]) > 1e-3 && !window.patinaViewer.trackball.animating;
  }, before, { timeout: 5000 });
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-igea-minimap.png') });

  // the occlusion term alone (issue 7: restorers read it by itself), from the reset view
  await page.keyboard.press('r');
  await page.waitForFunction(() => !window.patinaViewer.trackball.animating, null, { timeout: 5000 });
  await waitIdle(page);
  await page.keyboard.press('2');
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-igea-ao-term.png') });
  const ao = await canvasStatistics(page);
  assert.ok(ao.luminanceStd > 4, `AO term is flat: ${ao.luminanceStd}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('hotSpotMarkersAreDrawnAndOpenTheirPanel', async () => {
  const centre = (await (await fetch(`${server.url}${igea.model.index}`)).json()).nodes[0].sphere;
  await server.api('POST', `/api/models/${igea.model.id}/hotspots`, {
    position: centre.slice(0, 3), normal: [0, 0, 1], title: 'Centre of the head', body: 'A note for restorers.', kind: 'text', target: null,
  });
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await waitIdle(page);
  await page.waitForFunction(() => window.patinaViewer.hotSpots?.list.length === 1, null, { timeout: 5000 });
  const at = await page.evaluate(() => {
    const v = window.patinaViewer;
    const p = v.hotSpots.group.children[0].position.clone().project(v.camera);
    const r = v.canvas.getBoundingClientRect();
    return { x: r.left + ((p.x + 1) / 2) * r.width, y: r.top + ((1 - p.y) / 2) * r.height };
  });
  await page.mouse.click(at.x, at.y);
  await page.waitForSelector('.hotspot-panel:not([hidden])', { timeout: 3000 });
  assert.equal(await page.locator('.hotspot-panel h3').textContent(), 'Centre of the head');
  await page.screenshot({ path: artifact('viewer-igea-hotspot.png') });

  // staff place one by clicking the loaded surface
  await page.evaluate((token) => sessionStorage.setItem('patina.token', token), server.token);
  await page.reload();
  await waitIdle(page);
  await page.waitForFunction(() => window.patinaViewer.hotSpots?.list.length === 1, null, { timeout: 5000 });
  const answers = ['Left cheek', 'Placed by the e2e test'];
  page.on('dialog', (d) => d.accept(answers.shift()));
  await page.click('button.place');
  const box = await page.locator('canvas.main').boundingBox();
  const click = { x: box.x + box.width * 0.47, y: box.y + box.height * 0.55 };
  const expected = await page.evaluate(({ x, y }) => window.patinaViewer.pickSurface(x, y), click);
  assert.ok(expected, 'the click hits the surface');
  await page.mouse.click(click.x, click.y);
  await page.waitForFunction(() => window.patinaViewer.hotSpots.list.length === 2, null, { timeout: 5000 });
  const placed = (await server.api('GET', `/api/models/${igea.model.id}/hotspots`));
  const list = Array.isArray(placed) ? placed : placed.hotspots;
  const cheek = list.find((h) => h.title === 'Left cheek');
  assert.equal(cheek.body, 'Placed by the e2e test');
  const p = expected.point;
  assert.ok(Math.hypot(cheek.position[0] - p.x, cheek.position[1] - p.y, cheek.position[2] - p.z) < 1e-6, 'stored where the surface was hit');
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('shRelightingFollowsTheLightDirection', async () => {
  const sh = await server.bake('igea sh', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'site', effects: { shOcclusion: { order: 1, rays: 16 } } });
  assert.ok(sh.model.attributes.some((a) => a.name === 'sh') && !sh.model.attributes.some((a) => a.name === 'ao'));
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${sh.model.id}`);
  await waitIdle(page);
  await page.selectOption('.shpreset select', 'raking');
  await page.keyboard.press('2'); // the SH irradiance term alone
  const disc = await page.locator('canvas.light').boundingBox();
  const halves = async (name) => {
    await waitIdle(page);
    await page.screenshot({ path: artifact(name) });
    return page.evaluate(() => {
      const canvas = document.querySelector('canvas.main');
      const gl = canvas.getContext('webgl2');
      const w = gl.drawingBufferWidth;
      const h = gl.drawingBufferHeight;
      const px = new Uint8Array(w * h * 4);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const side = [0, 0];
      for (let y = 200; y < h; ++y) for (let x = 0; x < w; ++x) side[x < w / 2 ? 0 : 1] += px[(y * w + x) * 4];
      return side;
    });
  };
  await page.mouse.click(disc.x + 8, disc.y + disc.height / 2); // light from the viewer's left
  const left = await halves('viewer-igea-sh-raking-left.png');
  await page.mouse.click(disc.x + disc.width - 8, disc.y + disc.height / 2); // from the right
  const right = await halves('viewer-igea-sh-raking-right.png');
  assert.ok(left[0] > left[1] * 1.1, `lit from the left, the left half is brighter: ${left}`);
  assert.ok(right[1] > right[0] * 1.1, `lit from the right, the right half is brighter: ${right}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('uploadPageUploadsTheBunnyShowsProgressAndEndsWithAWorkingLink', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=token]', server.token);
  await page.fill('input[name=name]', 'bunny e2e');
  await page.selectOption('select[name=kind]', 'print');
  await page.fill('input[name=aoRays]', '8');
  await page.setInputFiles('input[name=mesh]', path.join(paths.shared, 'stanford-bunny.obj'));
  await page.click('button[type=submit]');
  await page.waitForSelector('.done:not([hidden])', { timeout: 60000 }).catch(async (e) => {
    throw new Error(`${e.message}; page says: ${await page.locator('.error').textContent()} / ${await page.locator('.state').textContent()}`);
  });
  await page.screenshot({ path: artifact('upload-bunny.png') });
  assert.equal(await page.locator('.upload-bar progress').evaluate((p) => p.value), 1);
  const stages = await page.locator('.stage').evaluateAll((rows) => rows.map((r) => [r.dataset.stage, r.querySelector('progress').value]));
  const names = stages.map((s) => s[0]);
  for (const stage of ['ingest', 'buildHierarchy', 'bakeAmbientOcclusion', 'encodePatches', 'publish']) {
    assert.ok(names.includes(stage), `no progress row for ${stage}: ${names}`);
  }
  for (const [name, value] of stages) assert.equal(value, 1, `${name} at ${value}`);
  assert.ok(await page.evaluate(() => window.patinaUploadPushes > 0), 'job updates were pushed over the WebSocket');
  const href = await page.locator('.view-link').getAttribute('href');
  assert.match(href, /^\/view\/\d+$/);
  await page.click('.view-link');
  await page.waitForFunction(() => window.patinaStats?.firstFrameMs, null, { timeout: 10000 });
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-bunny.png') });
  const pixels = await canvasStatistics(page);
  assert.ok(pixels.coverage > 0.05, `bunny covers ${(pixels.coverage * 100).toFixed(1)}%`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('uploadPageResumesAnInterruptedUploadAfterAReload', async () => {
  // an upload that stopped after its first MiB (as a closed tab leaves it)
  const file = path.join(paths.shared, 'stanford-bunny.obj');
  const size = fs.statSync(file).size;
  const model = await server.api('POST', '/api/models', { name: 'bunny resumed', scene: { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 4 } } } });
  const created = await fetch(`${server.url}/api/uploads`, {
    method: 'POST', headers: { Authorization: `Bearer ${server.token}`, 'Tus-Resumable': '1.0.0', 'Upload-Length': String(size) },
  });
  const location = created.headers.get('Location');
  const first = await fetch(`${server.url}${location}`, {
    method: 'PATCH',
    headers: { Authorization: `Bearer ${server.token}`, 'Tus-Resumable': '1.0.0', 'Upload-Offset': '0', 'Content-Type': 'application/offset+octet-stream' },
    body: new Uint8Array(fs.readFileSync(file)).subarray(0, 1024 * 1024),
  });
  assert.equal(first.status, 204);

  const page = await openPage(browser);
  const patches = [];
  const creations = [];
  page.on('request', (r) => {
    if (r.method() === 'PATCH') patches.push(Number(r.headers()['upload-offset']));
    if (r.method() === 'POST' && /\/api\/(models|uploads)$/.test(new URL(r.url()).pathname)) creations.push(r.url());
  });
  await page.goto(`${server.url}/upload`);
  await page.setInputFiles('input[name=mesh]', file);
  const lastModified = await page.locator('input[name=mesh]').evaluate((i) => i.files[0].lastModified);
  await page.evaluate(({ token, state }) => {
    sessionStorage.setItem('patina.token', token);
    sessionStorage.setItem('patina.upload', JSON.stringify(state));
  }, { token: server.token, state: { model: model.id, key: `stanford-bunny.obj:${size}:${lastModified}`, location } });
  await page.reload();
  await page.waitForSelector('.resume:not([hidden])');
  assert.match(await page.locator('.resume').textContent(), /stanford-bunny\.obj was interrupted/);
  await page.setInputFiles('input[name=mesh]', file);
  await page.fill('input[name=name]', 'bunny resumed');
  await page.click('button[type=submit]');
  await page.waitForSelector('.done:not([hidden])', { timeout: 60000 });
  assert.equal(patches[0], 1024 * 1024, `resumed at the server's offset, not from 0: ${patches}`);
  assert.deepEqual(creations, [], 'no new model and no new upload');
  assert.equal(await page.locator('.view-link').getAttribute('href'), `/view/${model.id}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('verticesNoPhotoSawShowTheNoDataTintWhichToggles', async () => {
  // a colour scene without photos: every vertex is uncovered (coverage 0), none gets a colour
  const bunny = await server.bake('bunny no photos', path.join(paths.shared, 'stanford-bunny.obj'),
    { version: 1, kind: 'object', effects: { color: {} } });
  const color = bunny.model.attributes.find((a) => a.name === 'color');
  assert.equal(color?.encoding, 'srgb8+coverage');
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${bunny.model.id}`);
  await waitIdle(page);
  const magenta = () => page.evaluate(() => {
    const gl = document.querySelector('canvas.main').getContext('webgl2');
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let tinted = 0;
    let object = 0;
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - 0x2a) + Math.abs(px[i + 1] - 0x2f) + Math.abs(px[i + 2] - 0x36) > 12) ++object;
      if (px[i] > px[i + 1] + 40 && px[i + 2] > px[i + 1] + 40) ++tinted;
    }
    return tinted / Math.max(1, object);
  });
  const on = await magenta();
  await page.screenshot({ path: artifact('viewer-bunny-no-data-tint.png') });
  assert.ok(on > 0.6, `no-data tint on ${(on * 100).toFixed(1)}% of the object`);
  await page.keyboard.press('n');
  await waitIdle(page);
  const off = await magenta();
  await page.screenshot({ path: artifact('viewer-bunny-no-data-off.png') });
  assert.ok(off < 0.01, `tint off, yet ${(off * 100).toFixed(1)}% magenta`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('uploadPageShowsTheErrorOfAFailedBake', async () => {
  const broken = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-')), 'broken.ply');
  fs.writeFileSync(broken, 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n');
  const page = await openPage(browser);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=token]', server.token);
  await page.fill('input[name=name]', 'broken');
  await page.selectOption('select[name=kind]', 'print');
  await page.setInputFiles('input[name=mesh]', broken);
  await page.click('button[type=submit]');
  await page.waitForSelector('p.error:not([hidden])', { timeout: 30000 });
  const text = await page.locator('p.error').textContent();
  await page.screenshot({ path: artifact('upload-failed.png') });
  assert.match(text, /^bake failed: ingest: .*broken\.ply: /, text);
  assert.equal(await page.locator('.done').isHidden(), true);
  await page.context().close();
});
