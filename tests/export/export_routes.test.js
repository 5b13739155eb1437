// The export routes end to end (issue 16; protocol/openapi.yaml): a real patina-server with one
// supervised patina-bake worker over a fresh data directory (tests/e2e/PatinaStack.js).
//  - GET /api/models/{id}/export.glb?error=E: 202 with the export job until the worker has written
//    the file, then the GLB (immutable, strong ETag, a download name); a second error that names
//    the same cut gets the same file without a new job; bad errors are 400 naming the parameter;
//  - GET /api/models/{id}/versions/{v}/tiles/tileset.json: 202, then the tileset, whose tiles the
//    same folder serves and loaders.gl's Tiles3DLoader reads from the server;
//  - export jobs leave the model's state alone (they read a published version).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';

import { load } from '@loaders.gl/core';
import { Tiles3DLoader } from '@loaders.gl/3d-tiles';

import { PatinaServer, paths } from '../e2e/PatinaStack.js';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let server;
let model;
let index;
const web = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-export-web-'));

before(async () => {
  fs.writeFileSync(path.join(web, 'index.html'), '<!doctype html><title>export test</title>');
  server = await new PatinaServer({ workers: 1, web }).start();
  const baked = await server.bake('igea', path.join(paths.shared, 'igea.ply'),
    { version: 1, kind: 'object', units: 'm', effects: { ambientOcclusion: { rays: 4 } } }, 240000);
  model = baked.model;
  index = await (await fetch(`${server.url}${model.index}`)).json();
});

after(async () => {
  await server?.stop();
  fs.rmSync(web, { recursive: true, force: true });
});

function cutTriangles(error) {
  const selector = new CutSelector(PatchIndex.parse(index, 'index.json'),
    { targetError: error, triangleBudget: Infinity, gpuBudget: Infinity });
  return selector.select({ intersectsSphere: () => true, projectedError: (e) => e }, () => true).triangles;
}

/** GETs `p` (no token: the model is public) until it stops answering 202; returns the last response and the jobs seen. */
async function untilExported(p, timeoutMs = 180000) {
  const started = Date.now();
  const jobs = new Set();
  for (;;) {
    const r = await fetch(`${server.url}${p}`);
    if (r.status !== 202) return { r, jobs };
    const body = await r.json();
    assert.equal(r.headers.get('retry-after'), '2');
    jobs.add(body.job);
    if (Date.now() - started > timeoutMs) throw new Error(`${p} still 202 after ${timeoutMs} ms: ${JSON.stringify(body)}\n${server.log}`);
    await sleep(300);
  }
}

test('export.glb: 202 with the job, then the GLB of the cut, immutable; the same cut is the same file', async () => {
  const errors = [...new Set(index.nodes.map((n) => n.error))].sort((a, b) => a - b);
  const error = errors[Math.floor(errors.length / 2)];
  const first = await fetch(`${server.url}/api/models/${model.id}/export.glb?error=${error}`);
  assert.equal(first.status, 202);
  const queued = await first.json();
  assert.ok(Number.isInteger(queued.job));
  assert.equal(queued.export, 'glb');
  const { r, jobs } = await untilExported(`/api/models/${model.id}/export.glb?error=${error}`);
  assert.equal(r.status, 200, await r.clone().text());
  assert.deepEqual([...jobs], [queued.job], 'one job for every request of the cut');
  assert.equal(r.headers.get('content-type'), 'model/gltf-binary');
  assert.match(r.headers.get('cache-control'), /immutable/);
  assert.match(r.headers.get('content-disposition'), /attachment; filename="model-\d+-v1-e[0-9.e-]+\.glb"/);
  const etag = r.headers.get('etag');
  const bytes = new Uint8Array(await r.arrayBuffer());
  const report = await validator.validateBytes(bytes);
  assert.equal(report.issues.numErrors, 0);
  assert.equal(report.info.totalTriangleCount, cutTriangles(error));
  const json = JSON.parse(Buffer.from(bytes.subarray(20, 20 + new DataView(bytes.buffer).getUint32(12, true))).toString());
  assert.equal(json.asset.extras.patina.model, model.id);
  assert.equal(json.asset.extras.patina.version, 1);
  assert.equal(json.asset.extras.patina.units, 'm');

  // An error between this one and the next names the same cut: served at once, same bytes.
  const next = errors[errors.indexOf(error) + 1];
  const same = await fetch(`${server.url}/api/models/${model.id}/export.glb?error=${(error + next) / 2}`);
  assert.equal(same.status, 200);
  assert.equal(same.headers.get('etag'), etag);
  const again = await fetch(`${server.url}/api/models/${model.id}/export.glb?error=${error}`, { headers: { 'If-None-Match': etag } });
  assert.equal(again.status, 304);

  // The export job is not a bake: the model stays ready.
  assert.equal((await server.api('GET', `/api/models/${model.id}`)).state, 'ready');
  const job = await server.api('GET', `/api/jobs/${queued.job}`);
  assert.equal(job.state, 'done');
  assert.equal(job.stages[0].name, 'export');
  assert.equal(job.stages[0].metrics.triangles, cutTriangles(error));
});

test('export.glb refuses a bad error and a version the model lacks', async () => {
  for (const [query, status, message] of [
    ['error=abc', 400, "error: must be a number >= 0 (model units), got 'abc'"],
    ['error=-1', 400, "error: must be a number >= 0 (model units), got '-1'"],
    ['error=nan', 400, "error: must be a number >= 0 (model units), got 'nan'"],
    ['version=7', 404, `model ${model.id} has no version 7`],
  ]) {
    const r = await fetch(`${server.url}/api/models/${model.id}/export.glb?${query}`);
    assert.equal(r.status, status, query);
    assert.equal((await r.json()).error.message, message);
  }
  assert.equal((await fetch(`${server.url}/api/models/999/export.glb`)).status, 404);
});

test('tiles: 202, then tileset.json and its tiles under the version, read by loaders.gl from the server', async () => {
  const base = `/api/models/${model.id}/versions/1/tiles/`;
  const early = await fetch(`${server.url}${base}n0.glb`);
  assert.equal(early.status, 404);
  assert.match((await early.json()).error.message, /has no tileset yet/);
  const { r, jobs } = await untilExported(`${base}tileset.json`);
  assert.equal(r.status, 200, await r.clone().text());
  assert.equal(jobs.size, 1);
  assert.equal(r.headers.get('content-type'), 'application/json');
  const tileset = await load(`${server.url}${base}tileset.json`, Tiles3DLoader);
  const tiles = [];
  const walk = (t) => { tiles.push(t); (t.children ?? []).forEach(walk); };
  walk(tileset.root);
  assert.equal(tiles.filter((t) => t.contentUrl).length, index.nodes.length);
  for (const t of tiles.filter((x) => x.contentUrl)) {
    const tile = await fetch(t.contentUrl);
    assert.equal(tile.status, 200, t.contentUrl);
    assert.equal(tile.headers.get('content-type'), 'model/gltf-binary');
    const report = await validator.validateBytes(new Uint8Array(await tile.arrayBuffer()));
    assert.equal(report.issues.numErrors, 0, t.contentUrl);
  }
  for (const name of ['n99999.glb', 'index.json', 'n1.json']) {
    assert.equal((await fetch(`${server.url}${base}${name}`)).status, 404, name);
  }
  // An encoded '/' never reaches the route (the router refuses it).
  assert.equal((await fetch(`${server.url}${base}..%2Ftileset.json`)).status, 400);
});
