// End-to-end (issue 15 items 1 and 6): a real patina-server bakes igea twice (version 1:
// geometry; version 2: with ambient occlusion) and the Stanford bunny; Debian Chromium (headless,
// SwiftShader) opens the compare view (/compare, web-client/src/ui/ComparePage.js) and the viewer.
// Dragging either side moves the other to the same camera, unlinking stops it, light and display
// follow, the section plane moved on either side moves the other's (unlinked: not), and a site's
// time step; swipe mode draws the left model left of the split and the right one right of it,
// and either half drives the linked camera (unlinked: the side under the pointer); a
// layout's compare pairing opens with its links; a bad id or version is named on the page; a drag
// in the mini-view turns only the dummy until release, then the main view turns to it, in the
// viewer and in each compare side (the linked side follows; layout controls.miniView hides it).
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, openPage, paths, readCanvas, requireFiles, waitIdle } from './PatinaStack.js';

let server;
let browser;
let igea;
let bunny;

async function waitJob(job) {
  const deadline = Date.now() + 240000;
  for (;;) {
    const j = await server.api('GET', `/api/jobs/${job}`);
    if (j.state === 'done') return;
    if (j.state === 'failed' || j.state === 'cancelled' || Date.now() > deadline) throw new Error(`bake ${j.state}: ${j.error}`);
    await new Promise((r) => setTimeout(r, 250));
  }
}

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  const baked = await server.bake('igea', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'print', effects: {} }, 240000);
  const rebake = await server.api('POST', `/api/models/${baked.model.id}/bake`, { scene: { version: 1, kind: 'print', effects: { ambientOcclusion: { rays: 4 } } } });
  await waitJob(rebake.job);
  igea = await server.api('GET', `/api/models/${baked.model.id}`);
  assert.equal(igea.version, 2);
  bunny = (await server.bake('bunny', path.join(paths.shared, 'stanford-bunny.obj'), { version: 1, kind: 'print', effects: {} }, 240000)).model;
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** Waits until the compare page has both sides open, nothing in flight on either, and drawn. */
async function waitCompareIdle(page, timeout = 90000) {
  await page.waitForFunction(() => {
    const c = window.patinaCompare;
    if (c?.error) return true;
    return c?.ready && c.sides.every((s) => s.viewer.firstFrameMs && s.viewer.pageStats.idle);
  }, null, { timeout, polling: 100 });
  const error = await page.evaluate(() => window.patinaCompare.error);
  assert.equal(error, null, `the compare page says: ${error}`);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
}

// Both sides' camera matrices (world, inverse, projection) as plain arrays.
const cameras = (page) => page.evaluate(() => window.patinaCompare.sides.map((s) => {
  const c = s.viewer.camera;
  c.updateMatrixWorld();
  return { world: [...c.matrixWorld.elements], inverse: [...c.matrixWorldInverse.elements], projection: [...c.projectionMatrix.elements] };
}));

function assertSameCamera(a, b, what) {
  for (const key of ['world', 'inverse', 'projection']) {
    const worst = Math.max(...a[key].map((x, i) => Math.abs(x - b[key][i])));
    assert.ok(worst <= 1e-6, `${what}: ${key} matrices differ by ${worst}`);
  }
}

const maxDifference = (a, b) => Math.max(...a.world.map((x, i) => Math.abs(x - b.world[i])));

// A left-button drag of (dx, dy) CSS pixels from (x, y), in steps, as a user's.
async function drag(page, x, y, dx, dy, steps = 8) {
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let i = 1; i <= steps; ++i) await page.mouse.move(x + (dx * i) / steps, y + (dy * i) / steps);
  await page.mouse.up();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
}

test('draggingEitherSideMovesTheOtherToTheSameCameraAndUnlinkingStopsIt', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${igea.id}@1&right=${igea.id}@2`);
  await waitCompareIdle(page);
  // two versions of one model: each side its version's index, labelled
  const sides = await page.evaluate(() => window.patinaCompare.sides.map((s) => ({ version: s.viewer.version, indexUrl: s.viewer.headStart.indexUrl, label: s.root.querySelector('.side-label').textContent })));
  assert.equal(sides[0].version, 1);
  assert.equal(sides[1].version, 2);
  assert.match(sides[0].indexUrl, new RegExp(`/api/models/${igea.id}/versions/1/index.json$`));
  assert.match(sides[1].indexUrl, new RegExp(`/api/models/${igea.id}/versions/2/index.json$`));
  assert.equal(sides[0].label, 'igea — version 1');
  assert.equal(sides[1].label, 'igea — version 2');
  assert.equal(await page.evaluate(() => window.patinaCompare.sameFrame), true);

  const start = await cameras(page);
  assertSameCamera(start[0], start[1], 'at the start');
  await drag(page, 240, 320, 90, 40);
  const afterLeft = await cameras(page);
  assert.ok(maxDifference(afterLeft[0], start[0]) > 1e-3, 'the left drag moved the left camera');
  assertSameCamera(afterLeft[0], afterLeft[1], 'after dragging the left side');
  await drag(page, 720, 320, -60, 70);
  const afterRight = await cameras(page);
  assert.ok(maxDifference(afterRight[1], afterLeft[1]) > 1e-3, 'the right drag moved the right camera');
  assertSameCamera(afterRight[0], afterRight[1], 'after dragging the right side');
  // the wheel too (zoom about the point under the cursor)
  await page.mouse.move(700, 300);
  await page.mouse.wheel(0, -240);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
  const afterWheel = await cameras(page);
  assert.ok(maxDifference(afterWheel[1], afterRight[1]) > 1e-3, 'the wheel zoomed the right camera');
  assertSameCamera(afterWheel[0], afterWheel[1], 'after zooming the right side');

  // light and display follow too
  const light = await page.locator('.viewer.side[data-side="left"] canvas.light').boundingBox();
  await page.mouse.click(light.x + light.width * 0.2, light.y + light.height * 0.3);
  await page.locator('.viewer.side[data-side="left"] select.term').selectOption('2');
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
  const linked = await page.evaluate(() => window.patinaCompare.sides.map((s) => ({ light: s.viewer.lightControl.direction, term: s.viewer.modelRenderer.uniforms.uTerm.value })));
  assert.ok(linked[0].light[0] < 0, `the left light turned: ${linked[0].light}`);
  assert.deepEqual(linked[1].light, linked[0].light);
  assert.equal(linked[0].term, 2);
  assert.equal(linked[1].term, 2);
  await page.screenshot({ path: artifact('compare-side-by-side.png') });

  // unlinked: a drag on the left moves the left camera only
  await page.locator('input.link[data-link="camera"]').uncheck();
  await drag(page, 240, 320, 120, -20);
  const unlinked = await cameras(page);
  assert.ok(maxDifference(unlinked[0], afterWheel[0]) > 1e-3, 'the left camera moved');
  assertSameCamera(unlinked[1], afterWheel[1], 'the unlinked right side');
  await drag(page, 720, 320, 0, 80);
  const unlinkedRight = await cameras(page);
  assertSameCamera(unlinkedRight[0], unlinked[0], 'the unlinked left side');
  // linked again: the right side takes the left one's camera
  await page.locator('input.link[data-link="camera"]').check();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const relinked = await cameras(page);
  assertSameCamera(relinked[0], relinked[1], 'linked again');
  assertSameCamera(relinked[0], unlinkedRight[0], 'the left side after linking again');
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

// Both sides' section planes: on/off, the plane's equation, and what the shader draws with.
const sections = (page) => page.evaluate(() => window.patinaCompare.sides.map((s) => ({
  enabled: s.viewer.tools.section.enabled,
  equation: s.viewer.tools.section.equation,
  shader: s.viewer.modelRenderer.uniforms.uSectionPlane.value.toArray(),
  compiled: Boolean(s.viewer.modelRenderer.material.defines?.SECTION),
})));

function assertSamePlane(a, b, what) {
  assert.equal(a.enabled, b.enabled, `${what}: on on one side only`);
  const worst = Math.max(...a.equation.map((x, i) => Math.abs(x - b.equation[i])));
  assert.ok(worst <= 1e-6, `${what}: the planes differ by ${worst} (${a.equation} against ${b.equation})`);
}

// Sets a range input of one side's section panel as a user dragging it would (an input event).
const setSectionSlider = (page, side, name, value) => page.evaluate(async ([s, n, v]) => {
  const slider = document.querySelector(`.viewer.side[data-side="${s}"] .section-panel input.section-${n}`);
  slider.value = String(v);
  slider.dispatchEvent(new Event('input'));
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r))));
}, [side, name, value]);

test('movingTheSectionPlaneOnEitherSideMovesTheOtherToTheSamePlaneAndUnlinkingStopsIt', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${igea.id}@1&right=${igea.id}@2`);
  await waitCompareIdle(page);
  assert.equal(await page.locator('input.link[data-link="section"]').isChecked(), true);
  const start = await sections(page);
  assert.deepEqual(start.map((s) => s.enabled), [false, false]);
  // the left side's Section button turns both planes on
  await page.locator('.viewer.side[data-side="left"] .section-toggle').click();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
  const on = await sections(page);
  assert.deepEqual(on.map((s) => s.enabled), [true, true]);
  assertSamePlane(on[0], on[1], 'turned on');
  assert.equal(await page.locator('.viewer.side[data-side="right"] .section-panel').isVisible(), true, 'the right side shows its section panel');
  // moved and turned on the left: the right follows
  const radius = await page.evaluate(() => window.patinaCompare.sides[0].viewer.boundingSphere()[3]);
  await setSectionSlider(page, 'left', 'offset', radius * 0.3);
  await setSectionSlider(page, 'left', 'azimuth', 40);
  const moved = await sections(page);
  assert.ok(Math.max(...moved[0].equation.map((x, i) => Math.abs(x - on[0].equation[i]))) > 1e-3, 'the left plane moved');
  assertSamePlane(moved[0], moved[1], 'after moving the left plane');
  // on the right: the left follows
  await setSectionSlider(page, 'right', 'elevation', -25);
  await page.locator('.viewer.side[data-side="right"] .section-panel button[data-axis="y"]').click();
  await setSectionSlider(page, 'right', 'offset', -radius * 0.2);
  const fromRight = await sections(page);
  assert.ok(Math.abs(fromRight[1].equation[1] - 1) < 1e-9, `the right normal is +y: ${fromRight[1].equation}`);
  assertSamePlane(fromRight[0], fromRight[1], 'after moving the right plane');
  // each side draws with its plane (the shader's uniform and its SECTION variant)
  for (const s of fromRight) {
    assert.equal(s.compiled, true);
    assert.ok(Math.max(...s.shader.map((x, i) => Math.abs(x - s.equation[i]))) <= 1e-6, `shader plane ${s.shader} against ${s.equation}`);
  }
  // the panels show the followed plane
  assert.equal(Number(await page.locator('.viewer.side[data-side="left"] input.section-elevation').inputValue()), 90);
  await page.screenshot({ path: artifact('compare-section.png') });

  // unlinked: the left plane moves alone, the right one stays
  await page.locator('input.link[data-link="section"]').uncheck();
  await setSectionSlider(page, 'left', 'offset', radius * 0.1);
  const unlinked = await sections(page);
  assert.ok(Math.abs(unlinked[0].equation[3] - fromRight[0].equation[3]) > 1e-3, 'the left plane moved');
  assert.deepEqual(unlinked[1].equation, fromRight[1].equation, 'the unlinked right plane stays');
  await page.locator('.viewer.side[data-side="right"] .section-toggle').click();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  assert.deepEqual((await sections(page)).map((s) => s.enabled), [true, false], 'turning the right plane off leaves the left one');
  // linked again: the right side takes the left one's plane
  await page.locator('input.link[data-link="section"]').check();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const relinked = await sections(page);
  assertSamePlane(relinked[0], relinked[1], 'linked again');
  assert.deepEqual(relinked[0].equation, unlinked[0].equation, 'the left plane after linking again');
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

// The canvas's pixels (GL rows, bottom first) after the page has drawn.
const canvasPixels = (page) => readCanvas(page, 3);

// Over columns [x0, x1): the share of pixels that are not background and the share that differ from `other`.
function columns(image, x0, x1, other = null) {
  let object = 0;
  let differ = 0;
  let total = 0;
  for (let y = 0; y < image.h; ++y) {
    for (let x = x0; x < x1; ++x) {
      const i = (y * image.w + x) * 4;
      ++total;
      if (Math.abs(image.px[i] - 0x2a) + Math.abs(image.px[i + 1] - 0x2f) + Math.abs(image.px[i + 2] - 0x36) > 12) ++object;
      if (other && Math.abs(image.px[i] - other.px[i]) + Math.abs(image.px[i + 1] - other.px[i + 1]) + Math.abs(image.px[i + 2] - other.px[i + 2]) > 6) ++differ;
    }
  }
  return { object: object / total, differ: differ / total };
}

test('swipeModeDrawsTheLeftModelLeftOfTheSplitAndTheRightModelRightOfIt', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${igea.id}@2&right=${bunny.id}&mode=swipe`);
  await waitCompareIdle(page);
  assert.equal(await page.evaluate(() => window.patinaCompare.mode), 'swipe');
  assert.equal(await page.evaluate(() => window.patinaCompare.sameFrame), false, 'igea and the bunny keep their own frames');
  // which model is drawn where: without the mini-views (their insets follow the split)
  await page.evaluate(() => {
    for (const s of window.patinaCompare.sides) {
      s.viewer.miniViewShown = false;
      s.viewer.invalidate();
    }
  });
  const split = await canvasPixels(page);
  await page.screenshot({ path: artifact('compare-swipe.png') });
  await page.evaluate(() => window.patinaCompare.setSplit(1));
  const allLeft = await canvasPixels(page);
  await page.evaluate(() => window.patinaCompare.setSplit(0));
  const allRight = await canvasPixels(page);
  const half = split.w / 2;
  // away from the split line (the page draws no line into the canvas, but stay clear of rounding)
  const left = [0, half - 2];
  const right = [half + 2, split.w];
  // the two models look different: each side's model in its own half
  assert.ok(columns(allLeft, ...left, allRight).differ > 0.05, 'igea and the bunny differ on the left');
  assert.ok(columns(allLeft, ...right, allRight).differ > 0.05, 'igea and the bunny differ on the right');
  const leftOfSplit = columns(split, ...left, allLeft);
  const rightOfSplit = columns(split, ...right, allRight);
  assert.ok(leftOfSplit.object > 0.05, `the left model covers ${(leftOfSplit.object * 100).toFixed(1)}% left of the split`);
  assert.ok(rightOfSplit.object > 0.05, `the right model covers ${(rightOfSplit.object * 100).toFixed(1)}% right of the split`);
  assert.ok(leftOfSplit.differ < 0.001, `left of the split is the left model (${(leftOfSplit.differ * 100).toFixed(2)}% differ)`);
  assert.ok(rightOfSplit.differ < 0.001, `right of the split is the right model (${(rightOfSplit.differ * 100).toFixed(2)}% differ)`);
  // the split line drags
  await page.evaluate(() => window.patinaCompare.setSplit(0.5));
  const box = await page.locator('.swipe-line').boundingBox();
  await drag(page, box.x + box.width / 2, 300, -240, 0, 4);
  const moved = await page.evaluate(() => window.patinaCompare.split);
  assert.ok(Math.abs(moved - 0.25) < 0.01, `split after dragging the line: ${moved}`);
  // back to side by side: each half again
  await page.locator('select.compare-mode').selectOption('sideBySide');
  const areas = await page.evaluate(() => [0, 1].map((i) => window.patinaCompare.area(i)));
  assert.deepEqual(areas.map((a) => a.view), [{ x: 0, y: 0, w: 480, h: 640 }, { x: 480, y: 0, w: 480, h: 640 }]);
  assert.deepEqual(areas.map((a) => a.inset), [{ x: 350, y: 430, w: 120, h: 120 }, { x: 830, y: 430, w: 120, h: 120 }]);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('inSwipeModeEitherHalfDrivesTheLinkedCameraAndUnlinkedTheSideUnderThePointer', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${igea.id}@1&right=${igea.id}@2&mode=swipe`);
  await waitCompareIdle(page);
  assert.equal(await page.evaluate(() => window.patinaCompare.mode), 'swipe');
  // linked: a drag right of the split (the right model) moves both cameras, one left of it too
  const start = await cameras(page);
  assertSameCamera(start[0], start[1], 'at the start');
  await drag(page, 720, 320, -70, 50);
  const afterRightHalf = await cameras(page);
  assert.ok(maxDifference(afterRightHalf[1], start[1]) > 1e-3, 'a drag on the right half moved the right camera');
  assertSameCamera(afterRightHalf[0], afterRightHalf[1], 'after dragging the right half');
  await drag(page, 240, 320, 80, -30);
  const afterLeftHalf = await cameras(page);
  assert.ok(maxDifference(afterLeftHalf[0], afterRightHalf[0]) > 1e-3, 'a drag on the left half moved the left camera');
  assertSameCamera(afterLeftHalf[0], afterLeftHalf[1], 'after dragging the left half');
  // the wheel over the right half zooms about the right model's surface under the cursor, both follow
  await page.mouse.move(700, 300);
  await page.mouse.wheel(0, -240);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
  const afterWheel = await cameras(page);
  assert.ok(maxDifference(afterWheel[1], afterLeftHalf[1]) > 1e-3, 'the wheel zoomed the right camera');
  assertSameCamera(afterWheel[0], afterWheel[1], 'after zooming on the right half');

  // unlinked, the split at 0.3: the side under the pointer moves alone, x = 0.4 of the width is the right side's
  await page.evaluate(() => window.patinaCompare.setSplit(0.3));
  await page.locator('input.link[data-link="camera"]').uncheck();
  await drag(page, 960 * 0.4, 320, 60, 0);
  const unlinkedRight = await cameras(page);
  assert.ok(maxDifference(unlinkedRight[1], afterWheel[1]) > 1e-3, 'the right camera moved');
  assertSameCamera(unlinkedRight[0], afterWheel[0], 'the unlinked left side');
  await drag(page, 960 * 0.1, 320, 60, 0);
  const unlinkedLeft = await cameras(page);
  assert.ok(maxDifference(unlinkedLeft[0], afterWheel[0]) > 1e-3, 'the left camera moved');
  assertSameCamera(unlinkedLeft[1], unlinkedRight[1], 'the unlinked right side');
  // the same drag turns either side by the same angle (measured over the whole image, not the half)
  assertSameCamera(unlinkedLeft[0], unlinkedRight[1], 'the same drag on either half');
  // a drag that starts left of the split and crosses it stays with the left side
  await drag(page, 960 * 0.2, 320, 400, 40);
  const crossed = await cameras(page);
  assert.ok(maxDifference(crossed[0], unlinkedLeft[0]) > 1e-3, 'the left camera moved');
  assertSameCamera(crossed[1], unlinkedLeft[1], 'the right side, under the end of the drag');
  // linked again: the right side takes the left one's camera
  await page.locator('input.link[data-link="camera"]').check();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const relinked = await cameras(page);
  assertSameCamera(relinked[0], relinked[1], 'linked again');
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('aLayoutsComparePairingOpensWithItsLinks', async () => {
  await server.api('PUT', `/api/models/${igea.id}/layout`, {
    version: 1, compare: { left: { model: igea.id, version: 1 }, right: { model: igea.id }, link: { light: false } },
  });
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?layout=${igea.id}`);
  await waitCompareIdle(page);
  const opened = await page.evaluate(() => ({
    versions: window.patinaCompare.sides.map((s) => s.viewer.version),
    links: Object.fromEntries([...document.querySelectorAll('input.link')].map((b) => [b.dataset.link, b.checked])),
  }));
  assert.deepEqual(opened.versions, [1, 2]);
  assert.deepEqual(opened.links, { camera: true, light: false, section: true, time: true, display: true });
  // the viewer of a model whose layout has a pairing links to it
  await page.goto(`${server.url}/view/${igea.id}`);
  await waitIdle(page, 60000);
  assert.equal(await page.locator('.toolbar a.compare-link').getAttribute('href'), `/compare?layout=${igea.id}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('theTimeStepOfASiteFollowsAcrossTheLinkUntilItIsUnlinked', async () => {
  // a small generated relief baked as a site in seconds (8 sun steps), as web_viewer.test.js does
  const site = await server.bakeGenerated('relief site', { kind: 'relief', triangles: 20000, seed: 3 }, {
    version: 1, kind: 'site', units: 'm',
    effects: { sun: { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: 8 }, shOcclusion: { order: 1, rays: 16 } },
  });
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${site.model.id}&right=${site.model.id}&step=0`);
  await waitCompareIdle(page);
  const setLeftStep = (step) => page.evaluate(async (value) => {
    const slider = document.querySelector('.viewer.side[data-side="left"] .timeofday input');
    slider.value = String(value);
    slider.dispatchEvent(new Event('input'));
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r))));
    return window.patinaCompare.sides.map((s) => s.viewer.modelRenderer.sunStep);
  }, step);
  assert.deepEqual(await setLeftStep(5), [5, 5]);
  assert.equal(await page.locator('.viewer.side[data-side="right"] .timeofday input').inputValue(), '5');
  await page.locator('input.link[data-link="time"]').uncheck();
  assert.deepEqual(await setLeftStep(2), [2, 5]);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('aBadIdOrVersionIsNamedOnThePage', async () => {
  const page = await openPage(browser);
  const cases = [
    [`left=999999&right=${igea.id}`, 'left: model 999999 does not exist'],
    [`left=${igea.id}@1&right=${igea.id}@9`, `right: model ${igea.id} has no version 9`],
    [`left=abc&right=${igea.id}`, 'left: "abc" is not a model id or ID@version'],
    [`left=${igea.id}`, 'right: missing (open /compare?left=ID[@v]&right=ID[@v])'],
  ];
  for (const [query, message] of cases) {
    await page.goto(`${server.url}/compare?${query}`);
    await page.waitForSelector('.compare-errors:not([hidden])', { timeout: 20000 });
    assert.equal(await page.locator('.compare-errors').textContent(), message);
  }
  await page.context().close();
});

// The compare sides' mini-view state: main camera quaternions, dummies, inset rectangles.
const minis = (page) => page.evaluate(() => window.patinaCompare.sides.map((s) => ({
  main: s.viewer.camera.quaternion.toArray(),
  dummy: s.viewer.miniView.dummyOrientation?.toArray() ?? null,
  inset: s.viewer.insetRect(),
})));

test('eachCompareSideHasAMiniViewWhoseDummyTurnsAloneAndTheLinkedViewsFollowOnRelease', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/compare?left=${igea.id}@1&right=${igea.id}@2`);
  await waitCompareIdle(page);
  const start = await minis(page);
  // side by side at 960 x 640: 120 px insets at the bottom right of each half, 90 px up
  assert.deepEqual(start.map((m) => m.inset), [{ x: 350, y: 430, w: 120, h: 120 }, { x: 830, y: 430, w: 120, h: 120 }]);
  // each inset is drawn: its own background (#1b1f24) and the object on it
  const image = await canvasPixels(page);
  for (const r of start.map((m) => m.inset)) {
    let insetBackground = 0;
    let object = 0;
    for (let y = image.h - r.y - r.h; y < image.h - r.y; ++y) {
      for (let x = r.x; x < r.x + r.w; ++x) {
        const i = (y * image.w + x) * 4;
        const near = (rgb) => Math.abs(image.px[i] - rgb[0]) + Math.abs(image.px[i + 1] - rgb[1]) + Math.abs(image.px[i + 2] - rgb[2]) <= 12;
        if (near([0x1b, 0x1f, 0x24])) ++insetBackground;
        else if (!near([0x2a, 0x2f, 0x36])) ++object;
      }
    }
    assert.ok(insetBackground > 0.1 * r.w * r.h && object > 0.1 * r.w * r.h, `the inset at x ${r.x}: ${insetBackground} background and ${object} object pixels of ${r.w * r.h}`);
  }
  await page.screenshot({ path: artifact('compare-mini-views.png') });

  // a drag in the right inset turns the right dummy only; the main views stay
  const x = 890;
  const y = 640 - 170; // the inset's centre: 430 + 60 from the top
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let i = 1; i <= 6; ++i) await page.mouse.move(x - 8 * i, y + 3 * i);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const during = await minis(page);
  assert.deepEqual(during[0].main, start[0].main, 'the left view stays');
  assert.deepEqual(during[1].main, start[1].main, 'the right view stays while its dummy turns');
  assert.equal(during[0].dummy, null);
  assert.ok(during[1].dummy, 'the right dummy is being turned');
  assert.ok(Math.max(...during[1].dummy.map((q, i) => Math.abs(q - start[1].main[i]))) > 0.05, `the dummy turned: ${during[1].dummy}`);
  await page.mouse.up();
  await page.waitForFunction(() => window.patinaCompare.sides.every((s) => !s.viewer.trackball.animating), null, { timeout: 10000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => requestAnimationFrame(r)))));
  const released = await minis(page);
  assert.equal(released[1].dummy, null);
  const worst = Math.max(...released[1].main.map((q, i) => Math.abs(q - during[1].dummy[i])));
  assert.ok(worst <= 1e-6, `the right view took its dummy's orientation (off by ${worst})`);
  const linked = await cameras(page);
  assertSameCamera(linked[0], linked[1], 'the left view followed through the camera link');

  // unlinked, a drag in the left inset turns the left view alone on release
  await page.locator('input.link[data-link="camera"]').uncheck();
  await drag(page, 410, 470, 40, -30, 6);
  await page.waitForFunction(() => window.patinaCompare.sides.every((s) => !s.viewer.trackball.animating), null, { timeout: 10000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const unlinked = await cameras(page);
  assert.ok(maxDifference(unlinked[0], linked[0]) > 1e-3, 'the left view turned to its dummy');
  assertSameCamera(unlinked[1], linked[1], 'the unlinked right view');
  await page.locator('input.link[data-link="camera"]').check();

  // the layout flag: a side whose model's layout hides the mini-view has none, and a press there drives its view
  await server.api('PUT', `/api/models/${bunny.id}/layout`, { version: 1, controls: { miniView: false } });
  await page.goto(`${server.url}/compare?left=${igea.id}&right=${bunny.id}`);
  await waitCompareIdle(page);
  const flagged = await minis(page);
  assert.deepEqual(flagged.map((m) => m.inset), [{ x: 350, y: 430, w: 120, h: 120 }, null]);
  await drag(page, x, y, -40, 10, 6);
  const pressed = await minis(page);
  assert.equal(pressed[1].dummy, null);
  assert.ok(Math.max(...pressed[1].main.map((q, i) => Math.abs(q - flagged[1].main[i]))) > 1e-3, 'the right view turned');
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('aDragInTheMiniViewTurnsOnlyTheDummyUntilReleaseThenTheMainViewFollows', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${igea.id}`);
  await waitIdle(page, 60000);
  const before = await page.evaluate(() => window.patinaViewer.camera.quaternion.toArray());
  // the inset: 160 px, 10 px from the bottom-right corner of the 960 x 640 canvas
  const x = 960 - 10 - 80;
  const y = 640 - 10 - 80;
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let i = 1; i <= 6; ++i) await page.mouse.move(x - 8 * i, y + 3 * i);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const during = await page.evaluate(() => ({
    main: window.patinaViewer.camera.quaternion.toArray(),
    dummy: window.patinaViewer.miniView.dummyOrientation?.toArray() ?? null,
    inset: window.patinaViewer.miniView.camera.quaternion.toArray(),
  }));
  assert.deepEqual(during.main, before, 'the main view stays while the dummy turns');
  assert.ok(during.dummy, 'the dummy is being turned');
  assert.ok(Math.max(...during.dummy.map((q, i) => Math.abs(q - before[i]))) > 0.05, `the dummy turned: ${during.dummy}`);
  assert.deepEqual(during.inset, during.dummy, 'the inset shows the dummy');
  await page.mouse.up();
  await page.waitForFunction(() => !window.patinaViewer.trackball.animating, null, { timeout: 10000 });
  const released = await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => r({
    main: window.patinaViewer.camera.quaternion.toArray(), dummy: window.patinaViewer.miniView.dummyOrientation,
  }))));
  assert.equal(released.dummy, null);
  const worst = Math.max(...released.main.map((q, i) => Math.abs(q - during.dummy[i])));
  assert.ok(worst <= 1e-6, `the main view took the dummy's orientation (off by ${worst})`);
  await page.screenshot({ path: artifact('viewer-mini-view-dummy.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
