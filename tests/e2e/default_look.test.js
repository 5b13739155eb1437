// End-to-end, issue 15 item 7 ("the default look shows the form"): a real patina-server bakes igea
// with everything it can have without photos (AO + SH occlusion), Debian Chromium opens it as a
// new user would (/view/ID, 1024x768, default error target), and the look it opens with is
// measured on the canvas (PatinaStack.js lookStatistics; docs/look.md has the numbers and the
// bench that chose the defaults). The old default kept the creases 19.7 L* below the flats and
// left the occlusion to a head-light-dominated sum; the bound below fails on it.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { PatinaServer, artifact, launchChromium, lookStatistics, openPage, paths, requireFiles, waitIdle } from './PatinaStack.js';
import { kDefaultLook, kLegacyLook } from '../../web-client/src/render/ModelRenderer.js';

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

// the bound between the two looks on igea (docs/look.md: legacy 19.7, default 38.1 at the
// scene's default rays; 16 rays here move each by about 1)
const kMinCreaseContrast = 28;

test('igeaWithAoAndShOpensWithCreasesVisibleAndNoClippedWhites', async () => {
  const igea = await server.bake('igea everything', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'object', effects: { ambientOcclusion: { rays: 16 }, shOcclusion: { order: 1, rays: 16 } } });
  const page = await openPage(browser, { width: 1024, height: 768 });
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await waitIdle(page, 60000);
  const { shAmbient, ...look } = kDefaultLook;
  assert.deepEqual(await page.evaluate(() => window.patinaViewer.modelRenderer.look()), { ...look, ambient: shAmbient });
  assert.equal(await page.locator('input.exposure').inputValue(), String(kDefaultLook.exposure), 'the slider shows the exposure in effect');
  await lookStatistics(page, {}, 1); // the occlusion term alone: which pixels are creases
  const opened = await lookStatistics(page, {}, 0);
  await page.screenshot({ path: artifact('viewer-igea-default-look.png') });
  const legacy = await lookStatistics(page, kLegacyLook, 0);
  await page.screenshot({ path: artifact('viewer-igea-legacy-look.png') });
  assert.ok(opened.coverage > 0.05, `igea covers ${(opened.coverage * 100).toFixed(1)} % of the frame`);
  assert.ok(opened.creaseContrast > kMinCreaseContrast, `creases only ${opened.creaseContrast.toFixed(1)} L* below the flats`);
  assert.ok(legacy.creaseContrast < kMinCreaseContrast, `the old look's crease contrast ${legacy.creaseContrast.toFixed(1)} passes the bound: it no longer tells the looks apart`);
  assert.ok(opened.clipped < 0.001 && opened.nearWhite < 0.005, `whites clip: ${(opened.clipped * 100).toFixed(2)} % at 255, ${(opened.nearWhite * 100).toFixed(2)} % near white`);
  // not bought by darkening the whole head: its mean lightness stays within 5 L* of the old one
  assert.ok(Math.abs(opened.meanL - legacy.meanL) < 5, `mean L* ${opened.meanL.toFixed(1)} vs ${legacy.meanL.toFixed(1)}`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});
