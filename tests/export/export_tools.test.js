// Issue 16 "Done when", the exports: the files patina-bake writes for GET …/export.glb and
// GET …/versions/{v}/tiles/tileset.json, read by tools Patina does not control:
//  - every GLB passes the Khronos glTF-Validator (npm gltf-validator) with 0 errors;
//  - three.js GLTFLoader with DRACOLoader loads it in Node with the triangle count of the cut
//    (computed here with the web client's own CutSelector, not the exporter's), the model's
//    bounds in metres and, for a model coloured from photos, COLOR_0;
//  - Blender's glTF importer (Debian blender, headless) reads it with the same count;
//  - every tile GLB of the 3D Tiles export of igea validates; loaders.gl's Tiles3DLoader reads the
//    tileset with one tile per node, the node spheres and errors (metres);
//  - CesiumJS in Debian's Chromium loads it from 127.0.0.1, refines to the finest tiles when the
//    camera is close (tile-load events of the leaves counted), with no console errors; a
//    georeferenced site's tileset stands at its scene's latitude and longitude.
// Environment: PATINA_BAKE (patina-bake), PATINA_BLENDER_DRACO (the Draco decoder library for
// Blender's importer, tests/export/blender_draco.cpp), PATINA_DATA (../shared/data), PATINA_CHROMIUM.
/* global Cesium */
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import http from 'node:http';
import { execFileSync, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/examples/jsm/loaders/DRACOLoader.js';
import { load } from '@loaders.gl/core';
import { Tiles3DLoader } from '@loaders.gl/3d-tiles';

import { installDecoderFetch, installWorker } from './DracoNode.js';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const here = path.dirname(fileURLToPath(import.meta.url));
const bake = process.env.PATINA_BAKE ?? path.join(here, '../../build/bin/patina-bake');
const dataDir = process.env.PATINA_DATA ?? path.join(here, '../../../shared/data');
const chromiumPath = process.env.PATINA_CHROMIUM ?? '/usr/bin/chromium';
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-export-'));
const model = path.join(work, 'igea');
const tilesDir = path.join(work, 'tiles');
const siteTilesDir = path.join(work, 'site-tiles');
const site = { latitude: 37.9715, longitude: 23.7267 };
const glbs = [];  // {name, file, error, summary, index}
let index;        // igea's index.json

function run(args) {
  return JSON.parse(execFileSync(bake, args, { encoding: 'utf8', maxBuffer: 1 << 26 }));
}

// The triangles of the cut at `error` as the viewer's cut selection draws it with every chunk
// resident, no budget, and every node's error seen at full size.
function clientCutTriangles(error, of = index) {
  const patchIndex = PatchIndex.parse(of, 'index.json');
  const selector = new CutSelector(patchIndex, { targetError: error, triangleBudget: Infinity, gpuBudget: Infinity });
  const view = { intersectsSphere: () => true, projectedError: (e) => e };
  return selector.select(view, () => true).triangles;
}

before(() => {
  // igea in metres (a 10 cm head), with AO and SH so the custom attributes are exported too.
  const scene = path.join(work, 'scene.json');
  fs.writeFileSync(scene, JSON.stringify({ version: 1, kind: 'object', units: 'm',
    effects: { ambientOcclusion: { rays: 8 }, shOcclusion: { order: 1, rays: 8 } } }));
  execFileSync(bake, ['bake', '--mesh', path.join(dataDir, 'igea.ply'), '--scene', scene, '--out', model],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  index = JSON.parse(fs.readFileSync(path.join(model, 'index.json'), 'utf8'));
  const errors = [...new Set(index.nodes.map((n) => n.error))].sort((a, b) => a - b);
  // The finest cut, one in the middle, and the coarsest (the root alone).
  for (const [name, error] of [['finest', 0], ['middle', errors[Math.floor(errors.length / 2)]],
    ['coarsest', errors[errors.length - 1]]]) {
    const file = path.join(work, `${name}.glb`);
    glbs.push({ name, file, error, index, summary: run(['export', '--model', model, '--error', String(error), '--out', file]) });
  }
  // A model with baked colour (a relief photographed six times, colour from the photos), for COLOR_0.
  const photos = path.join(work, 'photos');
  execFileSync(bake, ['generate-photos', '--out', photos, '--side', '64', '--shots', '6', '--size', '160x120'], { stdio: 'pipe' });
  const colourScene = path.join(work, 'colour.json');
  fs.writeFileSync(colourScene, JSON.stringify({ version: 1, kind: 'object', effects: { color: {} } }));
  const coloured = path.join(work, 'coloured');
  execFileSync(bake, ['bake', '--mesh', path.join(photos, 'relief.ply'), '--photos', photos, '--cameras',
    path.join(photos, 'cameras.json'), '--scene', colourScene, '--out', coloured], { stdio: ['ignore', 'ignore', 'pipe'] });
  const colourFile = path.join(work, 'colour.glb');
  glbs.push({ name: 'colour', file: colourFile, error: 0, index: JSON.parse(fs.readFileSync(path.join(coloured, 'index.json'), 'utf8')),
    summary: run(['export', '--model', coloured, '--out', colourFile]) });
  run(['export', '--model', model, '--tiles', '--out', tilesDir]);
  // A georeferenced site (kind "site" with a sun at the Parthenon): its tileset's root transform
  // is east-north-up there.
  const sitePly = path.join(work, 'site.ply');
  execFileSync(bake, ['generate', '--kind', 'relief', '--triangles', '5000', '--out', sitePly], { stdio: 'pipe' });
  const siteScene = path.join(work, 'site.json');
  fs.writeFileSync(siteScene, JSON.stringify({ version: 1, kind: 'site', units: 'm', up: '+z',
    effects: { sun: { latitude: site.latitude, longitude: site.longitude, steps: 2 } } }));
  execFileSync(bake, ['bake', '--mesh', sitePly, '--scene', siteScene, '--out', path.join(work, 'site')],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  assert.equal(run(['export', '--model', path.join(work, 'site'), '--tiles', '--out', siteTilesDir]).georeferenced, true);
  site.index = JSON.parse(fs.readFileSync(path.join(work, 'site', 'index.json'), 'utf8'));
});

after(() => fs.rmSync(work, { recursive: true, force: true }));

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, { uri: path.basename(file), maxIssues: 100 });
  return report;
}

test('every GLB passes the Khronos glTF-Validator with 0 errors', async () => {
  for (const g of glbs) {
    const report = await validate(g.file);
    const errors = report.issues.messages.filter((m) => m.severity === 0);
    assert.equal(report.issues.numErrors, 0, `${g.name}: ${JSON.stringify(errors)}`);
    assert.deepEqual(report.info.extensionsRequired, ['KHR_draco_mesh_compression']);
    // The validator cannot decode Draco (it says so, UNSUPPORTED_EXTENSION, an info); it checks
    // the rest and counts the triangles the accessors declare.
    assert.equal(report.info.totalTriangleCount, g.summary.triangles, g.name);
  }
});

test('three.js GLTFLoader with DRACOLoader loads each GLB with the cut\'s triangles and bounds in metres', async () => {
  installWorker();
  const draco = new DRACOLoader().setDecoderPath(installDecoderFetch()).setDecoderConfig({ type: 'wasm' });
  const loader = new GLTFLoader().setDRACOLoader(draco);
  for (const g of glbs) {
    const bytes = fs.readFileSync(g.file);
    const gltf = await loader.parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), '');
    let triangles = 0;
    const attributes = new Set();
    gltf.scene.traverse((o) => {
      if (!o.isMesh) return;
      triangles += o.geometry.index.count / 3;
      for (const name of Object.keys(o.geometry.attributes)) attributes.add(name);
    });
    assert.equal(triangles, clientCutTriangles(g.error, g.index), `${g.name}: triangles`);
    const extras = gltf.parser.json.asset.extras.patina;
    assert.equal(extras.cut.triangles, triangles);
    assert.match(extras.patinaVersion, /^\d+\.\d+/);
    if (g.name === 'colour') {
      // COLOR_0 (three's `color`): linear RGB in [0, 1] from the photos, not the no-data grey everywhere.
      let colour = null;
      gltf.scene.traverse((o) => { if (o.isMesh) colour = o.geometry.attributes.color; });
      assert.ok(colour && colour.normalized && colour.itemSize === 3, 'COLOR_0 is a normalised VEC3');
      assert.ok(attributes.has('_coverage'), '_COVERAGE');
      const values = new Set();
      for (let i = 0; i < colour.count; ++i) values.add(colour.getX(i).toFixed(3));
      assert.ok(values.size > 10, `COLOR_0 varies (${values.size} distinct reds)`);
      assert.equal(extras.units, 'mm');
      assert.equal(extras.metresPerUnit, 0.001);
      continue;
    }
    if (g.name === 'finest') assert.equal(triangles, index.triangles, 'the finest cut is the whole scan');
    for (const name of ['position', 'normal', '_ao', '_sh0', '_sh3']) assert.ok(attributes.has(name), `${g.name}: ${name}`);
    // Bounds in metres (units "m": the index's bounds, plus its origin), within the grid's step.
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const step = index.grid.step;
    for (let k = 0; k < 3; ++k) {
      const axis = 'xyz'[k];
      const lo = index.bounds.min[k] + index.origin[k];
      const hi = index.bounds.max[k] + index.origin[k];
      if (g.name === 'finest') {
        assert.ok(Math.abs(box.min[axis] - lo) <= step && Math.abs(box.max[axis] - hi) <= step,
          `${g.name}: ${axis} bounds [${box.min[axis]}, ${box.max[axis]}] vs [${lo}, ${hi}]`);
      } else {
        // A coarser cut lies within the scan's box and spans most of it.
        assert.ok(box.min[axis] >= lo - step && box.max[axis] <= hi + step, `${g.name}: ${axis} inside`);
        assert.ok(box.max[axis] - box.min[axis] > 0.9 * (hi - lo), `${g.name}: ${axis} extent`);
      }
    }
    assert.equal(extras.units, 'm');
    assert.equal(extras.metresPerUnit, 1);
  }
});

// Debian 12's blender 3.4 importer still says np.bool, which Debian's NumPy 1.24 removed: the
// script gives NumPy the alias back before importing (nothing else of Blender is touched).
const blenderScript = `
import bpy, sys, json
import numpy
if not hasattr(numpy, 'bool'): numpy.bool = bool
path = sys.argv[sys.argv.index('--') + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
tris = 0
for ob in bpy.context.scene.objects:
    if ob.type == 'MESH':
        ob.data.calc_loop_triangles()
        tris += len(ob.data.loop_triangles)
print('PATINA_RESULT ' + json.dumps({'triangles': tris}))
`;

test('Blender\'s glTF importer (headless) reads each GLB with the same triangle count', () => {
  const script = path.join(work, 'count.py');
  fs.writeFileSync(script, blenderScript);
  const env = { ...process.env, BLENDER_EXTERN_DRACO_LIBRARY_PATH: process.env.PATINA_BLENDER_DRACO };
  assert.ok(env.BLENDER_EXTERN_DRACO_LIBRARY_PATH && fs.existsSync(env.BLENDER_EXTERN_DRACO_LIBRARY_PATH),
    'PATINA_BLENDER_DRACO names the Draco library for Blender (tests/export/blender_draco.cpp)');
  for (const g of glbs) {
    const out = spawnSync('blender', ['-b', '--factory-startup', '--python', script, '--', g.file],
      { encoding: 'utf8', env, timeout: 240000 });
    const line = (out.stdout ?? '').split('\n').find((l) => l.startsWith('PATINA_RESULT '));
    assert.ok(line, `${g.name}: blender printed no result\n${out.stdout}\n${out.stderr}`);
    assert.equal(JSON.parse(line.slice('PATINA_RESULT '.length)).triangles, g.summary.triangles, g.name);
    assert.equal(g.summary.triangles, clientCutTriangles(g.error, g.index), g.name);
  }
});

test('every tile GLB of the 3D Tiles export passes the glTF-Validator', async () => {
  const files = fs.readdirSync(tilesDir).filter((f) => f.endsWith('.glb'));
  assert.equal(files.length, index.nodes.length);
  for (const f of files) {
    const report = await validate(path.join(tilesDir, f));
    assert.equal(report.issues.numErrors, 0, `${f}: ${JSON.stringify(report.issues.messages.filter((m) => m.severity === 0))}`);
  }
});

// The page CesiumJS runs in: the tileset with its tile-load events, and the camera moves.
const cesiumPage = `<!doctype html><html><head>
<link href="/cesium/Widgets/widgets.css" rel="stylesheet"><script src="/cesium/Cesium.js"></script>
<style>html,body,#c{margin:0;width:100%;height:100%}</style></head><body><div id="c"></div><script>
window.loads = []; window.failures = [];
(async () => {
  const widget = new Cesium.CesiumWidget('c', { baseLayer: false, globe: false, skyBox: false, skyAtmosphere: false,
    requestRenderMode: false, shouldAnimate: false });
  // igea is not georeferenced: its local frame is placed on the globe (Pisa). A screen-space error
  // of 1 pixel, the Patina viewer's target.
  const tileset = await Cesium.Cesium3DTileset.fromUrl('/tiles/tileset.json', { maximumScreenSpaceError: 1,
    modelMatrix: Cesium.Transforms.eastNorthUpToFixedFrame(Cesium.Cartesian3.fromDegrees(10.4, 43.7, 0)) });
  tileset.tileLoad.addEventListener((tile) => window.loads.push({ error: tile.geometricError, leaf: tile.children.length === 0 }));
  tileset.tileFailed.addEventListener((e) => window.failures.push(String(e.message)));
  widget.scene.primitives.add(tileset);
  // A 10 cm head seen from millimetres: the default near plane (1 m) would clip it all.
  widget.camera.frustum.near = 1e-4;
  window.tileset = tileset; window.widget = widget;
  // Close to the surface: along the view ray to \`distance\` metres before the surface point at the
  // centre of the screen. Returns the distance to the surface seen at the centre afterwards.
  const centrePoint = () => widget.scene.pickPosition(new Cesium.Cartesian2(widget.canvas.clientWidth / 2,
    widget.canvas.clientHeight / 2));
  window.approachSurface = (distance) => {
    const surface = centrePoint();
    if (!surface) throw new Error('no surface at the centre of the view');
    const camera = widget.camera;
    const direction = Cesium.Cartesian3.clone(camera.directionWC);
    const destination = Cesium.Cartesian3.subtract(surface,
      Cesium.Cartesian3.multiplyByScalar(direction, distance, new Cesium.Cartesian3()), new Cesium.Cartesian3());
    camera.setView({ destination, orientation: { direction, up: Cesium.Cartesian3.clone(camera.upWC) } });
  };
  window.surfaceDistance = () => {
    const surface = centrePoint();
    return surface ? Cesium.Cartesian3.distance(surface, widget.camera.positionWC) : null;
  };

  // Resolves when the tiles the view needs are in (or after 90 s: the test then sees what came).
  window.loaded = () => new Promise((resolve) => {
    const timer = setTimeout(() => { r(); resolve('timeout'); }, 90000);
    const r = tileset.allTilesLoaded.addEventListener(() => { clearTimeout(timer); r(); resolve('loaded'); });
  });
  // The georeferenced site, as its tileset places itself: where its centre lies on the globe.
  window.siteCentre = async () => {
    const siteTiles = await Cesium.Cesium3DTileset.fromUrl('/site/tileset.json');
    const c = Cesium.Cartographic.fromCartesian(siteTiles.boundingSphere.center);
    return { latitude: Cesium.Math.toDegrees(c.latitude), longitude: Cesium.Math.toDegrees(c.longitude), height: c.height,
      radius: siteTiles.boundingSphere.radius };
  };
  window.ready = true;
})().catch((e) => { console.error('setup failed: ' + e.message); });
</script></body></html>`;

// A static server on 127.0.0.1 for the tileset and Cesium's build.
const cesiumBuild = path.join(here, 'node_modules/cesium/Build/Cesium');
function serveStatic() {
  const roots = { '/tiles/': tilesDir, '/site/': siteTilesDir, '/cesium/': cesiumBuild };
  const types = { '.json': 'application/json', '.glb': 'model/gltf-binary', '.js': 'text/javascript',
    '.css': 'text/css', '.wasm': 'application/wasm', '.html': 'text/html' };
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://127.0.0.1');
    if (url.pathname === '/favicon.ico') {
      res.writeHead(204);
      res.end();
      return;
    }
    if (url.pathname === '/') {
      res.writeHead(200, { 'content-type': 'text/html' });
      res.end(cesiumPage);
      return;
    }
    for (const [prefix, dir] of Object.entries(roots)) {
      if (!url.pathname.startsWith(prefix)) continue;
      const file = path.normalize(path.join(dir, decodeURIComponent(url.pathname.slice(prefix.length))));
      if (!file.startsWith(dir) || !fs.existsSync(file) || !fs.statSync(file).isFile()) break;
      res.writeHead(200, { 'content-type': types[path.extname(file)] ?? 'application/octet-stream' });
      fs.createReadStream(file).pipe(res);
      return;
    }
    res.writeHead(404);
    res.end();
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

function tilesOf(tile, out = []) {
  out.push(tile);
  for (const c of tile.children ?? []) tilesOf(c, out);
  return out;
}

test('loaders.gl Tiles3DLoader reads the tileset: a tile per node, the node spheres and errors', async () => {
  const server = await serveStatic();
  try {
    const url = `http://127.0.0.1:${server.address().port}/tiles/tileset.json`;
    const tileset = await load(url, Tiles3DLoader);
    const tiles = tilesOf(tileset.root);
    assert.equal(tiles.length, index.nodes.length + (index.roots.length > 1 ? 1 : 0));
    const metres = 1;  // units "m"
    const byUri = new Map(tiles.filter((t) => t.contentUrl).map((t) => [path.basename(t.contentUrl), t]));
    assert.equal(byUri.size, index.nodes.length);
    for (const node of index.nodes) {
      const tile = byUri.get(`n${node.id}.glb`);
      assert.ok(tile, `node ${node.id} has a tile`);
      assert.equal(tile.refine, 2, 'REPLACE');  // @loaders.gl/tiles TILE_REFINEMENT.REPLACE
      assert.ok(Math.abs(tile.lodMetricValue - node.error * metres) <= 1e-12, `node ${node.id} error`);
      // igea is y-up (PLY): glTF y-up -> 3D Tiles z-up turns (x, y, z) into (x, -z, y).
      const [x, y, z, r] = node.sphere;
      const want = [x, -z, y, r].map((v) => v * metres);
      tile.boundingVolume.sphere.forEach((v, k) => assert.ok(Math.abs(v - want[k]) <= 1e-9, `node ${node.id} sphere`));
      for (const c of tile.children ?? []) assert.ok(c.lodMetricValue <= tile.lodMetricValue, 'errors decrease downwards');
    }
    assert.equal(tileset.asset.version, '1.1');
  } finally {
    server.close();
  }
});


test('CesiumJS in Chromium loads the igea tileset and refines to the finest tiles when zoomed in', async () => {
  const { chromium } = require('playwright-core');
  const server = await serveStatic();
  const browser = await chromium.launch({ executablePath: chromiumPath,
    args: ['--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'] });
  try {
    const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(`http://127.0.0.1:${server.address().port}/`);
    await page.waitForFunction(() => window.ready === true, null, { timeout: 60000 });
    // From afar: the whole head in view.
    await page.evaluate(async () => {
      const s = window.tileset.boundingSphere;
      const done = window.loaded();
      window.widget.camera.viewBoundingSphere(s, new Cesium.HeadingPitchRange(0, -0.3, s.radius * 3));
      await done;
    });
    const far = await page.evaluate(() => window.loads.length);
    assert.ok(far > 0, 'tiles loaded from afar');
    assert.equal(await page.evaluate(() => window.loads.filter((l) => l.leaf).length), 0, 'no finest tile from afar');
    // Close to the surface: the finest tiles there replace their parents.
    await page.evaluate(async () => {
      const done = window.loaded();
      window.approachSurface(0.005);
      await done;
    });
    // The surface is in view, 5 mm away (the head's front, not its inside).
    const distance = await page.evaluate(() => window.surfaceDistance());
    assert.ok(distance !== null && Math.abs(distance - 0.005) < 0.002, `surface at ${distance} m`);
    const loads = await page.evaluate(() => window.loads);
    const failures = await page.evaluate(() => window.failures);
    const leaves = loads.filter((l) => l.leaf && l.error === 0).length;
    assert.deepEqual(failures, []);
    assert.ok(leaves > 0, `finest tiles loaded when zoomed in (${leaves} of ${loads.length} loads)`);
    assert.ok(loads.length > far, 'zooming in loaded more tiles');
    // The site tileset stands where its scene says: the box's horizontal centre at the site's
    // latitude and longitude, model z = 0 at height 0, +y north (northAzimuthDeg 0). Its bounding
    // sphere's centre is the root node's sphere, so it lies that far east, north and up of it.
    const centre = await page.evaluate(() => window.siteCentre());
    const [sx, sy, sz] = site.index.nodes[site.index.roots[0]].sphere;
    const east = sx - (site.index.bounds.min[0] + site.index.bounds.max[0]) / 2;  // both relative to the origin
    const north = sy - (site.index.bounds.min[1] + site.index.bounds.max[1]) / 2;
    const metresPerDegree = 111320;  // of latitude; of longitude times cos(latitude), within 0.5 % here
    const gotNorth = (centre.latitude - site.latitude) * metresPerDegree;
    const gotEast = (centre.longitude - site.longitude) * metresPerDegree * Math.cos(site.latitude * Math.PI / 180);
    assert.ok(Math.abs(gotNorth - north) < 1 && Math.abs(gotEast - east) < 1, `${JSON.stringify(centre)} vs ${east} m east, ${north} m north`);
    assert.ok(Math.abs(centre.height - (sz + site.index.origin[2])) < 1, `height ${centre.height} vs ${sz}`);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
    server.close();
  }
});
