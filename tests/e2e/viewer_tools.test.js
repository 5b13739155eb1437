// End-to-end (issue 14 item 5, viewer tools): a real patina-server bakes igea, Debian Chromium
// (headless, SwiftShader) opens the viewer: the orthographic toggle gives an orthographic
// projection whose front view shows the model at its true extent; a section plane removes the
// geometry beyond it (pixels), caps the cut, and the nodes it removes whole are never requested;
// a distance measured at a coarse LOD equals, to 1e-4 of the bounding-box diagonal, the distance
// between the same pick rays' hits on the full-resolution mesh (igea.ply, read here); the Print…
// dialog submits a print and ends with links to its files that answer 200; a layout without
// tools hides them.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, openPage, paths, readCanvas, requireFiles, waitIdle, signIn } from './PatinaStack.js';

let server;
let browser;
let model;

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  const baked = await server.bake('igea', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'print', effects: {} }, 180000);
  model = baked.model;
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/** A viewer page with the staff token in session storage; `query` without the '?'. */
async function viewer(query = '', onRequest = null) {
  const page = await openPage(browser);
  if (onRequest) page.on('request', onRequest);
  await page.goto(`${server.url}/`);
  await signIn(page, server);
  await page.goto(`${server.url}/view/${model.id}${query ? `?${query}` : ''}`);
  await waitIdle(page, 90000);
  // the mini-view inset is not part of the pixels measured here (and the frame without it drawn
  // before any is read: a canvas read at once may still hold the inset)
  await page.evaluate(() => {
    window.patinaViewer.miniViewShown = false;
    window.patinaViewer.invalidate();
    return window.patinaTest.frames(2);
  });
  return page;
}

async function settle(page) {
  await page.waitForFunction(() => !window.patinaViewer.trackball.animating, null, { timeout: 10000 });
  return waitIdle(page, 90000);
}

const isObject = (px, i) => Math.abs(px[i] - 0x2a) + Math.abs(px[i + 1] - 0x2f) + Math.abs(px[i + 2] - 0x36) > 12;

/** Object pixels: their bounding box, counts left and right of `column` (default the centre) and of cap colour. */
function objectPixels({ w, h, px }, isCap = null, column = w / 2) {
  const box = { x0: Infinity, x1: -Infinity, y0: Infinity, y1: -Infinity };
  let left = 0;
  let right = 0;
  let cap = 0;
  let total = 0;
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      const i = (y * w + x) * 4;
      if (!isObject(px, i)) continue;
      box.x0 = Math.min(box.x0, x);
      box.x1 = Math.max(box.x1, x);
      box.y0 = Math.min(box.y0, y);
      box.y1 = Math.max(box.y1, y);
      if (x < column - 2) ++left;
      if (x > column + 2) ++right;
      if (isCap && isCap(px[i], px[i + 1], px[i + 2])) ++cap;
      ++total;
    }
  }
  return { box, left, right, cap, total };
}

test('theOrthoToggleGivesAnOrthographicProjectionWhoseFrontViewShowsTheModelsExtent', async () => {
  const page = await viewer();
  const before = await page.evaluate(() => [...window.patinaViewer.camera.projectionMatrix.elements]);
  assert.equal(before[11], -1, 'perspective to begin with');
  await page.selectOption('select.projection', 'front');
  await settle(page);
  const s = await page.evaluate(() => {
    const v = window.patinaViewer;
    return {
      ortho: v.camera.isOrthographicCamera === true,
      projection: [...v.camera.projectionMatrix.elements],
      view: v.tools.ortho.currentView(),
      ppu: v.tools.ortho.pixelsPerUnit(),
      bounds: v.index.bounds,
      scaleBar: { hidden: document.querySelector('.scalebar').hidden, ...document.querySelector('.scalebar').dataset, label: document.querySelector('.scalebar-label').textContent },
      units: v.index.units,
    };
  });
  assert.ok(s.ortho);
  // an orthographic projection: no perspective divide (w = 1), the same scale at any depth
  assert.equal(s.projection[3], 0);
  assert.equal(s.projection[7], 0);
  assert.equal(s.projection[11], 0);
  assert.equal(s.projection[15], 1);
  s.view.direction.forEach((c, i) => assert.ok(Math.abs(c - [0, 0, -1][i]) < 1e-9, `front looks along -z: ${s.view.direction}`));
  s.view.up.forEach((c, i) => assert.ok(Math.abs(c - [0, 1, 0][i]) < 1e-9, `front's up is +y: ${s.view.up}`));
  const pixels = objectPixels(await readCanvas(page));
  const width = (pixels.box.x1 - pixels.box.x0 + 1) / s.ppu;
  const height = (pixels.box.y1 - pixels.box.y0 + 1) / s.ppu;
  const extent = [s.bounds.max[0] - s.bounds.min[0], s.bounds.max[1] - s.bounds.min[1]];
  // within 2 px and 1 % (the coarse LOD's silhouette)
  assert.ok(Math.abs(width - extent[0]) <= 2 / s.ppu + 0.01 * extent[0], `front view width ${width} vs the model's x extent ${extent[0]} ${s.units}`);
  assert.ok(Math.abs(height - extent[1]) <= 2 / s.ppu + 0.01 * extent[1], `front view height ${height} vs the model's y extent ${extent[1]} ${s.units}`);
  // the scale bar: shown, its pixels are its length at the view's scale
  assert.equal(s.scaleBar.hidden, false);
  assert.ok(Math.abs(Number(s.scaleBar.pixels) - Number(s.scaleBar.length) * s.ppu) < 0.01, `scale bar ${JSON.stringify(s.scaleBar)} at ${s.ppu} px/unit`);
  assert.ok(s.scaleBar.label.endsWith(` ${s.units}`), `label "${s.scaleBar.label}"`);
  await page.screenshot({ path: artifact('viewer-tools-ortho-front.png') });
  // back to perspective
  await page.selectOption('select.projection', 'perspective');
  await settle(page);
  assert.equal(await page.evaluate(() => window.patinaViewer.camera.projectionMatrix.elements[11]), -1);
  assert.equal(await page.evaluate(() => document.querySelector('.scalebar').hidden), true);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('aSectionPlaneRemovesTheGeometryBeyondItCapsTheCutAndTheNodesItRemovesWholeAreNotFetched', async () => {
  // chunks by node URL over HTTP, so every node fetched is a request seen here; the orthographic
  // front view at a fine error target, so that without a section every node is fetched
  const requested = (set) => (request) => {
    const m = /\/nodes\/(\d+)(?:$|\?)/.exec(request.url());
    if (m) set.add(Number(m[1]));
  };
  const query = 'transport=http&chunks=node&ortho=front&error=0.05';
  const open = new Set();
  const pageA = await viewer(query, requested(open));
  const info = await pageA.evaluate(() => {
    const v = window.patinaViewer;
    const b = v.index.bounds;
    return { centre: [0, 1, 2].map((i) => (b.min[i] + b.max[i]) / 2), half: (b.max[0] - b.min[0]) / 2, ppu: v.tools.ortho.pixelsPerUnit(), nodes: v.index.nodes.map((n) => ({ id: n.id, sphere: n.sphere })) };
  });
  // the plane x = centre + 0.6 half-widths, removing x below it (its normal is -x); seen edge-on
  // from the front, at screen column w/2 + offset * ppu
  const [cx, cy, cz] = info.centre;
  const px = cx + 0.6 * info.half;
  const canvasA = await readCanvas(pageA);
  const column = canvasA.w / 2 + (px - cx) * info.ppu;
  const pixelsA = objectPixels(canvasA, null, column);
  await pageA.context().close();
  const removedWhole = new Set(info.nodes.filter((n) => px - n.sphere[0] > n.sphere[3]).map((n) => n.id));
  assert.ok([...open].some((id) => removedWhole.has(id)),
    `without the section some of the ${removedWhole.size} nodes wholly beyond the plane are fetched (else this test proves nothing): ${open.size} nodes fetched`);
  const cut = new Set();
  const pageB = await viewer(`${query}&section=${px},${cy},${cz},-1,0,0`, requested(cut));
  const fetchedRemoved = [...cut].filter((id) => removedWhole.has(id));
  assert.deepEqual(fetchedRemoved, [], `nodes wholly beyond the plane were requested (${removedWhole.size} such nodes)`);
  assert.ok(cut.size < open.size, `${cut.size} nodes requested with the section, ${open.size} without`);
  const cap = await pageB.evaluate(() => window.patinaViewer.modelRenderer.uniforms.uCapColor.value.toArray().map((c) => Math.round(c * 255)));
  const isCap = (r, g, b) => Math.abs(r - cap[0]) + Math.abs(g - cap[1]) + Math.abs(b - cap[2]) < 9;
  const pixelsB = objectPixels(await readCanvas(pageB), isCap, column);
  assert.ok(pixelsA.left > 5000, `without the section the removed side shows ${pixelsA.left} object pixels`);
  assert.ok(pixelsB.left < pixelsA.left * 0.005, `with it the removed side still shows ${pixelsB.left} object pixels`);
  assert.ok(pixelsB.right > pixelsA.right * 0.9, `the kept side: ${pixelsB.right} object pixels, ${pixelsA.right} before`);
  // the outer surface keeps its shading: seen edge-on, the cut shows (almost) no cap
  assert.ok(pixelsB.cap < pixelsB.total * 0.02, `cap-coloured pixels in the front view: ${pixelsB.cap} of ${pixelsB.total}`);
  await pageB.screenshot({ path: artifact('viewer-tools-section-front.png') });
  // seen from the removed side (the left view looks along +x), the cut face is capped: the inside
  // of the surface shows in the flat cap colour
  await pageB.selectOption('select.projection', 'left');
  await settle(pageB);
  const side = objectPixels(await readCanvas(pageB), isCap);
  assert.ok(side.cap > side.total * 0.05, `cap-coloured pixels: ${side.cap} of ${side.total}`);
  await pageB.screenshot({ path: artifact('viewer-tools-section-capped.png') });
  assert.deepEqual(pageB.errors, []);
  await pageB.context().close();
});

// igea.ply: binary little-endian float x,y,z vertices and one triangle strip list (-1 restarts).
function readIgea() {
  const bytes = fs.readFileSync(path.join(paths.shared, 'igea.ply'));
  const headerEnd = bytes.indexOf('end_header\n') + 'end_header\n'.length;
  const header = bytes.subarray(0, headerEnd).toString('latin1');
  assert.match(header, /format binary_little_endian 1\.0/);
  const vertexCount = Number(/element vertex (\d+)/.exec(header)[1]);
  assert.match(header, /element vertex \d+\nproperty float x\nproperty float y\nproperty float z\nelement tristrips 1\nproperty list int int vertex_indices/);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const positions = new Float64Array(vertexCount * 3);
  for (let i = 0; i < vertexCount * 3; ++i) positions[i] = view.getFloat32(headerEnd + 4 * i, true);
  let at = headerEnd + 12 * vertexCount;
  const n = view.getInt32(at, true);
  at += 4;
  const triangles = [];
  let strip = [];
  const flush = () => {
    for (let k = 2; k < strip.length; ++k) {
      const [a, b, c] = [strip[k - 2], strip[k - 1], strip[k]];
      if (a !== b && b !== c && a !== c) triangles.push(a, b, c);
    }
    strip = [];
  };
  for (let k = 0; k < n; ++k) {
    const v = view.getInt32(at + 4 * k, true);
    if (v < 0) flush();
    else strip.push(v);
  }
  flush();
  return { positions, triangles: Uint32Array.from(triangles) };
}

/** The nearest hit of the ray (both faces) on the mesh: [x,y,z] or null. */
function castOnMesh({ positions: P, triangles: T }, o, d) {
  let best = Infinity;
  for (let k = 0; k < T.length; k += 3) {
    const a = 3 * T[k];
    const b = 3 * T[k + 1];
    const c = 3 * T[k + 2];
    const e1 = [P[b] - P[a], P[b + 1] - P[a + 1], P[b + 2] - P[a + 2]];
    const e2 = [P[c] - P[a], P[c + 1] - P[a + 1], P[c + 2] - P[a + 2]];
    const p = [d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]];
    const det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
    if (det === 0) continue;
    const s = [o[0] - P[a], o[1] - P[a + 1], o[2] - P[a + 2]];
    const u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) / det;
    if (u < 0 || u > 1) continue;
    const q = [s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2], s[0] * e1[1] - s[1] * e1[0]];
    const v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
    if (v < 0 || u + v > 1) continue;
    const t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
    if (t > 0 && t < best) best = t;
  }
  return best === Infinity ? null : o.map((x, i) => x + d[i] * best);
}

const distance = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

test('aDistanceMeasuredAtACoarseLodIsTheDistanceOnTheFullResolutionMesh', async () => {
  // the coarsest cut: the root alone (its error is ~1 % of the diagonal)
  const page = await viewer('error=1000');
  const coarse = await page.evaluate(() => ({ selected: window.patinaViewer.streaming.lastCut.selected.size, nodes: window.patinaViewer.index.nodes.length }));
  assert.ok(coarse.selected < coarse.nodes / 2, `the cut is coarse: ${coarse.selected} of ${coarse.nodes} nodes`);
  await page.click('button.measure-toggle');
  assert.equal(await page.locator('.measure-panel').isVisible(), true);
  assert.match(await page.locator('.measure-note').textContent(), /full resolution/);
  const box = await page.locator('canvas.main').boundingBox();
  // two points on the face (the front view the viewer opens with)
  await page.mouse.click(box.x + box.width * 0.47, box.y + box.height * 0.38);
  await page.mouse.click(box.x + box.width * 0.53, box.y + box.height * 0.62);
  await page.waitForFunction(() => window.patinaViewer.tools.measure.entries.length === 2 && window.patinaViewer.tools.measure.settled, null, { timeout: 60000 });
  const m = await page.evaluate(() => {
    const v = window.patinaViewer;
    const t = v.tools.measure;
    return { entries: t.entries, value: t.measurement.value(), text: document.querySelector('.measure-value').textContent, origin: v.index.raw.origin ?? [0, 0, 0], bounds: v.index.bounds, units: v.index.units };
  });
  for (const e of m.entries) assert.equal(e.error, null, `refinement failed: ${e.error}`);
  assert.equal(m.value.kind, 'distance');
  assert.ok(m.entries.reduce((s, e) => s + e.nodesFetched, 0) >= 1, 'the leaf patches under the points were fetched');
  // the same rays on the full-resolution mesh (the PLY's frame is the index's plus its origin)
  const mesh = readIgea();
  const exact = m.entries.map((e) => {
    const o = e.ray.origin.map((c, i) => c + m.origin[i]);
    const hit = castOnMesh(mesh, o, e.ray.direction);
    assert.ok(hit, 'the pick ray hits the full-resolution mesh');
    return hit.map((c, i) => c - m.origin[i]);
  });
  const diagonal = distance(m.bounds.max, m.bounds.min);
  const expected = distance(exact[0], exact[1]);
  const coarseDistance = distance(m.entries[0].coarse, m.entries[1].coarse);
  console.log(`distance ${m.value.length} ${m.units}, full-resolution mesh ${expected}, coarse LOD ${coarseDistance} (diagonal ${diagonal})`);
  assert.ok(Math.abs(m.value.length - expected) <= 1e-4 * diagonal, `measured ${m.value.length}, full resolution ${expected}: off by ${Math.abs(m.value.length - expected) / diagonal} of the diagonal`);
  m.entries.forEach((e, i) => assert.ok(distance(e.refined, exact[i]) <= 1e-4 * diagonal, `point ${i}: ${e.refined} vs ${exact[i]}`));
  // and the coarse surface on screen is not: the refinement is what makes the number the scan's
  const coarseOff = Math.max(...m.entries.map((e, i) => distance(e.coarse, exact[i])));
  assert.ok(coarseOff > 1e-4 * diagonal, `the coarse picks are within ${coarseOff / diagonal} of the diagonal already`);
  assert.match(m.text, new RegExp(`^distance: [0-9.]+ ${m.units}$`));
  await page.screenshot({ path: artifact('viewer-tools-measure.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('thePrintDialogSubmitsAPrintAndEndsWithLinksToItsFilesThatAnswer200', async () => {
  const page = await viewer();
  await page.click('button.section-toggle'); // the default plane: through the centre, normal +x
  await page.click('button.print-open');
  await page.waitForSelector('.print-dialog:not([hidden])');
  await settle(page);
  assert.equal(await page.evaluate(() => window.patinaViewer.camera.isOrthographicCamera), true, 'the dialog prints the orthographic view');
  assert.equal(await page.locator('.tools-overlay polygon.print-window-outline').count(), 1, 'the print window is drawn on the view');
  // about 300 px wide
  const window0 = await page.evaluate(() => window.patinaViewer.tools.print.window);
  const mmPerUnit = { mm: 1, cm: 10, m: 1000 }[await page.evaluate(() => window.patinaViewer.index.units ?? 'mm')];
  await page.fill('.print-mmpp', String((window0.extent[0] * mmPerUnit) / 300));
  const size = await page.evaluate(() => ({ ...document.querySelector('.print-size').dataset }));
  assert.ok(Number(size.width) >= 299 && Number(size.width) <= 301, `${size.width} px wide`);
  await page.selectOption('.print-style', 'lambert');
  await page.click('.print-submit');
  await page.waitForSelector('.print-links a', { timeout: 180000 });
  const links = await page.evaluate(() => [...document.querySelectorAll('.print-links a')].map((a) => ({ text: a.textContent, href: a.href })));
  assert.equal(await page.locator('.print-error').isHidden(), true, await page.locator('.print-error').textContent());
  assert.deepEqual(links.map((l) => l.text), ['TIFF', 'preview (PNG)', 'sidecar (JSON)', 'section 1 profile (SVG)']);
  const types = [/image\/tiff/, /image\/png/, /application\/json/, /image\/svg\+xml/];
  for (const [i, l] of links.entries()) {
    const r = await fetch(l.href, { headers: { Authorization: `Bearer ${server.token}` } });
    assert.equal(r.status, 200, `${l.text} ${l.href}`);
    assert.match(r.headers.get('content-type') ?? '', types[i]);
    await r.arrayBuffer();
  }
  // what was printed is what the dialog said: its request, at the size shown
  const print = await page.evaluate(() => window.patinaViewer.tools.print.print);
  assert.equal(print.state, 'done');
  assert.equal(print.request.view, 'front');
  assert.equal(print.request.sections.length, 1);
  await page.screenshot({ path: artifact('viewer-tools-print.png') });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('aLayoutWithoutToolsHidesTheToolControlsAndTheScaleBar', async () => {
  await server.api('PUT', `/api/models/${model.id}/layout`, { version: 1, controls: { tools: false } });
  const page = await viewer('ortho=front');
  const shown = await page.evaluate(() => ({
    ortho: window.patinaViewer.camera.isOrthographicCamera === true,
    tools: [...document.querySelectorAll('.inspection-tools, .inspection-tools button, .inspection-tools select')].some((e) => e.checkVisibility()),
    scaleBar: document.querySelector('.scalebar').checkVisibility(),
  }));
  assert.deepEqual(shown, { ortho: true, tools: false, scaleBar: false });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
