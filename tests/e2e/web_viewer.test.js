// End-to-end: a real patina-server bakes igea and the bunny, Debian Chromium (headless,
// SwiftShader) opens the web client. Screenshots go to build/test-artifacts/.
import { execFileSync } from 'node:child_process';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, canvasStatistics, launchChromium, openPage, paths, requireFiles, waitIdle, signIn } from './PatinaStack.js';

let server;
let browser;
let igea;
// Wall-clock bounds (first frame within 10 s, no main-thread step of 50 ms) are asserted only
// when PATINA_TIMING=1 (tests/bench/timing_checks.sh): on a loaded CI machine they measure the
// machine, so ctest asserts the behaviour alone.
const timing = process.env.PATINA_TIMING === '1';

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

test('viewerShowsIgeaStreamsFinerNodesOnZoomAndRecentresFromTheMiniView', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await page.waitForFunction(() => window.patinaStats?.firstFrameMs, null, { timeout: timing ? 10000 : 60000 });
  if (timing) {
    const firstFrameMs = await page.evaluate(() => window.patinaStats.firstFrameMs);
    assert.ok(firstFrameMs < 10000, `first frame after ${firstFrameMs} ms`);
  }
  const first = await waitIdle(page, 60000);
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

// patina-model/2 over plain HTTP: the worker published igea as index.json + chunks.pack, and the
// viewer reads every chunk as a Range request of the pack (what it would ask nginx or a CDN).
test('viewerOverHttpRendersIgeaFromItsChunkPackWithRangeRequests', async () => {
  const page = await openPage(browser);
  const reads = [];
  page.on('requestfinished', async (request) => {
    if (!request.url().endsWith('/chunks.pack')) return;
    const response = await request.response();
    reads.push({ range: request.headers().range ?? null, status: response?.status() ?? 0 });
  });
  await page.goto(`${server.url}/view/${igea.model.id}?transport=http`);
  const idle = await waitIdle(page, 60000);
  const pixels = await canvasStatistics(page);
  await page.screenshot({ path: artifact('viewer-igea-pack.png') });
  assert.equal(idle.transport, 'http');
  assert.ok(pixels.coverage > 0.08 && pixels.coverage < 0.95, `object covers ${(pixels.coverage * 100).toFixed(1)}% of the frame`);
  assert.ok(pixels.luminanceStd > 8, `image is flat: luminance std ${pixels.luminanceStd.toFixed(2)}`);
  assert.ok(reads.length >= 1, 'chunks were read from the pack');
  for (const read of reads) {
    assert.match(read.range ?? '', /^bytes=\d+-\d+$/);
    assert.equal(read.status, 206, `${read.range} answered ${read.status}`);
  }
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
  await signIn(page, server);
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
      const { w, h, px } = window.patinaTest.pixels();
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
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=name]', 'bunny e2e');
  await page.selectOption('select[name=kind]', 'print');
  await page.fill('input[name=aoRays]', '8');
  await page.setInputFiles('input[name=mesh]', path.join(paths.shared, 'stanford-bunny.obj'));
  await page.click('button[type=submit]');
  await page.waitForSelector('.done:not([hidden])', { timeout: 60000 }).catch(async (e) => {
    throw new Error(`${e.message}; page says: ${await page.locator('.progress-area > p.error').textContent()} / ${await page.locator('.state').textContent()}`);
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
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  await page.setInputFiles('input[name=mesh]', file);
  const lastModified = await page.locator('input[name=mesh]').evaluate((i) => i.files[0].lastModified);
  await page.evaluate(({ state }) => {
    sessionStorage.setItem('patina.upload', JSON.stringify(state));
  }, { state: { model: model.id, key: `stanford-bunny.obj:${size}:${lastModified}`, location } });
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

test('aColourBakeWithNothingToMapFailsNamingWhatIsMissing', async () => {
  // issue 16: no photos and a scan without vertex colours: the bake fails, it publishes no all-"no data" model
  await assert.rejects(
    server.bake('bunny nothing to map', path.join(paths.shared, 'stanford-bunny.obj'), { version: 1, kind: 'object', effects: { color: {} } }),
    /bake of bunny nothing to map failed: .*effects\.color: nothing to map: the model has no photos and the scan has no colour \(no vertex colours, no texture\)/);
});

test('verticesNoPhotoSawShowTheNoDataTintWhichToggles', async () => {
  // a colour scene whose every photo staff excluded: every vertex is uncovered (coverage 0), none gets a colour
  const bake = path.join(path.dirname(paths.server), 'patina-bake');
  const photoDir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-tint-'));
  execFileSync(bake, ['generate-photos', '--out', photoDir, '--side', '64', '--shots', '4', '--size', '160x120'], { stdio: 'pipe' });
  const shots = [0, 1, 2, 3].map((i) => `shot_${i}.png`);
  const images = Object.fromEntries(shots.map((s) => [s, { excluded: true }]));
  const relief = await server.bake('relief every photo excluded', path.join(photoDir, 'relief.ply'),
    { version: 1, kind: 'object', effects: { color: { images } } }, 90000,
    { photos: shots.map((s) => path.join(photoDir, s)), cameras: path.join(photoDir, 'cameras.json') });
  fs.rmSync(photoDir, { recursive: true, force: true });
  const color = relief.model.attributes.find((a) => a.name === 'color');
  assert.equal(color?.encoding, 'srgb8+coverage');
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${relief.model.id}`);
  await waitIdle(page);
  const magenta = () => page.evaluate(() => {
    const { px } = window.patinaTest.pixels();
    let tinted = 0;
    let object = 0;
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - 0x2a) + Math.abs(px[i + 1] - 0x2f) + Math.abs(px[i + 2] - 0x36) > 12) ++object;
      if (px[i] > px[i + 1] + 40 && px[i + 2] > px[i + 1] + 40) ++tinted;
    }
    return tinted / Math.max(1, object);
  });
  const on = await magenta();
  await page.screenshot({ path: artifact('viewer-relief-no-data-tint.png') });
  assert.ok(on > 0.6, `no-data tint on ${(on * 100).toFixed(1)}% of the object`);
  await page.keyboard.press('n');
  await waitIdle(page);
  const off = await magenta();
  await page.screenshot({ path: artifact('viewer-relief-no-data-off.png') });
  assert.ok(off < 0.01, `tint off, yet ${(off * 100).toFixed(1)}% magenta`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('uploadPageShowsTheErrorOfAFailedBake', async () => {
  const broken = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-')), 'broken.ply');
  fs.writeFileSync(broken, 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n');
  const page = await openPage(browser);
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=name]', 'broken');
  await page.selectOption('select[name=kind]', 'print');
  await page.setInputFiles('input[name=mesh]', broken);
  await page.click('button[type=submit]');
  await page.waitForSelector('.progress-area > p.error:not([hidden])', { timeout: 30000 });
  const text = await page.locator('.progress-area > p.error').textContent();
  await page.screenshot({ path: artifact('upload-failed.png') });
  assert.match(text, /^bake failed: ingest: .*broken\.ply: /, text);
  assert.equal(await page.locator('.done').isHidden(), true);
  await page.context().close();
});

// Touch (issue 5): Chromium's touch emulation through CDP Input.dispatchTouchEvent, which the page
// sees as pointer events of type "touch" — the same path a phone or a tablet takes.
test('touchOneFingerRotatesTwoFingersPinchZoomAndPan', async () => {
  const page = await openPage(browser, { width: 960, height: 640 }, { hasTouch: true });
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await waitIdle(page);
  const cdp = await page.context().newCDPSession(page);
  const box = await page.locator('canvas.main').boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  const touch = async (type, points) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points.map(([x, y], id) => ({ x, y, id })) });
  const gesture = async (from, to, steps = 10) => {
    await touch('touchStart', from);
    for (let k = 1; k <= steps; ++k) {
      await touch('touchMove', from.map(([x, y], i) => [x + ((to[i][0] - x) * k) / steps, y + ((to[i][1] - y) * k) / steps]));
    }
    await touch('touchEnd', []);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(r)));
  };
  const view = () => page.evaluate(() => {
    const t = window.patinaViewer.trackball;
    return { target: t.target.toArray(), distance: t.distance, orientation: t.orientation.toArray(),
      size: Math.min(t.element.clientWidth, t.element.clientHeight), fov: t.camera.fov, height: t.element.clientHeight,
      pointers: t.pointers_.size, touchEvents: window.patinaTouchPointers ?? null };
  });
  await page.evaluate(() => {
    window.patinaTouchPointers = 0;
    document.querySelector('canvas.main').addEventListener('pointermove', (e) => e.pointerType === 'touch' && ++window.patinaTouchPointers);
  });
  const angleBetween = (a, b) => 2 * Math.acos(Math.min(1, Math.abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])));
  const distance3 = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

  // one finger, 200 px to the right: a rotation of 200/size·π about the screen's vertical axis
  const v0 = await view();
  await gesture([[cx - 100, cy]], [[cx + 100, cy]]);
  const v1 = await view();
  assert.ok(v1.touchEvents > 0, 'the page saw touch pointer events');
  const rotated = angleBetween(v0.orientation, v1.orientation);
  const expected = (200 / v0.size) * Math.PI;
  assert.ok(Math.abs(rotated - expected) < 0.1 * expected, `one finger rotated ${rotated.toFixed(3)} rad, expected ${expected.toFixed(3)}`);
  assert.ok(Math.abs(v1.distance - v0.distance) < 1e-9 * v0.distance && distance3(v1.target, v0.target) < 1e-9, 'rotation keeps target and distance');
  const axis = await page.evaluate(([a, b]) => {
    // the rotation between the two orientations, expressed in the camera frame before it
    const Q = window.patinaViewer.trackball.orientation.constructor;
    const qa = new Q(...a);
    const q = new Q(...b).multiply(qa.clone().invert());
    const V = window.patinaViewer.camera.position.constructor;
    const v = new V(q.x, q.y, q.z).normalize().applyQuaternion(qa.clone().invert());
    return v.toArray();
  }, [v0.orientation, v1.orientation]);
  assert.ok(Math.abs(Math.abs(axis[1]) - 1) < 0.02, `a horizontal drag turns about the screen's vertical axis: ${axis.map((x) => x.toFixed(3))}`);

  // two fingers spreading from 100 px to 300 px apart about the centre: the distance shrinks 3x
  await gesture([[cx - 50, cy], [cx + 50, cy]], [[cx - 150, cy], [cx + 150, cy]]);
  const v2 = await view();
  const zoom = v1.distance / v2.distance;
  assert.ok(Math.abs(zoom - 3) < 0.3, `pinch zoomed ${zoom.toFixed(2)}x, expected 3x`);
  assert.ok(angleBetween(v1.orientation, v2.orientation) < 1e-6, 'pinch does not rotate');
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-igea-touch-pinch.png') });

  // two fingers moving together 120 px right and 60 px down: the target pans the other way,
  // by the world size of those pixels at the target's depth (the surface follows the fingers)
  await gesture([[cx - 60, cy], [cx + 60, cy]], [[cx + 60, cy + 60], [cx + 180, cy + 60]]);
  const v3 = await view();
  const perPixel = (2 * v2.distance * Math.tan((v2.fov * Math.PI) / 360)) / v2.height;
  const moved = await page.evaluate(([a, b]) => {
    // the target's displacement in the camera frame (x right, y up)
    const t = window.patinaViewer.trackball;
    const d = t.target.clone().set(b[0] - a[0], b[1] - a[1], b[2] - a[2]).applyQuaternion(t.orientation.clone().invert());
    return d.toArray();
  }, [v2.target, v3.target]);
  assert.ok(Math.abs(moved[0] / perPixel + 120) < 12, `pan moved the target ${(moved[0] / perPixel).toFixed(1)} px along x, expected -120`);
  assert.ok(Math.abs(moved[1] / perPixel - 60) < 6, `pan moved the target ${(moved[1] / perPixel).toFixed(1)} px along y, expected +60`);
  assert.ok(Math.abs(moved[2]) < 1e-6 * v2.distance, 'pan stays in the view plane');
  assert.ok(Math.abs(v3.distance / v2.distance - 1) < 0.02, `pan kept the distance (${(v3.distance / v2.distance).toFixed(3)})`);
  assert.equal(v3.pointers, 0, 'every touch ended');
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-igea-touch-pan.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

// Issue 5: "no main-thread task over 50 ms from decoding". Decoding runs in the workers; what the
// main thread does per chunk is building the geometry from the transferred arrays and uploading
// its buffers, each on the timeline as a `patina:decode-result` / `patina:upload` measure. ctest
// asserts every chunk is measured and uploaded as it lands; with PATINA_TIMING=1 each is asserted
// under 50 ms, and no long task may owe 50 ms to them. Long tasks are reported,
// classified: a SwiftShader draw (the task holds a `patina:frame`: GPU work on a CPU rasterizer,
// not decoding), start-up (before the first frame: bundle evaluation, WebGL context, shader
// compile) or other.
test('streamingToFullResolutionLeavesNoLongTaskToDecoding', async () => {
  const page = await openPage(browser);
  await page.addInitScript(() => {
    window.patinaLongTasks = [];
    new PerformanceObserver((list) => {
      for (const e of list.getEntries()) window.patinaLongTasks.push({ start: e.startTime, duration: e.duration });
    }).observe({ type: 'longtask', buffered: true });
  });
  const nodes = (await (await fetch(`${server.url}${igea.model.index}`)).json()).nodes.length;
  await page.goto(`${server.url}/view/${igea.model.id}?error=0.05&timing=1`);
  const s = await waitIdle(page, 30000);
  assert.equal(s.nodes, nodes, `full resolution: all ${nodes} nodes in the cut (${s.nodes})`);
  const { measures, longTasks, firstFrame } = await page.evaluate(() => ({
    measures: performance.getEntriesByType('measure').filter((m) => m.name.startsWith('patina:'))
      .map((m) => ({ name: m.name.slice(7), start: m.startTime, duration: m.duration, node: m.detail })),
    longTasks: window.patinaLongTasks,
    firstFrame: window.patinaStats.firstFrameMs,
  }));
  const decoding = measures.filter((m) => m.name === 'decode-result' || m.name === 'upload');
  assert.ok(measures.filter((m) => m.name === 'decode-result').length >= nodes, 'every chunk decoded was measured');
  assert.equal(measures.filter((m) => m.name === 'upload').length, measures.filter((m) => m.name === 'decode-result').length, 'every chunk uploaded as it landed');
  const slowest = decoding.reduce((a, m) => (m.duration > a.duration ? m : a), { duration: 0 });
  if (timing) for (const m of decoding) assert.ok(m.duration < 50, `${m.name} of node ${m.node} took ${m.duration.toFixed(1)} ms on the main thread`);
  const inside = (t, m) => m.start >= t.start - 1 && m.start + m.duration <= t.start + t.duration + 1;
  const report = longTasks.map((t) => {
    const decode = decoding.filter((m) => inside(t, m)).reduce((sum, m) => sum + m.duration, 0);
    const draws = measures.filter((m) => m.name === 'frame' && inside(t, m));
    const kind = draws.length ? 'draw' : t.start + t.duration <= firstFrame ? 'start-up' : 'other';
    return { ...t, kind, decodeMs: decode, drawMs: draws.reduce((sum, m) => sum + m.duration, 0) };
  });
  fs.writeFileSync(artifact('longtasks-igea-full-resolution.json'), JSON.stringify({ slowestDecodeOrUpload: slowest, longTasks: report }, null, 1));
  console.log(`long tasks while streaming igea to full resolution: ${report.map((t) => `${t.duration.toFixed(0)} ms ${t.kind} (decode ${t.decodeMs.toFixed(1)} ms)`).join(', ') || 'none'}; slowest decode/upload step ${slowest.duration.toFixed(1)} ms (${slowest.name})`);
  if (timing) for (const t of report) assert.ok(t.decodeMs < 50, `a ${t.duration.toFixed(0)} ms task spent ${t.decodeMs.toFixed(1)} ms on decode results and uploads`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

// Sun masks and sky (issue 5): a small generated relief baked as a site in seconds (8 sun steps,
// SH order 1 with 16 rays); the viewer shows a time-of-day slider, and the shadows move: pixels
// in shadow at the first step (07:22, sun 9° up in the east) are lit at the last (sun 9° up in
// the west) and the other way round.
test('siteSceneShowsSunShadowsThatMoveWithTheTimeOfDay', async () => {
  const site = await server.bakeGenerated('relief site', { kind: 'relief', triangles: 20000, seed: 3 }, {
    version: 1, kind: 'site', units: 'm',
    effects: {
      sun: { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: 8 },
      sky: { or: { model: 'analytic', turbidity: 3 } },
      shOcclusion: { order: 1, rays: 16 },
    },
  });
  const sunmask = site.model.attributes.find((a) => a.name === 'sunmask');
  assert.equal(sunmask?.type, 'uint16', 'the bake stored a sunmask');
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${site.model.id}?step=0`);
  await waitIdle(page);
  assert.equal(await page.locator('.timeofday').isVisible(), true, 'a site with a sun has a time-of-day slider');
  assert.equal(await page.locator('.timeofday input').getAttribute('max'), '7');
  assert.equal(await page.locator('.shpreset').isHidden(), true, 'the baked sky replaces the synthetic presets');
  const index = await (await fetch(`${server.url}${site.model.index}`)).json();
  assert.ok(index.sky?.clear?.steps?.length === 8, 'the index has the clear sky per step');
  const times = index.attributes.find((a) => a.name === 'sunmask').schedule.times;
  assert.equal(await page.locator('.suntime').textContent(), times[0].slice(11, 16));
  // the lights alone, the faint head-light off: the sun only, so a pixel is lit or in shadow
  await page.keyboard.press('3');
  await page.evaluate(() => {
    window.patinaViewer.modelRenderer.uniforms.uHeadLight.value = 0;
    window.patinaViewer.invalidate();
  });
  const litMap = async (name) => {
    await waitIdle(page);
    await page.screenshot({ path: artifact(name) });
    return page.evaluate(() => {
      const { w, h, px } = window.patinaTest.pixels();
      const lit = new Int8Array(w * h); // 1 lit, 0 shadow, -1 background or mini-view
      for (let y = 0; y < h; ++y) for (let x = 0; x < w; ++x) {
        const i = y * w + x;
        const bg = Math.abs(px[4 * i] - 0x2a) + Math.abs(px[4 * i + 1] - 0x2f) + Math.abs(px[4 * i + 2] - 0x36) <= 12;
        lit[i] = bg || (x > w - 180 && y < 180) ? -1 : px[4 * i] > 24 ? 1 : 0;
      }
      return Array.from(lit);
    });
  };
  const morning = await litMap('viewer-site-morning-lights.png');
  await page.locator('.timeofday input').fill('7');
  await page.locator('.timeofday input').dispatchEvent('input');
  assert.equal(await page.locator('.suntime').textContent(), times[7].slice(11, 16));
  await page.evaluate(() => document.activeElement?.blur()); // keys go to the viewer, not the slider
  const evening = await litMap('viewer-site-evening-lights.png');
  let object = 0;
  let morningOnly = 0;
  let eveningOnly = 0;
  for (let i = 0; i < morning.length; ++i) {
    if (morning[i] < 0 || evening[i] < 0) continue;
    ++object;
    if (morning[i] === 1 && evening[i] === 0) ++morningOnly;
    if (morning[i] === 0 && evening[i] === 1) ++eveningOnly;
  }
  assert.ok(object > 0.2 * morning.length, `the relief covers ${(object / morning.length * 100).toFixed(1)}% of the frame`);
  assert.ok(morningOnly > 0.05 * object, `lit in the morning, shadowed in the evening: ${(morningOnly / object * 100).toFixed(1)}%`);
  assert.ok(eveningOnly > 0.05 * object, `shadowed in the morning, lit in the evening: ${(eveningOnly / object * 100).toFixed(1)}%`);
  // everything (sky + sun) at both times, for the artifacts
  await page.keyboard.press('1');
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-site-evening.png') });
  for (let i = 0; i < 7; ++i) await page.keyboard.press('[');
  assert.equal(await page.locator('.suntime').textContent(), times[0].slice(11, 16), '[ steps back through the day');
  await waitIdle(page);
  await page.screenshot({ path: artifact('viewer-site-morning.png') });
  assert.deepEqual(page.errors, []);
  assert.deepEqual(page.webglWarnings, []);
  await page.context().close();
});
