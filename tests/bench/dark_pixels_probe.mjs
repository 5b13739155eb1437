// Where igea's isolated dark pixels come from (issue 15 item 7; not a test, docs/look.md holds its
// output): bakes igea as look_bench.mjs does, opens it at 1024x768 with the legacy look (where
// they were reported), finds the pixels darker by > 40 than all 8 neighbours (lookStatistics), and
// for each casts the pixel's ray through (a) the streamed cut at the default error target, (b) the
// finest cut (every leaf) and (c) the input mesh read from igea.ply itself (three.js Raycaster on
// the raw triangles, moved by the index's origin as decoded positions are), printing the first hit's distance against the ray through its 8 neighbours,
// its normal against the view direction, and which side of the triangle is seen.
// Usage: node tests/bench/dark_pixels_probe.mjs
import fs from 'node:fs';
import path from 'node:path';
import { PatinaServer, launchChromium, lookStatistics, openPage, paths, requireFiles, waitIdle } from '../e2e/PatinaStack.js';
import { kLegacyLook } from '../../web-client/src/render/ModelRenderer.js';

// igea.ply: binary little-endian float xyz, one `tristrips` element (int list, -1 restarts)
function readIgea(file) {
  const bytes = fs.readFileSync(file);
  const end = bytes.indexOf('end_header\n') + 11;
  const vertices = Number(/element vertex (\d+)/.exec(bytes.subarray(0, end).toString())[1]);
  const positions = new Float32Array(bytes.buffer.slice(bytes.byteOffset + end, bytes.byteOffset + end + vertices * 12));
  const view = new DataView(bytes.buffer, bytes.byteOffset + end + vertices * 12);
  const count = view.getInt32(0, true);
  const triangles = [];
  let strip = [];
  const flush = () => {
    for (let i = 2; i < strip.length; ++i) {
      const [a, b, c] = i % 2 ? [strip[i - 1], strip[i - 2], strip[i]] : [strip[i - 2], strip[i - 1], strip[i]];
      if (a !== b && b !== c && a !== c) triangles.push(a, b, c);
    }
    strip = [];
  };
  for (let k = 0; k < count; ++k) {
    const v = view.getInt32(4 + k * 4, true);
    if (v < 0) flush();
    else strip.push(v);
  }
  flush();
  return { positions: Array.from(positions), triangles };
}

requireFiles();
const server = await new PatinaServer({ workers: 1 }).start();
const browser = await launchChromium();
try {
  const igea = await server.bake('igea everything', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'object', effects: { ambientOcclusion: {}, shOcclusion: { order: 1 } } });
  const input = readIgea(path.join(paths.shared, 'igea.ply'));
  console.log(`input: ${input.positions.length / 3} vertices, ${input.triangles.length / 3} triangles from strips`);
  const page = await openPage(browser, { width: 1024, height: 768 });
  await page.goto(`${server.url}/view/${igea.model.id}`);
  await waitIdle(page, 120000);
  const frame = await lookStatistics(page, kLegacyLook, 0);
  console.log(`legacy look: ${frame.isolated.length} isolated dark pixels`);
  // each pixel's ray (Viewer.pickSurfaceAll over the meshes `meshes()` gives) and its 8 neighbours'
  const probe = (label) => page.evaluate(({ pixels, label }) => {
    const v = window.patinaViewer;
    const rect = v.canvas.getBoundingClientRect();
    const eye = v.camera.position;
    const cast = (x, y) => {
      const hit = v.pickSurfaceAll(rect.left + x + 0.5, rect.top + y + 0.5)[0];
      if (!hit) return null;
      const d = hit.point.map((c, i) => c - eye.getComponent(i));
      const distance = Math.hypot(...d);
      const cos = (hit.normal[0] * d[0] + hit.normal[1] * d[1] + hit.normal[2] * d[2]) / (distance * Math.hypot(...hit.normal));
      return { distance, facing: cos < 0 ? 'front' : 'back', cos: Math.abs(cos) };
    };
    return pixels.map(([x, y, l]) => {
      const centre = cast(x, y);
      const around = [];
      for (const [dx, dy] of [[-1, -1], [0, -1], [1, -1], [-1, 0], [1, 0], [-1, 1], [0, 1], [1, 1]]) around.push(cast(x + dx, y + dy)?.distance ?? null);
      const hits = around.filter((d) => d !== null).sort((a, b) => a - b);
      const med = hits[Math.floor(hits.length / 2)] ?? null;
      return `${label} (${x},${y}) luma ${l}: ${centre ? `hit at ${(centre.distance / med).toFixed(4)} x the neighbours' median distance, ${centre.facing} face, |cos| ${centre.cos.toFixed(3)}` : 'no hit'}`;
    });
  }, { pixels: frame.isolated, label });
  console.log((await probe('default cut')).join('\n'));
  // the finest cut: every leaf (an error target far below a pixel)
  await page.evaluate(() => {
    window.patinaViewer.streaming.selector.targetError = 0.01;
    window.patinaViewer.invalidate();
  });
  await waitIdle(page, 120000);
  const finest = await lookStatistics(page, kLegacyLook, 0);
  console.log(`finest cut: ${await page.evaluate(() => window.patinaStats.triangles)} triangles drawn, ${finest.isolated.length} isolated dark pixels: ${finest.isolated.map((p) => `(${p[0]},${p[1]})`).join(' ')}`);
  console.log((await probe('finest cut')).join('\n'));
  // the input mesh, from igea.ply's own strips, in place of the cut for the rays
  await page.evaluate(({ positions, triangles }) => {
    const v = window.patinaViewer;
    // decoded positions are relative to the index's origin (protocol/README.md "position")
    const origin = v.index.origin ?? [0, 0, 0];
    positions = positions.map((c, i) => c - origin[i % 3]);
    const some = v.modelRenderer.visibleMeshes()[0];
    const geometry = new some.geometry.constructor();
    const Attribute = some.geometry.attributes.position.constructor;
    geometry.setAttribute('position', new Attribute(new Float32Array(positions), 3));
    geometry.setIndex(new Attribute(new Uint32Array(triangles), 1));
    const mesh = new some.constructor(geometry, Array.isArray(some.material) ? some.material[0] : some.material); // one material: no groups
    mesh.updateMatrixWorld();
    v.modelRenderer.visibleMeshes = () => [mesh];
  }, input);
  console.log((await probe('input mesh')).join('\n'));
} finally {
  await browser.close();
  await server.stop();
}
