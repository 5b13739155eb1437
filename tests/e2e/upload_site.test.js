// End-to-end (issue 18 item 5): staff upload a generated relief on the upload page with the
// "site" preset and the site's data — Athens, 2004-08-01, +03:00, 8 steps. A wrong latitude shows
// its message beside the field and blocks the submit; the sun-path plot follows the fields; the
// bake's scene (the model's, and the version's = its job's) and the index's sun schedule carry the
// values entered, and the plot's instants are the schedule's. A refusal by the server (a request
// altered on its way) is shown beside the field it names. Screenshots go to build/test-artifacts/.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, openPage, paths, requireFiles, signIn } from './PatinaStack.js';

let server;
let browser;
let dir;
let relief;

before(async () => {
  requireFiles();
  const bake = path.join(path.dirname(paths.server), 'patina-bake');
  if (!fs.existsSync(bake)) throw new Error(`missing ${bake}: build it (cmake --build build --target patina-bake)`);
  dir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-e2e-site-'));
  relief = path.join(dir, 'relief.ply');
  execFileSync(bake, ['generate', '--kind', 'relief', '--triangles', '4000', '--out', relief], { stdio: 'pipe' });
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) fs.rmSync(dir, { recursive: true, force: true });
});

const athens = { latitude: '37.97', longitude: '23.72', date: '2004-08-01', timeZone: '+03:00', northAzimuthDeg: '0', steps: '8' };

async function fillSite(page, fields) {
  for (const [name, value] of Object.entries(fields)) await page.fill(`input[name=${name}]`, value);
}

const fieldError = (page, name) => page.locator(`.field-error[data-field="${name}"]`);

test('uploadPageBakesASiteAtTheLatitudeAndDateEntered', async () => {
  const page = await openPage(browser, { width: 1200, height: 1000 });
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=name]', 'relief at Athens');
  assert.equal(await page.locator('fieldset.site').isHidden(), true, 'no site fields for the object preset');
  await page.selectOption('select[name=kind]', 'site');
  assert.equal(await page.locator('fieldset.site').isVisible(), true, 'the site preset shows the site fields');
  await page.setInputFiles('input[name=mesh]', relief);
  const submit = page.locator('button[type=submit]');
  assert.equal(await submit.isDisabled(), true, 'no latitude yet: the submit waits');
  assert.equal(await fieldError(page, 'latitude').textContent(), 'latitude: required, a number in [-90, 90]');

  await fillSite(page, { ...athens, latitude: '95' });
  assert.equal(await fieldError(page, 'latitude').isVisible(), true);
  assert.equal(await fieldError(page, 'latitude').textContent(), 'latitude: must be a number in [-90, 90], got "95"');
  assert.equal(await submit.isDisabled(), true, 'latitude 95 blocks the submit');
  assert.equal(await page.locator('svg.sun-path path.path').getAttribute('d'), '', 'no path while a field is wrong');
  assert.match(await page.locator('.sun-summary').textContent(), /fix latitude/);
  await page.screenshot({ path: artifact('upload-site-bad-latitude.png'), fullPage: true });

  await page.fill('input[name=latitude]', athens.latitude);
  assert.equal(await fieldError(page, 'latitude').isHidden(), true, 'the message goes once the latitude is right');
  assert.equal(await submit.isEnabled(), true);
  for (const { name } of [{ name: 'longitude' }, { name: 'date' }, { name: 'timeZone' }, { name: 'steps' }]) {
    assert.equal(await fieldError(page, name).isHidden(), true, `${name} is accepted`);
  }
  // the plot: the day's path above the horizon, hour ticks, the 8 sampled instants
  const plot = await page.evaluate(() => ({
    d: document.querySelector('svg.sun-path path.path').getAttribute('d'),
    hours: [...document.querySelectorAll('svg.sun-path circle.hour')].map((c) => Number(c.dataset.hour)),
    steps: document.querySelectorAll('svg.sun-path circle.step').length,
    caption: document.querySelector('.sun-summary').textContent,
    sun: window.patinaSunPath,
  }));
  assert.ok(plot.d.startsWith('M') && (plot.d.match(/L/g) ?? []).length > 100, `the plot has a path: ${plot.d.slice(0, 60)}`);
  assert.deepEqual(plot.hours, [7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]);
  assert.equal(plot.steps, 8);
  assert.match(plot.caption, /^sunrise 06:30, sunset 20:33 \(\+03:00\), highest 69\.9°/);
  // the path follows the fields: another latitude, another path
  await page.fill('input[name=latitude]', '60');
  const north = await page.locator('svg.sun-path path.path').getAttribute('d');
  assert.notEqual(north, plot.d);
  await page.fill('input[name=latitude]', athens.latitude);
  assert.equal(await page.locator('svg.sun-path path.path').getAttribute('d'), plot.d);
  await page.screenshot({ path: artifact('upload-site-athens.png'), fullPage: true });

  await submit.click();
  await page.waitForSelector('.done:not([hidden])', { timeout: 90000 }).catch(async (e) => {
    throw new Error(`site bake: ${e.message}; page says: ${await page.locator('.progress-area .error').textContent()} / ${await page.locator('.state').textContent()}`);
  });
  const modelId = (await page.locator('.view-link').getAttribute('href')).split('/').pop();
  const want = { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: 8, northAzimuthDeg: 0 };
  const model = await server.api('GET', `/api/models/${modelId}`);
  assert.deepEqual(model.scene.effects.sun, want, 'the model\'s scene');
  assert.equal(model.scene.kind, 'site');
  const versions = await server.api('GET', `/api/models/${modelId}/versions`);
  const list = Array.isArray(versions) ? versions : versions.versions;
  assert.deepEqual(list[0].scene.effects.sun, want, 'the scene its job baked');
  const index = await (await fetch(`${server.url}${model.index}`)).json();
  const schedule = index.attributes.find((a) => a.name === 'sunmask').schedule;
  assert.equal(schedule.latitude, 37.97);
  assert.equal(schedule.longitude, 23.72);
  assert.equal(schedule.date, '2004-08-01');
  assert.equal(schedule.timeZone, '+03:00');
  assert.equal(schedule.times.length, 8);
  assert.match(schedule.times[0], /^2004-08-01T07:22:\d\d\+03:00$/, 'the first step half a slice after the 06:30 sunrise');
  // the instants the plot marks are the ones the bake lit
  plot.sun.steps.forEach(([elevation, azimuth], i) => {
    assert.ok(Math.abs(elevation - schedule.elevationDeg[i]) < 1e-3, `step ${i} elevation: page ${elevation}, bake ${schedule.elevationDeg[i]}`);
    assert.ok(Math.abs(azimuth - schedule.azimuthDeg[i]) < 1e-3, `step ${i} azimuth: page ${azimuth}, bake ${schedule.azimuthDeg[i]}`);
  });
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('uploadPageShowsTheServersRefusalBesideTheField', async () => {
  const page = await openPage(browser, { width: 1200, height: 1000 });
  await signIn(page, server);
  await page.goto(`${server.url}/upload`);
  await page.fill('input[name=name]', 'refused site');
  await page.selectOption('select[name=kind]', 'site');
  await page.setInputFiles('input[name=mesh]', relief);
  await fillSite(page, { ...athens, startTime: '05:00' });
  assert.equal(await fieldError(page, 'endTime').textContent(), 'end time: required with the start time (leave both empty for sunrise to sunset)');
  assert.equal(await page.locator('button[type=submit]').isDisabled(), true);
  await page.fill('input[name=endTime]', '12:00');
  assert.match(await page.locator('.sun-summary').textContent(), /; 8 steps from 05:00 to 12:00$/);
  assert.equal(await page.locator('svg.sun-path circle.step.down').count(), 2, 'the 05:26 and 06:19 steps are before the 06:30 sunrise');
  // the page sends what it checked; on the way the latitude becomes 95, as a stale or scripted
  // client might send: the server's own message must reach the page, beside the field
  let sent;
  await page.route('**/api/models', async (route) => {
    if (route.request().method() !== 'POST') return route.continue();
    sent = JSON.parse(route.request().postData());
    const altered = structuredClone(sent);
    altered.scene.effects.sun.latitude = 95;
    return route.continue({ postData: JSON.stringify(altered) });
  });
  await page.click('button[type=submit]');
  await page.waitForSelector('.progress-area > p.error:not([hidden])');
  assert.deepEqual(sent.scene.effects.sun,
    { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', northAzimuthDeg: 0, steps: 8, startTime: '05:00', endTime: '12:00' });
  assert.match(await page.locator('.progress-area > p.error').textContent(), /scene\.effects\.sun\.latitude: must be a number in \[-90, 90\], got 95/);
  assert.equal(await fieldError(page, 'latitude').isVisible(), true);
  assert.equal(await fieldError(page, 'latitude').textContent(), 'the server refused it: latitude: must be a number in [-90, 90], got 95');
  await page.screenshot({ path: artifact('upload-site-server-refusal.png'), fullPage: true });
  const models = await server.api('GET', '/api/models');
  const names = (Array.isArray(models) ? models : models.models).map((m) => m.name);
  assert.ok(!names.includes('refused site'), 'no model was made');
  await page.context().close();
});
