// End-to-end (issue 19 item 3): a real patina-server bakes two generated reliefs; Debian
// Chromium (headless, SwiftShader) shows their thumbnails in the model list (loaded, 256 px
// PNGs), renames one and makes it private on its staff page, a signed-out visitor of its viewer
// URL gets the "private" page (not a failed viewer, not the list), the signed-out list leaves it
// out while the staff list shows it with its thumbnail and a "private" badge, and the staff
// page deletes the other after a confirm.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { PatinaServer, artifact, launchChromium, openPage, requireFiles, signIn } from './PatinaStack.js';

let server;
let browser;
let kept;
let doomed;

const scene = { version: 1, kind: 'object', effects: { ambientOcclusion: { rays: 8 } } };

before(async () => {
  requireFiles();
  server = await new PatinaServer({ workers: 1 }).start();
  browser = await launchChromium();
  kept = (await server.bakeGenerated('relief-kept', { kind: 'relief', triangles: 20000, seed: 3 }, scene)).model;
  doomed = (await server.bakeGenerated('relief-doomed', { kind: 'blob', triangles: 8000, seed: 4 }, scene)).model;
  assert.match(kept.thumbnail, new RegExp(`^/api/models/${kept.id}/versions/1/thumbnail\\.png$`));
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function staffPage() {
  const page = await openPage(browser);
  await signIn(page, server);
  await page.goto(`${server.url}/`);
  return page;
}

/** The natural size of the thumbnail in the list row of model `id`, once it has loaded. */
async function listedThumbnail(page, id) {
  const selector = `table.models tr[data-model="${id}"] img.thumbnail`;
  await page.waitForSelector(selector, { timeout: 15000 });
  await page.waitForFunction((s) => {
    const img = document.querySelector(s);
    return img && img.complete && img.naturalWidth > 0;
  }, selector, { timeout: 15000 });
  return page.evaluate((s) => {
    const img = document.querySelector(s);
    return { width: img.naturalWidth, height: img.naturalHeight, src: img.src };
  }, selector);
}

test('theListShowsThumbnailsAndTheStaffPageRenamesAndMakesAModelPrivateWhichASignedOutVisitorSeesAsPrivate', async () => {
  const page = await staffPage();
  await page.goto(`${server.url}/`);
  for (const m of [kept, doomed]) {
    const size = await listedThumbnail(page, m.id);
    assert.deepEqual([size.width, size.height], [256, 256], `model ${m.id}'s thumbnail`);
  }
  await page.screenshot({ path: artifact('model-list-thumbnails.png') });

  // rename and make private on the staff page
  await page.goto(`${server.url}/staff.html?model=${kept.id}`);
  await page.waitForFunction(() => document.querySelector('.manage-name')?.value === 'relief-kept', null, { timeout: 10000 });
  await page.fill('.manage-name', 'Relief (Arezzo)');
  await page.click('.manage-rename');
  await page.waitForFunction(() => document.querySelector('.model-name').textContent === 'Relief (Arezzo)', null, { timeout: 10000 });
  await page.selectOption('.manage-visibility', 'private');
  await page.click('.manage-visibility-save');
  await page.waitForFunction(() => /^Private/.test(document.querySelector('.manage-state').textContent), null, { timeout: 10000 });
  assert.equal(await page.locator('.manage-error').isHidden(), true);
  const stored = await server.api('GET', `/api/models/${kept.id}`);
  assert.equal(stored.name, 'Relief (Arezzo)');
  assert.equal(stored.visibility, 'private');
  // a bad name is refused with the server's reason on the page
  await page.fill('.manage-name', '');
  await page.click('.manage-rename');
  await page.waitForSelector('.manage-error:not([hidden])');
  assert.match(await page.locator('.manage-error').textContent(), /400 invalid_argument: model\.name: must have 1 to 200 characters/);

  // the staff list still shows it, privately loaded, with the badge
  await page.goto(`${server.url}/`);
  const size = await listedThumbnail(page, kept.id);
  assert.deepEqual([size.width, size.height], [256, 256]);
  assert.match(size.src, /^blob:/, 'a private thumbnail is read with the credentials');
  assert.equal(await page.locator(`tr[data-model="${kept.id}"] .private-badge`).textContent(), 'private');
  await page.close();

  // a signed-out visitor: the viewer URL shows the private page, the list leaves it out
  const visitor = await openPage(browser);
  await visitor.goto(`${server.url}/view/${kept.id}`);
  await visitor.waitForSelector('.private-model h2', { timeout: 15000 });
  assert.equal(await visitor.locator('.private-model h2').textContent(), 'This model is private');
  assert.equal(await visitor.locator('canvas.main').count(), 0, 'no viewer under the private page');
  assert.equal(await visitor.locator('.private-model a.sign-in').getAttribute('href'), `/signin.html?next=${encodeURIComponent(`/view/${kept.id}`)}`);
  assert.equal(await visitor.locator('.private-model').textContent().then((t) => t.includes('Relief')), false, 'nothing about the model');
  const pageErrors = visitor.errors.filter((e) => !/Failed to load resource: the server responded with a status of 401/.test(e));
  assert.deepEqual(pageErrors, [], 'no script error, only the refused fetch');
  await visitor.screenshot({ path: artifact('private-model-page.png') });
  // a model that does not exist is not "private": the viewer reports it as not found
  await visitor.goto(`${server.url}/view/987654`);
  await visitor.waitForFunction(() => /404 not_found: model 987654 not found/.test(document.body.textContent), null, { timeout: 15000 });
  assert.equal(await visitor.locator('.private-model').count(), 0);
  await visitor.goto(`${server.url}/`);
  await visitor.waitForSelector(`table.models tr[data-model="${doomed.id}"]`, { timeout: 10000 });
  assert.equal(await visitor.locator(`table.models tr[data-model="${kept.id}"]`).count(), 0);
  await visitor.close();
});

test('theStaffPageDeletesAModelAfterAConfirmAndTheListNoLongerShowsIt', async () => {
  const page = await staffPage();
  await page.goto(`${server.url}/staff.html?model=${doomed.id}`);
  await page.waitForFunction(() => document.querySelector('.manage-name')?.value === 'relief-doomed', null, { timeout: 10000 });
  // dismissed first: nothing happens
  page.once('dialog', (d) => d.dismiss());
  await page.click('.manage-delete');
  assert.equal((await server.api('GET', `/api/models/${doomed.id}`)).id, doomed.id);
  let asked = '';
  page.once('dialog', (d) => {
    asked = d.message();
    d.accept();
  });
  await Promise.all([page.waitForURL(`${server.url}/`, { timeout: 15000 }), page.click('.manage-delete')]);
  assert.match(asked, /Delete "relief-doomed"/);
  await page.waitForSelector('table.models tbody tr td', { timeout: 10000 });
  assert.equal(await page.locator(`table.models tr[data-model="${doomed.id}"]`).count(), 0);
  await assert.rejects(server.api('GET', `/api/models/${doomed.id}`), /404/);
  await page.close();
});
