// The default look, measured (not a test; docs/look.md holds its output): a real patina-server on
// 127.0.0.1 bakes igea with everything it can have without photos (AO + SH occlusion, the
// scene's default rays), headless Chromium (SwiftShader) opens it as a new user would (/view/ID,
// 1024x768, the default error target), and each candidate look (ModelRenderer.setLook) is drawn
// from the same view and measured on the main canvas:
//   clipped   share of the object's pixels with a channel at 255 (whites that lost their detail)
//   ΔL*       CIELAB lightness of the flat regions minus the creases, where creases are the 10 %
//             of object pixels darkest in the occlusion term alone (uTerm 1) and flats the
//             brightest 50 % of it: how much of the baked occlusion the full shading keeps
//   mean L*   the object's mean lightness (a look should not win ΔL* by going dark)
//   isolated  pixels darker by > 40 (8-bit luminance) than all 8 neighbours, object all around:
//             the "isolated dark pixels" of issue 15 item 7
// Writes PNGs (half size) of the legacy and the chosen look, side by side, to --out (default
// build/test-artifacts/look).
// Usage: node tests/bench/look_bench.mjs [--out DIR] [--rays N] [--grid] [--ao-only]
import fs from 'node:fs';
import path from 'node:path';
import { PatinaServer, launchChromium, lookStatistics, openPage, paths, requireFiles, waitIdle } from '../e2e/PatinaStack.js';
import { kLegacyLook } from '../../web-client/src/render/ModelRenderer.js';

const args = process.argv.slice(2);
const option = (name, fallback) => (args.includes(name) ? args[args.indexOf(name) + 1] : fallback);
const out = path.resolve(option('--out', path.join(paths.artifacts, 'look')));
const rays = option('--rays', null);
const grid = args.includes('--grid');
const aoOnly = args.includes('--ao-only');
fs.mkdirSync(out, { recursive: true });

async function saveCanvas(page, file, scale = 0.5) {
  const data = await page.evaluate((scale) => {
    const src = document.querySelector('canvas.main');
    const c = document.createElement('canvas');
    c.width = Math.round(src.width * scale);
    c.height = Math.round(src.height * scale);
    const ctx = c.getContext('2d');
    ctx.imageSmoothingQuality = 'high';
    ctx.drawImage(src, 0, 0, c.width, c.height);
    return c.toDataURL('image/png');
  }, scale);
  fs.writeFileSync(file, Buffer.from(data.split(',')[1], 'base64'));
}

requireFiles();
const server = await new PatinaServer({ workers: 1 }).start();
const browser = await launchChromium();
try {
  // --ao-only: the print preset's AO alone (what most e2e tests bake), for the look of an AO variant
  const effects = { ambientOcclusion: rays ? { rays: Number(rays) } : {}, ...(aoOnly ? {} : { shOcclusion: rays ? { order: 1, rays: Number(rays) } : { order: 1 } }) };
  const igea = await server.bake('igea everything', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'object', effects });
  console.log(`igea baked (${JSON.stringify(effects)}) in ${igea.seconds.toFixed(1)} s; attributes ${igea.model.attributes?.map?.((a) => a.name ?? a).join(', ')}`);
  const page = await openPage(browser, { width: 1024, height: 768 });
  await page.goto(`${server.url}/view/${igea.model.id}`);
  const stats = await waitIdle(page, 120000);
  // the look the variant opened with (ModelRenderer defaultLookOf: kDefaultLook, SH ambient for SH)
  const opened = await page.evaluate(() => window.patinaViewer.modelRenderer.look());
  const occlusion = await lookStatistics(page, kLegacyLook, 1);
  await saveCanvas(page, path.join(out, `igea${aoOnly ? '-ao' : ''}-occlusion-term.png`));
  const looks = [['legacy', kLegacyLook], ['default', opened]];
  console.log(`default look: ${JSON.stringify(opened)}`);
  if (grid) {
    // --balances a/h/l,...: ambient/head-light/light triples (the defaults: the grid in docs/look.md)
    const balances = option('--balances', '0.35/0.45/0.3,0.8/0.25/0.2,1/0.2/0.2,1.2/0.15/0.15,1/0.3/0.1').split(',').map((b) => b.split('/').map(Number));
    for (const toneCurve of ['clip', 'aces', 'reinhard']) {
      for (const exposure of toneCurve === 'clip' ? [0.8, 1.0] : toneCurve === 'aces' ? [0.8, 1.0, 1.2] : [1.2, 1.6]) {
        for (const [ambient, headLight, light] of balances) {
          for (const aoOnLights of [0, 1]) looks.push([`${toneCurve} e${exposure} a${ambient}/h${headLight}/l${light} ao${aoOnLights}`, { toneCurve, exposure, ambient, headLight, light, aoOnLights }]);
        }
      }
    }
  }
  console.log(`canvas ${occlusion.w}x${occlusion.h}, object ${(occlusion.coverage * 100).toFixed(1)} % of it; error target ${stats.errorTarget} px reached ${stats.errorReached.toFixed(2)} px, ${stats.triangles} triangles`);
  console.log('| look | clipped (255) | near white (luma ≥ 235) | ΔL* flat − crease | mean L* | isolated dark pixels |');
  console.log('|---|---|---|---|---|---|');
  for (const [name, look] of looks) {
    const frame = await lookStatistics(page, look, 0);
    console.log(`| ${name} | ${(frame.clipped * 100).toFixed(2)} % | ${(frame.nearWhite * 100).toFixed(1)} % | ${frame.creaseContrast.toFixed(1)} | ${frame.meanL.toFixed(1)} | ${frame.isolated.length} ${frame.isolated.slice(0, 4).map((p) => `(${p[0]},${p[1]})`).join(' ')} |`);
    if (name === 'legacy' || name === 'default') await saveCanvas(page, path.join(out, `igea${aoOnly ? '-ao' : ''}-${name}.png`));
  }
  await page.context().close();
} finally {
  await browser.close();
  await server.stop();
}
