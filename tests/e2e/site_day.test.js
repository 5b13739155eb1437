// End-to-end, issue 18 ("a site's day as the thesis shows it", first "Done when"): a generated
// temple front — a stepped platform, columns before a cella, an entablature and a pediment
// (patina-bake generate --kind temple) — baked as a site at Athens on 2004-08-01 (sun, analytic sky, SH occlusion order 2),
// opened in Debian Chromium. With auto exposure off the sunrise frame is dim and warm against
// noon's (the step's sun through the atmosphere, sky.clear.steps[i].sun); with it on the two
// frames are about as bright; the background is the step's sky (not the clear colour, bluish at
// noon) and the sun disc is where the camera projects the step's sun direction. The time-lapse
// plays from ?play=1 and the keys step it.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { PatinaServer, artifact, launchChromium, openPage, requireFiles, waitIdle } from './PatinaStack.js';

let server;
let browser;
let site;
let index;

const kSteps = 24;

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  // patina-bake generate --kind temple (bake-worker/src/generate/temple.h): +z up, the front -y
  site = await server.bakeGenerated('temple front', { kind: 'temple', triangles: 8000 }, {
    version: 1, kind: 'site', units: 'm', up: '+z',
    effects: {
      sun: { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: kSteps },
      sky: { or: { model: 'analytic', turbidity: 3 } },
      shOcclusion: { order: 2, rays: 64 },
    },
  }, 180000);
  index = await (await fetch(`${server.url}${site.model.index}`)).json();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

// ---- page-side measurements ----

// Shows step `step` with auto exposure on or off, the mini-view off; returns the frame's
// statistics: the mean relative luminance (linear, from the sRGB pixels) and the mean linear
// R / B of the model's pixels and of the whole frame, the model's pixels being those that differ
// from the clear colour with the sky dome hidden.
function frameAt(page, step, autoExposure) {
  return page.evaluate(async ({ step, autoExposure }) => {
    const v = window.patinaViewer;
    v.miniViewShown = false;
    v.setSunStep(step);
    v.setDisplay({ autoExposure });
    const frames = (n) => window.patinaTest.frames(n);
    const read = async () => {
      v.invalidate();
      await frames(3);
      return window.patinaTest.pixels();
    };
    const { w, h, px } = await read();
    const exposure = v.modelRenderer.exposure();
    v.modelRenderer.showSky = false; // the model's pixels: not the clear colour without the sky
    const bare = await read();
    v.modelRenderer.showSky = true;
    await read(); // the frame as shown again (for the screenshot)
    const linear = (c) => {
      const x = c / 255;
      return x <= 0.04045 ? x / 12.92 : ((x + 0.055) / 1.055) ** 2.4;
    };
    const sums = { model: [0, 0, 0, 0], frame: [0, 0, 0, 0] };
    let sky = [0, 0, 0, 0, 0]; // the frame's top tenth where the model is not: r, g, b, count, clear-coloured count
    for (let i = 0; i < w * h; ++i) {
      const [r, g, b] = [linear(px[4 * i]), linear(px[4 * i + 1]), linear(px[4 * i + 2])];
      const y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
      const model = Math.abs(bare.px[4 * i] - 0x2a) + Math.abs(bare.px[4 * i + 1] - 0x2f) + Math.abs(bare.px[4 * i + 2] - 0x36) > 12;
      for (const key of model ? ['model', 'frame'] : ['frame']) {
        const s = sums[key];
        s[0] += y;
        s[1] += r;
        s[2] += b;
        s[3] += 1;
      }
      if (!model && Math.floor(i / w) > 0.9 * h) {
        sky = [sky[0] + px[4 * i], sky[1] + px[4 * i + 1], sky[2] + px[4 * i + 2], sky[3] + 1,
          sky[4] + (Math.abs(px[4 * i] - 0x2a) + Math.abs(px[4 * i + 1] - 0x2f) + Math.abs(px[4 * i + 2] - 0x36) <= 12 ? 1 : 0)];
      }
    }
    const stats = (s) => ({ luminance: s[0] / s[3], rb: s[1] / s[2], share: s[3] / (w * h) });
    return {
      model: stats(sums.model), frame: stats(sums.frame), exposure, time: v.modelRenderer.lighting.time,
      sky: { rgb: sky.slice(0, 3).map((c) => c / sky[3]), pixels: sky[3], clearColoured: sky[4] },
    };
  }, { step, autoExposure });
}

// Aims the camera from beyond the model towards step `step`'s sun, off-centre by (dAz, dEl)
// degrees, and returns where the camera projects the sun's direction (GL pixel coordinates) and
// the bright blob there: the centroid and count of pixels whose brightest channel is >= 250 in a
// 161 px square around the projection, and the frame's count of them elsewhere.
async function sunDiscAt(page, step, dAz, dEl) {
  const d = index.attributes.find((a) => a.name === 'sunmask').schedule.directions[step];
  const az = Math.atan2(d[0], d[1]) + (dAz * Math.PI) / 180;
  const el = Math.asin(d[2]) + (dEl * Math.PI) / 180;
  const forward = [Math.sin(az) * Math.cos(el), Math.cos(az) * Math.cos(el), Math.sin(el)];
  // camera basis: z back (-forward), x right of it with +z up, y up
  const z = forward.map((c) => -c);
  const xRaw = [-z[1], z[0], 0]; // up x z with up = +z
  const xLength = Math.hypot(...xRaw);
  const x = xRaw.map((c) => c / xLength);
  const y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]];
  // the rotation [x y z] as a quaternion
  const m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]];
  const trace = m[0][0] + m[1][1] + m[2][2];
  let q;
  if (trace > 0) {
    const s = 0.5 / Math.sqrt(trace + 1);
    q = [(m[2][1] - m[1][2]) * s, (m[0][2] - m[2][0]) * s, (m[1][0] - m[0][1]) * s, 0.25 / s];
  } else {
    const i = m[0][0] > m[1][1] && m[0][0] > m[2][2] ? 0 : m[1][1] > m[2][2] ? 1 : 2;
    const j = (i + 1) % 3;
    const k = (i + 2) % 3;
    const s = 2 * Math.sqrt(1 + m[i][i] - m[j][j] - m[k][k]);
    q = [0, 0, 0, (m[k][j] - m[j][k]) / s];
    q[i] = 0.25 * s;
    q[j] = (m[j][i] + m[i][j]) / s;
    q[k] = (m[k][i] + m[i][k]) / s;
  }
  return page.evaluate(async ({ step, sun, forward, q }) => {
    const v = window.patinaViewer;
    v.miniViewShown = false;
    v.setSunStep(step);
    const [cx, cy, cz, radius] = v.boundingSphere();
    // the eye 2.5 radii out towards the sun (the model behind it), the target 1 radius further
    const eye = [cx + 2.5 * radius * sun[0], cy + 2.5 * radius * sun[1], cz + 2.5 * radius * Math.max(0.3, sun[2])];
    v.trackball.target.set(eye[0] + forward[0] * radius, eye[1] + forward[1] * radius, eye[2] + forward[2] * radius);
    v.trackball.distance = radius;
    v.trackball.orientation.set(...q).normalize();
    v.trackball.apply_();
    v.invalidate();
    await window.patinaTest.frames(3);
    const camera = v.camera;
    // the sun at infinity: clip = P V (d, 0)
    const e = camera.matrixWorldInverse.elements;
    const view = [0, 1, 2].map((r) => e[r] * sun[0] + e[4 + r] * sun[1] + e[8 + r] * sun[2]);
    const p = camera.projectionMatrix.elements;
    const clip = [0, 1, 3].map((r) => p[r] * view[0] + p[4 + r] * view[1] + p[8 + r] * view[2] + p[12 + r] * 0);
    const { w, h, px } = window.patinaTest.pixels();
    const projected = [((clip[0] / clip[2] + 1) / 2) * w, ((clip[1] / clip[2] + 1) / 2) * h];
    let n = 0;
    let sx = 0;
    let sy = 0;
    let elsewhere = 0;
    let colour = [0, 0, 0];
    for (let yy = 0; yy < h; ++yy) {
      for (let xx = 0; xx < w; ++xx) {
        const i = 4 * (yy * w + xx);
        if (Math.max(px[i], px[i + 1], px[i + 2]) < 250) continue;
        if (Math.abs(xx + 0.5 - projected[0]) <= 80 && Math.abs(yy + 0.5 - projected[1]) <= 80) {
          ++n;
          sx += xx + 0.5;
          sy += yy + 0.5;
          colour = colour.map((c, k) => c + px[i + k]);
        } else {
          ++elsewhere;
        }
      }
    }
    return {
      w, h, projected, inFront: clip[2] > 0, count: n, centroid: n ? [sx / n, sy / n] : null, elsewhere, colour: colour.map((c) => (n ? c / n : 0)),
      pixelsPerDegree: h / 2 / Math.tan((camera.fov * Math.PI) / 360) * (Math.PI / 180),
    };
  }, { step, sun: d, forward, q });
}

const noonStep = () => {
  const elevations = index.attributes.find((a) => a.name === 'sunmask').schedule.elevationDeg;
  return elevations.indexOf(Math.max(...elevations));
};

test('sunriseIsDimAndWarmAgainstNoonWithAutoExposureOffAndAsBrightWithItOn', async () => {
  const steps = index.sky.clear.steps;
  assert.equal(steps.length, kSteps);
  assert.ok(steps.every((s) => Array.isArray(s.sun?.irradiance)), 'the bake wrote the sun of every step (sky.clear.steps[i].sun)');
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${site.model.id}`);
  await waitIdle(page, 60000);
  const noon = noonStep();
  assert.equal(await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep), noon, 'opens at the highest sun');
  assert.equal(await page.locator('.autoexposure input').isChecked(), true, 'auto exposure is on for a site');
  assert.equal(await page.locator('.exposure-label').textContent(), 'EV');
  assert.equal(await page.locator('select.tonecurve').inputValue(), 'aces');
  const schedule = index.attributes.find((a) => a.name === 'sunmask').schedule;
  assert.equal(await page.locator('.sunstart').textContent(), schedule.times[0].slice(11, 16), 'the scrub slider is labelled in local time');
  assert.equal(await page.locator('.sunend').textContent(), schedule.times[kSteps - 1].slice(11, 16));

  // a three-quarter view from the south-east, a little from above: the front and the east flank
  await page.evaluate(() => {
    const t = window.patinaViewer.trackball;
    const Quaternion = t.orientation.constructor;
    const Vector3 = t.target.constructor;
    const yaw = new Quaternion().setFromAxisAngle(new Vector3(0, 0, 1), Math.PI / 4);
    const pitch = new Quaternion().setFromAxisAngle(new Vector3(1, 0, 0), Math.PI / 12);
    t.orientation.premultiply(yaw).multiply(pitch);
    t.apply_();
  });
  const fixedNoon = await frameAt(page, noon, false);
  await page.screenshot({ path: artifact('site-day-noon-fixed.png') });
  const fixedDawn = await frameAt(page, 0, false);
  await page.screenshot({ path: artifact('site-day-sunrise-fixed.png') });
  const autoNoon = await frameAt(page, noon, true);
  await page.screenshot({ path: artifact('site-day-noon-auto.png') });
  const autoDawn = await frameAt(page, 0, true);
  await page.screenshot({ path: artifact('site-day-sunrise-auto.png') });
  const light = (i) => ({ l00: index.sky.clear.steps[i].sh[0], sun: index.sky.clear.steps[i].sun, elevationDeg: schedule.elevationDeg[i] });
  const report = { sunrise: schedule.times[0], noon: schedule.times[noon], light: { sunrise: light(0), noon: light(noon) }, fixedNoon, fixedDawn, autoNoon, autoDawn };
  fs.writeFileSync(artifact('site-day-frames.json'), JSON.stringify(report, null, 1));
  console.log(JSON.stringify(report));

  assert.ok(fixedNoon.model.share > 0.1, `the temple covers ${(fixedNoon.model.share * 100).toFixed(1)} % of the frame`);
  assert.equal(fixedNoon.exposure, 1, 'auto exposure off: EV 0');
  assert.equal(fixedDawn.exposure, 1);
  // auto exposure off: the sunrise is dim and warm against noon
  assert.ok(fixedDawn.frame.luminance < 0.3 * fixedNoon.frame.luminance,
    `sunrise mean luminance ${fixedDawn.frame.luminance.toFixed(4)} vs noon ${fixedNoon.frame.luminance.toFixed(4)}`);
  assert.ok(fixedDawn.model.luminance < 0.3 * fixedNoon.model.luminance,
    `the temple at sunrise ${fixedDawn.model.luminance.toFixed(4)} vs noon ${fixedNoon.model.luminance.toFixed(4)}`);
  assert.ok(fixedDawn.model.rb > 1.3 * fixedNoon.model.rb, `R/B of the temple at sunrise ${fixedDawn.model.rb.toFixed(3)} vs noon ${fixedNoon.model.rb.toFixed(3)}`);
  // auto exposure on: the two frames are about as bright
  assert.ok(autoDawn.exposure > 2 * autoNoon.exposure, `auto exposure ${autoDawn.exposure.toFixed(2)} at sunrise, ${autoNoon.exposure.toFixed(2)} at noon`);
  assert.ok(Math.abs(autoDawn.frame.luminance / autoNoon.frame.luminance - 1) < 0.25,
    `auto exposure: sunrise mean luminance ${autoDawn.frame.luminance.toFixed(4)} vs noon ${autoNoon.frame.luminance.toFixed(4)}`);
  // the background is the sky, not the clear colour, and blue at noon
  for (const f of [fixedNoon, autoNoon, autoDawn]) {
    assert.ok(f.sky.pixels > 1000 && f.sky.clearColoured < 0.01 * f.sky.pixels, `${f.time}: ${f.sky.clearColoured} of ${f.sky.pixels} sky pixels have the clear colour`);
  }
  const [r, g, b] = autoNoon.sky.rgb;
  assert.ok(b > r * 1.1 && b > g, `the noon sky is bluish: rgb ${autoNoon.sky.rgb.map((c) => c.toFixed(0))}`);
  assert.deepEqual(page.errors, []);
  assert.deepEqual(page.webglWarnings, []);
  await page.context().close();
});

test('theSunDiscIsDrawnAtTheStepsSunDirection', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${site.model.id}`);
  await waitIdle(page, 60000);
  const results = [];
  for (const [step, dAz, dEl] of [[2, 12, 6], [noonStep(), -10, -8]]) {
    const r = await sunDiscAt(page, step, dAz, dEl);
    await page.screenshot({ path: artifact(`site-day-sun-disc-step${step}.png`) });
    results.push({ step, ...r });
    assert.ok(r.inFront && r.projected[0] > 100 && r.projected[0] < r.w - 100 && r.projected[1] > 100 && r.projected[1] < r.h - 100,
      `step ${step}: the sun projects to ${r.projected.map((c) => c.toFixed(0))}`);
    // the drawn disc: 0.5° radius
    const area = Math.PI * (0.5 * r.pixelsPerDegree) ** 2;
    assert.ok(r.count > 0.5 * area && r.count < 1.6 * area, `step ${step}: ${r.count} bright pixels at the sun, a disc of ${area.toFixed(0)}`);
    const off = Math.hypot(r.centroid[0] - r.projected[0], r.centroid[1] - r.projected[1]);
    assert.ok(off < 1.5, `step ${step}: the disc's centre is ${off.toFixed(2)} px from the sun's projection`);
    assert.ok(r.elsewhere < 0.2 * r.count, `step ${step}: ${r.elsewhere} bright pixels elsewhere`);
  }
  fs.writeFileSync(artifact('site-day-sun-disc.json'), JSON.stringify(results, null, 1));
  // the low sun's disc is warmer than the high one's
  const [low, high] = results;
  assert.ok(low.colour[2] / low.colour[0] < high.colour[2] / high.colour[0], `disc colours ${low.colour.map((c) => c.toFixed(0))} vs ${high.colour.map((c) => c.toFixed(0))}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('theTimeLapsePlaysFromTheUrlAndTheKeysStepIt', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/view/${site.model.id}?step=3&play=1&speed=16`);
  await waitIdle(page, 60000).catch(() => null); // a playing day keeps drawing
  await page.waitForFunction(() => window.patinaViewer?.timeLapse?.playing, null, { timeout: 10000 });
  const first = await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep);
  await page.waitForFunction((s) => window.patinaViewer.modelRenderer.sunStep !== s, first, { timeout: 10000 });
  assert.equal(await page.locator('button.play').textContent(), '⏸');
  await page.keyboard.press(' ');
  assert.equal(await page.evaluate(() => window.patinaViewer.timeLapse.playing), false, 'Space pauses');
  assert.equal(await page.locator('button.play').textContent(), '▶');
  const paused = await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep);
  await page.keyboard.press('ArrowRight');
  assert.equal(await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep), Math.min(kSteps - 1, paused + 1), '→ steps on');
  await page.keyboard.press('ArrowLeft');
  await page.keyboard.press('ArrowLeft');
  const now = await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep);
  assert.equal(now, Math.max(0, Math.min(kSteps - 1, paused + 1) - 2), '← steps back');
  assert.equal(await page.locator('.timeofday input').inputValue(), String(now), 'the slider follows');
  assert.equal(await page.locator('.suntime').textContent(), index.attributes.find((a) => a.name === 'sunmask').schedule.times[now].slice(11, 16));
  // the play button plays; without loop the day stops at its last step
  await page.locator('.timelapse input.loop').uncheck();
  await page.locator('button.play').click();
  await page.waitForFunction(() => !window.patinaViewer.timeLapse.playing, null, { timeout: 20000 });
  assert.equal(await page.evaluate(() => window.patinaViewer.modelRenderer.sunStep), kSteps - 1);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
