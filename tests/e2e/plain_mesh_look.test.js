// End-to-end (issue 16, "done when"): a plain, uncoloured mesh uploaded through the upload page
// with the default preset, as a new user would, opens shaded grey — never the no-data tint. The
// bug this guards: the default "object" preset once ticked "colour from photos" with no photo
// chosen, and the bake's `color` attribute was all "no data", so the first model staff saw was
// magenta. Checked on the pixels the viewer draws (Chromium, SwiftShader), not on the checkbox.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, openPage, readCanvas, requireFiles, signIn, waitIdle } from './PatinaStack.js';

let server;
let browser;
let dir;
let mesh;

// A lumpy pebble: a UV sphere (rings x sectors) whose radius varies with latitude and longitude,
// written as ASCII PLY with positions only (no colour, no normals, no texture coordinates).
function writePebble(file, rings = 40, sectors = 80) {
  const vertices = [];
  for (let i = 0; i <= rings; ++i) {
    const theta = (Math.PI * i) / rings;
    for (let j = 0; j < sectors; ++j) {
      const phi = (2 * Math.PI * j) / sectors;
      const r = 1 + 0.12 * Math.sin(3 * theta) * Math.cos(4 * phi) + 0.05 * Math.cos(7 * phi);
      vertices.push([r * Math.sin(theta) * Math.cos(phi), r * Math.cos(theta), r * Math.sin(theta) * Math.sin(phi)]);
    }
  }
  const faces = [];
  for (let i = 0; i < rings; ++i) {
    for (let j = 0; j < sectors; ++j) {
      const a = i * sectors + j;
      const b = i * sectors + ((j + 1) % sectors);
      const c = a + sectors;
      const d = b + sectors;
      if (i > 0) faces.push([a, b, c]);
      if (i < rings - 1) faces.push([b, d, c]);
    }
  }
  const header = ['ply', 'format ascii 1.0', `element vertex ${vertices.length}`, 'property float x', 'property float y',
    'property float z', `element face ${faces.length}`, 'property list uchar int vertex_indices', 'end_header'];
  const body = [...vertices.map((v) => v.map((x) => x.toFixed(6)).join(' ')), ...faces.map((f) => `3 ${f.join(' ')}`)];
  fs.writeFileSync(file, `${header.join('\n')}\n${body.join('\n')}\n`);
  return faces.length;
}

before(async () => {
  requireFiles();
  dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-plain-'));
  mesh = path.join(dir, 'pebble.ply');
  writePebble(mesh);
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) fs.rmSync(dir, { recursive: true, force: true });
});

test('plainMeshUploadedWithTheDefaultPresetShowsShadedGreyNotTheNoDataTint', async () => {
  const page = await openPage(browser, { width: 1200, height: 1000 });
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  assert.equal(await page.locator('select[name=kind]').inputValue(), 'object', 'the page opens with the object preset');
  await page.fill('input[name=name]', 'plain pebble');
  await page.setInputFiles('input[name=mesh]', mesh);
  // the page has read the mesh's head (no colour properties): colour is not offered
  await page.waitForFunction(() => document.querySelector('input[name=color]').disabled);
  assert.equal(await page.locator('input[name=color]').isChecked(), false);
  await page.click('button[type=submit]');
  await page.waitForSelector('.done:not([hidden])', { timeout: 90000 }).catch(async (e) => {
    throw new Error(`bake: ${e.message}; page says: ${await page.locator('.progress-area .error').textContent()} / ${await page.locator('.state').textContent()}\n${server.log}`);
  });
  const href = await page.locator('.view-link').getAttribute('href');
  const modelId = href.split('/').pop();
  const model = await server.api('GET', `/api/models/${modelId}`);
  assert.equal(model.scene.effects.color, undefined, 'the page asked for no colour');
  const index = await (await fetch(`${server.url}${model.index}`)).json();
  const names = index.attributes.map((a) => a.name);
  assert.ok(!names.includes('color'), `no colour attribute baked: ${names.join(', ')}`);
  await page.context().close();

  // the viewer, as the link on the page opens it
  const viewer = await openPage(browser, { width: 960, height: 640 });
  await viewer.goto(new URL(href, server.url).href);
  await waitIdle(viewer, 60000);
  await viewer.evaluate(() => {
    window.patinaViewer.miniViewShown = false;
    window.patinaViewer.invalidate();
  });
  const { w, h, px } = await readCanvas(viewer, 2);
  await viewer.screenshot({ path: artifact('plain-mesh-default-preset.png') });
  const bg = [0x2a, 0x2f, 0x36];
  let object = 0;
  let notGrey = 0;
  let tinted = 0;
  let sum = 0;
  let sum2 = 0;
  let darkest = 255;
  let brightest = 0;
  let worst = null;
  for (let i = 0; i < w * h; ++i) {
    const [r, g, b] = [px[i * 4], px[i * 4 + 1], px[i * 4 + 2]];
    if (Math.abs(r - bg[0]) + Math.abs(g - bg[1]) + Math.abs(b - bg[2]) <= 12) continue;
    ++object;
    const spread = Math.max(r, g, b) - Math.min(r, g, b);
    if (spread > 8) {
      ++notGrey;
      if (!worst || spread > worst.spread) worst = { spread, rgb: [r, g, b], x: i % w, y: h - 1 - Math.floor(i / w) };
    }
    // the no-data tint (ModelRenderer uNoDataTint, linear 1, 0, 0.85): red and blue well above green
    if (r - g > 40 && b - g > 40) ++tinted;
    const l = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    sum += l;
    sum2 += l * l;
    darkest = Math.min(darkest, l);
    brightest = Math.max(brightest, l);
  }
  const mean = sum / object;
  const std = Math.sqrt(Math.max(0, sum2 / object - mean * mean));
  assert.ok(object / (w * h) > 0.05, `the pebble covers ${((object / (w * h)) * 100).toFixed(1)} % of the frame`);
  assert.equal(tinted, 0, `${tinted} of ${object} object pixels have the no-data tint`);
  // grey: the three channels within a few levels of each other (the lights and tone curve are neutral)
  assert.ok(notGrey === 0, `${notGrey} of ${object} object pixels are not grey; worst ${JSON.stringify(worst)}`);
  // shaded: the lumps turn towards and away from the lights, so the grey varies across the object
  // (measured: luma std 7.8, range 155..198 at the default look; one flat grey would give 0)
  assert.ok(std > 4 && brightest - darkest > 25,
    `shading varies too little: luma std ${std.toFixed(1)}, range ${darkest.toFixed(0)}..${brightest.toFixed(0)}`);
  assert.deepEqual(viewer.errors, []);
  await viewer.context().close();
});
