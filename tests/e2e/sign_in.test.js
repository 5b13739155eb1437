// Issue 19 item 2 in Chromium: sign-in for the web pages. A signed-out visitor of a staff page is
// sent to /signin.html and back; the token pasted there becomes the HttpOnly session cookie (no
// page keeps a token: nothing in sessionStorage); the upload page then creates, uploads and
// follows a bake with no token field at all; the admins' token page creates a token (its secret
// shown once) and revokes it after a confirmation; signing out sends the staff page to sign-in
// again.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, openPage, paths, requireFiles } from './PatinaStack.js';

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

// What the pages log on purpose: GET /api/session answers 401 while nobody is signed in.
const unexpectedErrors = (page) => page.errors.filter((e) => !/status of 401/.test(e));

test('signingInThroughThePageSetsAnHttpOnlyCookieAndTheUploadPageWorksWithoutAToken', async () => {
  const page = await openPage(browser, { width: 1200, height: 1000 });
  // Signed out, the upload page sends the visitor to sign in, and back afterwards.
  await page.goto(`${server.url}/upload`);
  await page.waitForURL(/\/signin\.html\?next=%2Fupload/);
  assert.equal(await page.locator('.who').isHidden(), true, 'nobody is signed in');
  await page.fill('input[name=token]', 'pt_not_a_token_at_all_000000');
  await page.click('.signin-form button[type=submit]');
  await page.waitForSelector('main.signin .error:not([hidden])');
  assert.match(await page.locator('main.signin .error').textContent(), /401 unauthorized: unknown token/);
  await page.fill('input[name=token]', server.token);
  await page.click('.signin-form button[type=submit]');
  await page.waitForURL(`${server.url}/upload`);
  await page.waitForSelector('main.upload .signed-in:has-text("Signed in as")');
  assert.match(await page.locator('main.upload .signed-in').textContent(), /\(admin\)$/);

  const cookies = await page.context().cookies(server.url);
  const session = cookies.find((c) => c.name === 'patina_session');
  const csrf = cookies.find((c) => c.name === 'patina_csrf');
  assert.ok(session && session.httpOnly && session.sameSite === 'Strict', `session cookie ${JSON.stringify(session)}`);
  assert.ok(csrf && !csrf.httpOnly && csrf.sameSite === 'Strict', `CSRF cookie ${JSON.stringify(csrf)}`);
  assert.notEqual(session.value, server.token, 'the cookie is not the token');
  assert.equal(await page.locator('input[name=token]').count(), 0, 'the upload page asks for no token');
  assert.deepEqual(await page.evaluate(() => Object.keys(sessionStorage).filter((k) => k !== 'patina.upload')), []);
  assert.equal(await page.evaluate(() => document.cookie.includes('patina_session')), false, 'HttpOnly: not readable');

  // An upload and its bake, by the cookie alone (writes carry X-CSRF-Token; the WebSocket the cookie).
  const writes = [];
  page.on('request', (r) => {
    if (!['GET', 'HEAD'].includes(r.method()) && new URL(r.url()).pathname.startsWith('/api/')) writes.push(r.headers());
  });
  await page.fill('input[name=name]', 'signed-in bunny');
  await page.selectOption('select[name=kind]', 'print');
  await page.fill('input[name=aoRays]', '8');
  await page.setInputFiles('input[name=mesh]', path.join(paths.shared, 'stanford-bunny.obj'));
  await page.click('button[type=submit]');
  await page.waitForSelector('.done:not([hidden])', { timeout: 90000 }).catch(async (e) => {
    throw new Error(`${e.message}; page says: ${await page.locator('.progress-area > p.error').textContent()} / ${await page.locator('.state').textContent()}`);
  });
  await page.screenshot({ path: artifact('signin-upload.png') });
  assert.ok(writes.length >= 3, `the writes seen: ${writes.length}`);
  for (const h of writes) {
    assert.equal(h['x-csrf-token'], csrf.value, 'every write carries the CSRF token');
    assert.equal(h.authorization, undefined, 'and no bearer token');
  }
  assert.ok(await page.evaluate(() => window.patinaUploadPushes > 0), 'job updates were pushed over the cookie WebSocket');
  assert.deepEqual(unexpectedErrors(page), []);
  await page.context().close();
});

test('theTokenPageCreatesATokenShownOnceAndRevokesItAfterAConfirmation', async () => {
  const page = await openPage(browser, { width: 1200, height: 900 });
  await page.goto(`${server.url}/tokens.html`);
  await page.waitForURL(/\/signin\.html\?next=%2Ftokens\.html/);
  await page.fill('input[name=token]', server.token);
  await page.click('.signin-form button[type=submit]');
  await page.waitForURL(`${server.url}/tokens.html`);
  await page.waitForSelector('.token-list tbody tr');

  await page.fill('.create-token input[name=label]', 'Reading room');
  await page.selectOption('.create-token select[name=role]', 'viewer');
  await page.fill('.create-token input[name=expires]', '2099-01-31T18:00');
  await page.click('.create-token button[type=submit]');
  await page.waitForSelector('.new-secret:not([hidden])');
  const secret = await page.locator('.new-secret .secret').inputValue();
  assert.match(secret, /^pt_[0-9a-f]{48}$/);
  const row = page.locator('.token-list tbody tr', { hasText: 'Reading room' });
  await row.waitFor();
  const cells = await row.locator('td').allTextContents();
  assert.equal(cells[2], 'viewer');
  assert.equal(cells[4], '—', 'never used yet');
  assert.match(cells[5], /2099/, 'the expiry entered');
  assert.equal(cells[6], 'active');
  assert.equal((await page.locator('.token-list').innerText()).includes(secret), false, 'the list never shows a secret');
  // Copy puts it on the clipboard.
  await page.context().grantPermissions(['clipboard-read', 'clipboard-write'], { origin: server.url });
  await page.click('.copy-secret');
  await page.waitForSelector('.copied:not([hidden])');
  assert.equal(await page.evaluate(() => navigator.clipboard.readText()), secret);

  // The new token works, until it is revoked here: a dismissed confirmation keeps it.
  const models = (token) => fetch(`${server.url}/api/models`, { headers: { Authorization: `Bearer ${token}` } }).then((r) => r.status);
  assert.equal(await models(secret), 200);
  page.once('dialog', (d) => d.dismiss());
  await row.locator('button.revoke').click();
  assert.equal(await models(secret), 200, 'a dismissed confirmation revokes nothing');
  page.once('dialog', (d) => {
    assert.match(d.message(), /Revoke token \d+ \(Reading room, viewer\)/);
    d.accept();
  });
  await row.locator('button.revoke').click();
  await page.waitForSelector('.token-list tbody tr:has-text("Reading room") td.state:has-text("revoked")');
  assert.equal(await row.locator('button.revoke').count(), 0);
  assert.equal(await models(secret), 401);
  await page.screenshot({ path: artifact('signin-tokens.png') });
  // Shown once: the page opened again has no secret to show.
  await page.reload();
  await page.waitForSelector('.token-list tbody tr:has-text("Reading room")');
  assert.equal(await page.locator('.new-secret').isHidden(), true);
  assert.deepEqual(unexpectedErrors(page), []);
  await page.context().close();
});

test('signingOutSendsTheStaffPageToSignInAgain', async () => {
  const page = await openPage(browser);
  await page.goto(`${server.url}/signin.html`);
  await page.fill('input[name=token]', server.token);
  await page.click('.signin-form button[type=submit]');
  await page.waitForSelector('.who:not([hidden])');
  assert.match(await page.locator('.who-line').textContent(), /^Signed in as .* \(admin\), until /);
  assert.equal(await page.locator('header .tokens-link').isVisible(), true, 'an admin is offered the token page');
  await page.goto(`${server.url}/upload`);
  await page.waitForSelector('main.upload .signed-in:has-text("Signed in as")');

  await page.goto(`${server.url}/signin.html`);
  await page.waitForSelector('.who:not([hidden])');
  await page.click('button.sign-out');
  await page.waitForSelector('.who[hidden]', { state: 'attached' });
  assert.deepEqual((await page.context().cookies(server.url)).map((c) => c.name), [], 'both cookies are cleared');
  await page.goto(`${server.url}/upload`);
  await page.waitForURL(/\/signin\.html\?next=%2Fupload/);
  await page.goto(`${server.url}/staff.html?model=1`);
  await page.waitForURL(/\/signin\.html\?next=%2Fstaff\.html%3Fmodel%3D1/);
  assert.deepEqual(unexpectedErrors(page), []);
  await page.context().close();
});
