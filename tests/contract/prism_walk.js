// The contract walk (issue 12 item 3): every route of protocol/openapi.yaml, with its error
// statuses, sent through Stoplight Prism's validating proxy to a real patina-server (one
// patina-bake worker, a fresh data directory) on 127.0.0.1. Fails on any Prism violation (the
// sl-violations header, or Prism's own 422/500 answers) and on any 5xx.
//
// Two Prism proxies validate the same document against the same server:
// - "strict": the prism-cli `proxy --errors` command, for every request that conforms to the
//   document. Prism checks the request too, so a non-conforming one never reaches the server.
// - "lenient": the same Prism packages (prism-http-server) with request and security checks
//   off (`--errors` for responses only), for the deliberately malformed requests (no token,
//   wrong Content-Type, bad JSON, no Tus-Resumable): their answers are what the document must
//   describe, and the strict proxy would answer them itself (401/422) without asking the server.
// WebSocket upgrades are not walked: Prism proxies HTTP request/response pairs only (GET
// /api/ws without an upgrade, 426, is walked).
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { PassThrough } from 'node:stream';
import { createRequire } from 'node:module';
import { PatinaServer, paths } from '../e2e/PatinaStack.js';
import { ContractWalk } from './ContractWalk.js';

const here = path.dirname(new URL(import.meta.url).pathname);
const document = path.join(paths.root, 'protocol/openapi.yaml');
const require = createRequire(path.join(here, 'package.json'));
const { getHttpOperationsFromSpec } = require('@stoplight/prism-http');
const { createServer } = require('@stoplight/prism-http-server');
const { createLogger } = require('@stoplight/prism-core');

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const kUploadLimit = 256 * 1024;
const kJsonLimit = 1024 * 1024; // the server's limit on JSON bodies

// Prism parses the body of every non-204 answer with a JSON Content-Type as JSON, so it cannot
// proxy a HEAD (which has the headers of the GET, Content-Type and Content-Length included, and
// no body: RFC 9110 section 9.3.2); it answers 500 "invalid json response body". The in-process
// proxy reads an empty body as no body; HEAD requests go through it.
function headAware() {
  const parsing = require('@stoplight/prism-http/dist/utils/parseResponse');
  const isJson = (type) => /^application\/([a-z.+-]+\+)?json\b/i.test(type ?? '');
  parsing.parseResponseBody = (response) => async () => {
    try {
      const text = await response.text();
      if (response.status === 204 || !isJson(response.headers.get('content-type')) || text === '') return { _tag: 'Right', right: text };
      return { _tag: 'Right', right: JSON.parse(text) };
    } catch (e) {
      return { _tag: 'Left', left: e instanceof Error ? e : new Error(String(e)) };
    }
  };
}

/** A UV sphere as ASCII PLY (ASCII: Prism forwards bodies as text). */
function spherePly(rings = 16, segments = 32) {
  const vertices = [];
  const faces = [];
  for (let i = 0; i <= rings; ++i) {
    const theta = (Math.PI * i) / rings;
    for (let j = 0; j < segments; ++j) {
      const phi = (2 * Math.PI * j) / segments;
      vertices.push([Math.sin(theta) * Math.cos(phi), Math.sin(theta) * Math.sin(phi), Math.cos(theta)].map((v) => (v * 10).toFixed(5)).join(' '));
    }
  }
  for (let i = 0; i < rings; ++i) {
    for (let j = 0; j < segments; ++j) {
      const a = i * segments + j;
      const b = i * segments + ((j + 1) % segments);
      const c = a + segments;
      const d = b + segments;
      if (i > 0) faces.push(`3 ${a} ${c} ${b}`);
      if (i < rings - 1) faces.push(`3 ${b} ${c} ${d}`);
    }
  }
  return ['ply', 'format ascii 1.0', `element vertex ${vertices.length}`, 'property float x', 'property float y', 'property float z',
    `element face ${faces.length}`, 'property list uchar int vertex_indices', 'end_header', ...vertices, ...faces, ''].join('\n');
}

/**
 * The schemas of the document (as Prism reads them) that Prism's validator cannot compile, with
 * why: Prism treats such a schema as "valid" for anything (validateAgainstSchema's tryCatch), so
 * one of them would silently switch a check off. Compiled with the ajv and options Prism uses.
 */
function uncompilableSchemas(operations) {
  const prismRequire = createRequire(require.resolve('@stoplight/prism-http'));
  const Ajv = prismRequire('ajv').default;
  const addFormats = prismRequire('ajv-formats').default;
  const ajv = new Ajv({ allErrors: true, allowUnionTypes: true, allowMatchingProperties: true, strict: false, logger: false });
  addFormats(ajv);
  const problems = [];
  const check = (where, schema) => {
    if (!schema) return;
    try {
      ajv.compile(schema);
    } catch (e) {
      problems.push(`${where}: ${e.message}`);
    }
  };
  for (const o of operations) {
    const op = `${o.method.toUpperCase()} ${o.path}`;
    for (const c of o.request?.body?.contents ?? []) check(`${op} request body ${c.mediaType}`, c.schema);
    for (const kind of ['headers', 'query', 'path']) for (const p of o.request?.[kind] ?? []) check(`${op} ${kind} ${p.name}`, p.schema);
    for (const r of o.responses) {
      for (const c of r.contents ?? []) check(`${op} ${r.code} ${c.mediaType}`, c.schema);
      for (const h of r.headers ?? []) check(`${op} ${r.code} header ${h.name}`, h.schema);
    }
  }
  return problems;
}

/** A port nothing listens on now (the kernel's pick; it may be taken again before it is used). */
function freePort() {
  return new Promise((resolve, reject) => {
    const probe = net.createServer();
    probe.once('error', reject);
    probe.listen(0, '127.0.0.1', () => {
      const { port } = probe.address();
      probe.close(() => resolve(port));
    });
  });
}

/**
 * Starts `prism proxy --errors` (the CLI) in front of the server and waits for it to say it
 * listens (never probing a port another process may hold); tries another port if it cannot bind.
 */
async function startPrismCli(upstream) {
  for (let attempt = 0; attempt < 5; ++attempt) {
    const port = await freePort();
    const child = spawn(process.execPath, [path.join(here, 'node_modules/@stoplight/prism-cli/dist/index.js'), 'proxy', document, upstream,
      '--errors', '--cors=false', '--host', '127.0.0.1', '--port', String(port)], { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, FORCE_COLOR: '0' } });
    const prism = { child, url: `http://127.0.0.1:${port}`, log: '' };
    child.stdout.on('data', (d) => (prism.log += d));
    child.stderr.on('data', (d) => (prism.log += d));
    const deadline = Date.now() + 60000;
    while (child.exitCode === null && Date.now() < deadline && !prism.log.includes(`Prism is listening on ${prism.url}`)) await sleep(100);
    if (prism.log.includes(`Prism is listening on ${prism.url}`)) return prism;
    if (child.exitCode === null) {
      child.kill('SIGKILL');
      throw new Error(`prism proxy did not listen within 60 s:\n${prism.log}`);
    }
    if (!/EADDRINUSE|address already in use/i.test(prism.log)) throw new Error(`prism proxy exited with ${child.exitCode}:\n${prism.log}`);
  }
  throw new Error('prism proxy could not bind a port in 5 tries');
}

async function walkEverything(w, photos) {
  const mesh = spherePly();
  const m = 999999; // no such model / job / hot spot
  const empty = { version: 1, kind: 'object', effects: {} }; // nothing to bake but the geometry

  // --- service ---
  await w.call('GET /api/health', '/api/health', 200, { token: null });
  await w.call('GET /api/health', '/api/health', 401, { token: 'bad' });
  const page = await w.call('GET /', '/', 200, { token: null });
  await w.call('GET /', '/', 304, { token: null, headers: { 'If-None-Match': page.headers.get('etag') } });
  await w.call('GET /', '/', 401, { token: 'bad' });
  await w.call('GET /view/{id}', '/view/1', 200, { token: null });
  await w.call('GET /view/{id}', '/view/1', 304, { token: null, headers: { 'If-None-Match': page.headers.get('etag') } });
  const uploadPage = await w.call('GET /upload', '/upload', 200, { token: null });
  await w.call('GET /upload', '/upload', 304, { token: null, headers: { 'If-None-Match': uploadPage.headers.get('etag') } });
  const comparePage = await w.call('GET /compare', '/compare?left=1@1&right=1@2', 200, { token: null });
  await w.call('GET /compare', '/compare?left=1', 304, { token: null, headers: { 'If-None-Match': comparePage.headers.get('etag') } });
  await w.call('GET /api/ws', '/api/ws', 426, { token: null });
  await w.call('GET /api/ws', '/api/ws', 401, { token: 'bad' });

  // --- sign-in (the web pages' session cookie) ---
  const session = { token: w.tokens.staff };
  await w.call('POST /api/session', '/api/session', 204, { token: null, body: session });
  await w.call('POST /api/session', '/api/session', 401, { token: null, body: { token: 'pt_not_a_token_at_all_000000' } });
  await w.call('POST /api/session', '/api/session', 400, { via: 'lenient', token: null, body: { token: '' } });
  await w.call('POST /api/session', '/api/session', 403, { token: null, body: session, headers: { Origin: 'https://evil.example' } });
  await w.call('POST /api/session', '/api/session', 415, { via: 'lenient', token: null, body: '{}', type: 'text/plain' });
  // The cookies, from the server itself (what a proxy does with Set-Cookie is not under test).
  const signedIn = await fetch(`${w.server.url}/api/session`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(session) });
  const cookies = Object.fromEntries(signedIn.headers.getSetCookie().map((c) => c.split(';')[0].split('=')));
  const cookie = `patina_session=${cookies.patina_session}; patina_csrf=${cookies.patina_csrf}`;
  await w.call('GET /api/session', '/api/session', 200, { token: null, headers: { Cookie: cookie } });
  await w.call('GET /api/session', '/api/session', 200);
  await w.call('GET /api/session', '/api/session', 401, { via: 'lenient', token: null });
  await w.call('GET /api/session', '/api/session', 403, { token: null, headers: { Cookie: cookie, Origin: 'https://evil.example' } });
  await w.call('DELETE /api/session', '/api/session', 403, { token: null, headers: { Cookie: cookie } });
  await w.call('DELETE /api/session', '/api/session', 204, { token: null, headers: { Cookie: cookie, 'X-CSRF-Token': cookies.patina_csrf } });

  // --- models ---
  const model = (await w.call('POST /api/models', '/api/models', 201, { body: { name: 'sphere', scene: empty } })).json;
  await w.call('POST /api/models', '/api/models', 400, { body: { name: 'moon', scene: { version: 1, kind: 'object', effects: { ambientOcclusion: { rays: -1 } } } } });
  await w.call('POST /api/models', '/api/models', 400, { via: 'lenient', body: { name: 'moon', scene: { version: 1, kind: 'moon' } } });
  await w.call('POST /api/models', '/api/models', 415, { body: { name: 'future', scene: { version: 2 } } });
  await w.call('POST /api/models', '/api/models', 403, { token: 'viewer', body: { name: 'x' } });
  await w.call('POST /api/models', '/api/models', 401, { token: 'bad', body: { name: 'x' } });
  await w.call('POST /api/models', '/api/models', 401, { via: 'lenient', token: null, body: { name: 'x' } });
  await w.call('POST /api/models', '/api/models', 415, { via: 'lenient', body: 'name=x', type: 'text/plain' });
  await w.call('POST /api/models', '/api/models', 400, { via: 'lenient', body: '{"name": ', type: 'application/json' });
  const tooBig = { name: 'x'.repeat(kJsonLimit + 1) };
  await w.call('POST /api/models', '/api/models', 413, { via: 'lenient', body: tooBig });
  const hidden = (await w.call('POST /api/models', '/api/models', 201, { body: { name: 'private', public: false, scene: empty } })).json;
  const inputs = (await w.call('POST /api/models', '/api/models', 201, { body: { name: 'inputs', scene: empty } })).json;
  await w.call('GET /api/models', '/api/models', 200, { token: null });
  await w.call('GET /api/models', '/api/models', 200);
  await w.call('GET /api/models/{id}', `/api/models/${model.id}`, 200, { token: null });
  await w.call('GET /api/models/{id}', `/api/models/${m}`, 404);
  await w.call('GET /api/models/{id}', `/api/models/${hidden.id}`, 401, { token: null });
  await w.call('GET /api/models/{id}', `/api/models/${hidden.id}`, 200, { token: 'viewer' });
  // --- model management (issue 19): rename, visibility, delete, thumbnails ---
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 200, { body: { name: 'private (renamed)' } });
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 400, { via: 'lenient', body: { visibility: 'secret' } });
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 400, { via: 'lenient', body: {} });
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 403, { token: 'viewer', body: { name: 'x' } });
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 401, { token: null, body: { name: 'x' } });
  await w.call('PATCH /api/models/{id}', `/api/models/${m}`, 404, { body: { name: 'x' } });
  await w.call('PATCH /api/models/{id}', `/api/models/${hidden.id}`, 415, { via: 'lenient', body: 'name=x', type: 'text/plain' });
  await w.call('GET /api/models/{id}/thumbnail.png', `/api/models/${hidden.id}/thumbnail.png`, 404, { token: null });
  await w.call('GET /api/models/{id}/thumbnail.png', `/api/models/${hidden.id}/thumbnail.png`, 404, { token: 'viewer' });
  await w.call('GET /api/models/{id}/versions/{version}/thumbnail.png', `/api/models/${hidden.id}/versions/1/thumbnail.png`, 404, { token: 'viewer' });
  const doomedModel = (await w.call('POST /api/models', '/api/models', 201, { body: { name: 'doomed', scene: empty } })).json;
  await w.call('DELETE /api/models/{id}', `/api/models/${doomedModel.id}`, 403, { token: 'viewer' });
  await w.call('DELETE /api/models/{id}', `/api/models/${doomedModel.id}`, 401, { token: null });
  await w.call('DELETE /api/models/{id}', `/api/models/${doomedModel.id}`, 204);
  await w.call('DELETE /api/models/{id}', `/api/models/${doomedModel.id}`, 404);

  // bake before any mesh: 409
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 409);
  await w.call('POST /api/models/{id}/bake', `/api/models/${m}/bake`, 404);
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 403, { token: 'viewer' });

  // --- tus uploads: the mesh of `model`, attached, and the bake it queues ---
  const opts = await w.call('OPTIONS /api/uploads', '/api/uploads', 204, { token: null });
  const maxSize = Number(opts.headers.get('tus-max-size'));
  const tus = { 'Tus-Resumable': '1.0.0' };
  const filename = `filename ${Buffer.from('sphere.ply').toString('base64')}`;
  const created = await w.call('POST /api/uploads', '/api/uploads', 201, { headers: { ...tus, 'Upload-Length': String(mesh.length), 'Upload-Metadata': filename } });
  const uploadUrl = new URL(created.headers.get('location'), 'http://x').pathname;
  const uploadId = created.json.id;
  await w.call('POST /api/uploads', '/api/uploads', 413, { headers: { ...tus, 'Upload-Length': String(maxSize + 1) } });
  await w.call('POST /api/uploads', '/api/uploads', 400, { headers: { ...tus, 'Upload-Length': '1', 'Upload-Metadata': 'filename /w==' } });
  await w.call('POST /api/uploads', '/api/uploads', 403, { token: 'viewer', headers: { ...tus, 'Upload-Length': '1' } });
  await w.call('POST /api/uploads', '/api/uploads', 412, { via: 'lenient', headers: { 'Upload-Length': '1' } });
  // HEAD answers go through the in-process proxy: see headAware() below
  await w.call('HEAD /api/uploads/{upload}', uploadUrl, 200, { via: 'lenient' });
  await w.call('HEAD /api/uploads/{upload}', '/api/uploads/0123456789abcdef0123456789abcdef', 404, { via: 'lenient' });
  await w.call('HEAD /api/uploads/{upload}', uploadUrl, 403, { via: 'lenient', token: 'viewer' });
  await w.call('HEAD /api/uploads/{upload}', uploadUrl, 401, { via: 'lenient', token: null });
  const half = Math.floor(mesh.length / 2);
  const patch = (offset, bytes, expect, extra = {}) =>
    w.call('PATCH /api/uploads/{upload}', extra.url ?? uploadUrl, expect, {
      body: bytes, type: 'application/offset+octet-stream', ...extra, headers: { ...tus, 'Upload-Offset': String(offset), ...(extra.headers ?? {}) },
    });
  await patch(0, mesh.slice(0, half), 204);
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 409, { body: { upload: uploadId } });
  await patch(0, mesh.slice(half), 409);
  await patch(half, mesh.slice(half), 415, { via: 'lenient', type: 'application/octet-stream' });
  await patch(half, mesh.slice(half), 412, { via: 'lenient', headers: { 'Tus-Resumable': '0.2.2' } });
  await patch(half, mesh.slice(half), 404, { url: '/api/uploads/0123456789abcdef0123456789abcdef' });
  await patch(half, mesh.slice(half), 403, { token: 'viewer' });
  await patch(half, mesh.slice(half), 204);
  await patch(mesh.length, 'x', 409);
  await patch('one', 'x', 400, { via: 'lenient' });
  await w.call('DELETE /api/uploads/{upload}', uploadUrl, 409, { headers: tus });
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 404, { body: { upload: '0123456789abcdef0123456789abcdef' } });
  await w.call('POST /api/models/{id}/attach', `/api/models/${m}/attach`, 404, { body: { upload: uploadId } });
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 400, { body: { upload: uploadId, as: 'photo', name: '.hidden' } });
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 403, { token: 'viewer', body: { upload: uploadId } });
  // a mesh is no camera registration: refused when attached, like a PUT of it
  await w.call('POST /api/models/{id}/attach', `/api/models/${inputs.id}/attach`, 400, { body: { upload: uploadId, as: 'cameras' } });
  // a COLMAP registration as a tus upload: parsed when attached
  // (one camera, the photo p1.png put below)
  const colmap = { colmap: { 'cameras.txt': '1 PINHOLE 100 80 90 90 50 40\n', 'images.txt': '1 1 0 0 0 0 0 5 1 p1.png\n\n' } };
  const registration = JSON.stringify(colmap);
  const tusCameras = await w.call('POST /api/uploads', '/api/uploads', 201, { headers: { ...tus, 'Upload-Length': String(registration.length) } });
  await w.call('PATCH /api/uploads/{upload}', new URL(tusCameras.headers.get('location'), 'http://x').pathname, 204, {
    body: registration, type: 'application/offset+octet-stream', headers: { ...tus, 'Upload-Offset': '0' },
  });
  await w.call('POST /api/models/{id}/attach', `/api/models/${inputs.id}/attach`, 200, { body: { upload: tusCameras.json.id, as: 'cameras' } });
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 415, { via: 'lenient', body: 'upload', type: 'text/plain' });
  await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 413, { via: 'lenient', body: tooBig });
  const attached = (await w.call('POST /api/models/{id}/attach', `/api/models/${model.id}/attach`, 202, { body: { upload: uploadId, as: 'mesh', filename: 'sphere.ply' } })).json;
  // an upload that is terminated
  const doomed = await w.call('POST /api/uploads', '/api/uploads', 201, { headers: { ...tus, 'Upload-Length': '10' } });
  const doomedUrl = new URL(doomed.headers.get('location'), 'http://x').pathname;
  await patch(0, 'x'.repeat(11), 400, { url: doomedUrl }); // past its Upload-Length
  await w.call('DELETE /api/uploads/{upload}', doomedUrl, 403, { token: 'viewer', headers: tus });
  await w.call('DELETE /api/uploads/{upload}', doomedUrl, 412, { via: 'lenient' });
  await w.call('DELETE /api/uploads/{upload}', doomedUrl, 204, { headers: tus });
  await w.call('DELETE /api/uploads/{upload}', doomedUrl, 404, { headers: tus });

  await w.call('GET /api/jobs/{job}', `/api/jobs/${m}`, 404);
  await w.call('GET /api/jobs/{job}', `/api/jobs/${attached.job}`, 403, { token: 'viewer' });
  await w.call('GET /api/jobs/{job}', `/api/jobs/${attached.job}`, 401, { via: 'lenient', token: null });
  await w.waitJob(attached.job);
  await w.call('DELETE /api/jobs/{job}', `/api/jobs/${attached.job}`, 409);
  await w.call('DELETE /api/jobs/{job}', `/api/jobs/${m}`, 404);
  await w.call('DELETE /api/jobs/{job}', `/api/jobs/${attached.job}`, 403, { token: 'viewer' });
  const baked = (await w.call('GET /api/models/{id}', `/api/models/${model.id}`, 200)).json;

  // --- the published version: index and chunks ---
  const indexUrl = baked.index;
  const index = await w.call('GET /api/models/{id}/versions/{version}/index.json', indexUrl, 200, { token: null });
  await w.call('GET /api/models/{id}/versions/{version}/index.json', indexUrl, 304, { token: null, headers: { 'If-None-Match': index.headers.get('etag') } });
  await w.call('GET /api/models/{id}/versions/{version}/index.json', `/api/models/${model.id}/versions/99/index.json`, 404, { token: null });
  await w.call('GET /api/models/{id}/versions/{version}/index.json', indexUrl, 401, { token: 'bad' });
  const node = index.json.nodes[0];
  const chunkUrl = indexUrl.replace(/index\.json$/, node.url);
  const chunk = await w.call('GET /api/models/{id}/versions/{version}/nodes/{node}', chunkUrl, 200, { token: null });
  await w.call('GET /api/models/{id}/versions/{version}/nodes/{node}', chunkUrl, 304, { token: null, headers: { 'If-None-Match': chunk.headers.get('etag') } });
  await w.call('GET /api/models/{id}/versions/{version}/nodes/{node}', chunkUrl, 206, { token: null, headers: { Range: 'bytes=0-9' } });
  await w.call('GET /api/models/{id}/versions/{version}/nodes/{node}', chunkUrl, 416, { token: null, headers: { Range: `bytes=${node.bytes + 100}-` } });
  await w.call('GET /api/models/{id}/versions/{version}/nodes/{node}', chunkUrl.replace(/nodes\/\d+$/, 'nodes/99999'), 404, { token: null });

  // --- version history: the list, make one current (roll back/forward), and the refusals ---
  const vu = `/api/models/${model.id}/versions`;
  const versions = await w.call('GET /api/models/{id}/versions', vu, 200);
  if (versions.json?.[0]?.current !== true) w.failures.push(`the only version is not current: ${versions.text.slice(0, 200)}`);
  await w.call('GET /api/models/{id}/versions', `/api/models/${m}/versions`, 404);
  await w.call('GET /api/models/{id}/versions', vu, 403, { token: 'viewer' });
  await w.call('GET /api/models/{id}/versions', vu, 401, { via: 'lenient', token: null });
  await w.call('POST /api/models/{id}/versions/{version}/current', `${vu}/${baked.version}/current`, 200);
  await w.call('POST /api/models/{id}/versions/{version}/current', `${vu}/99/current`, 404);
  await w.call('POST /api/models/{id}/versions/{version}/current', `/api/models/${m}/versions/1/current`, 404);
  await w.call('POST /api/models/{id}/versions/{version}/current', `${vu}/${baked.version}/current`, 403, { token: 'viewer' });
  await w.call('POST /api/models/{id}/versions/{version}/current', `${vu}/${baked.version}/current`, 401, { via: 'lenient', token: null });

  // --- a mesh PUT (streamed) on the private model, and a re-bake queued behind its bake,
  // cancelled while it waits (one worker: it cannot start before the first is done) ---
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh?filename=sphere.ply`, 415, { via: 'lenient', body: mesh, type: 'image/png' });
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh?filename=..sphere`, 400, { body: mesh, type: 'model/ply' });
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh`, 400, { via: 'lenient' });
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${m}/mesh?filename=sphere.ply`, 404, { body: mesh, type: 'model/ply' });
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh?filename=sphere.ply`, 403, { token: 'viewer', body: mesh, type: 'model/ply' });
  const put = (await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh?filename=sphere.ply`, 202, { body: mesh, type: 'model/ply' })).json;
  const rebake = (await w.call('POST /api/models/{id}/bake', `/api/models/${hidden.id}/bake`, 202, { body: { scene: empty } })).json;
  await w.call('DELETE /api/jobs/{job}', `/api/jobs/${rebake.job}`, 200);
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 400, { body: { scene: { version: 1, units: 'mm', effects: { sun: { latitude: 91 } } } } });
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 415, { body: { scene: { version: 7 } } });
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 415, { via: 'lenient', body: 'scene', type: 'text/plain' });
  await w.call('POST /api/models/{id}/bake', `/api/models/${model.id}/bake`, 413, { via: 'lenient', body: tooBig });
  const huge = 'x'.repeat(kUploadLimit + 1);
  await w.call('PUT /api/models/{id}/mesh', `/api/models/${hidden.id}/mesh?filename=sphere.ply`, 413, { body: huge, type: 'model/ply' });
  await w.waitJob(put.job);

  // --- photos, cameras and the colour report (on a model that is never baked) ---
  const pu = `/api/models/${inputs.id}/photos`;
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/p1.png`, 201, { body: 'not really a PNG', type: 'image/png' });
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/.p1`, 400, { body: 'x', type: 'image/png' });
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/p1.png`, 415, { via: 'lenient', body: 'x', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/photos/{name}', `/api/models/${m}/photos/p1.png`, 404, { body: 'x', type: 'image/png' });
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/p1.png`, 403, { token: 'viewer', body: 'x', type: 'image/png' });
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/p1.png`, 400, { via: 'lenient' });
  await w.call('PUT /api/models/{id}/photos/{name}', `${pu}/p1.png`, 413, { body: huge, type: 'image/png' });
  const cu = `/api/models/${inputs.id}/cameras`;
  // A COLMAP text model in the envelope, parsed at upload: its one image is the photo put above.
  const registered = (await w.call('PUT /api/models/{id}/cameras', cu, 201, { body: colmap })).json;
  if (JSON.stringify(registered?.registration) !== JSON.stringify({ cameras: 1, format: 'colmap', photos: { extra: [], missing: [], present: ['p1.png'] } })) {
    w.failures.push(`PUT cameras (COLMAP): registration ${JSON.stringify(registered?.registration)}`);
  }
  // The same COLMAP model as multipart/form-data, one part per file as curl -F sends them:
  // parsed the same way (points3D.txt skipped); a registration missing a file is 400.
  const boundary = 'walk-7f3c9a';
  const part = (name, text) => `--${boundary}\r\nContent-Disposition: form-data; name="f"; filename="sparse/0/${name}"\r\nContent-Type: text/plain\r\n\r\n${text}\r\n`;
  const parts = part('cameras.txt', colmap.colmap['cameras.txt']) + part('images.txt', colmap.colmap['images.txt']) + part('points3D.txt', '1 0 0 0 255 0 0 0.5\n');
  const multipartType = `multipart/form-data; boundary=${boundary}`;
  const byParts = (await w.call('PUT /api/models/{id}/cameras', cu, 201, { body: `${parts}--${boundary}--\r\n`, type: multipartType })).json;
  if (JSON.stringify(byParts?.registration) !== JSON.stringify(registered?.registration)) {
    w.failures.push(`PUT cameras (COLMAP, multipart): registration ${JSON.stringify(byParts?.registration)}`);
  }
  await w.call('PUT /api/models/{id}/cameras', cu, 400, { body: `${part('cameras.txt', colmap.colmap['cameras.txt'])}--${boundary}--\r\n`, type: multipartType });
  await w.call('PUT /api/models/{id}/cameras', cu, 400, { via: 'lenient', body: parts, type: multipartType });
  await w.call('PUT /api/models/{id}/cameras', cu, 400, { body: { bundler: { 'bundle.out': '# Bundle file v0.3\n1 0\n', 'list.txt': 'p1.png\n' } } });
  await w.call('PUT /api/models/{id}/cameras', cu, 400, { body: 'x', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/cameras', cu, 415, { via: 'lenient', body: 'x', type: 'image/png' });
  await w.call('PUT /api/models/{id}/cameras', `/api/models/${m}/cameras`, 404, { body: 'x', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/cameras', cu, 403, { token: 'viewer', body: 'x', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/cameras', cu, 413, { body: huge, type: 'text/plain' });
  await w.call('GET /api/models/{id}/color', `/api/models/${model.id}/color`, 200, { token: null });
  await w.call('GET /api/models/{id}/color', `/api/models/${inputs.id}/color`, 200, { token: null });
  await w.call('GET /api/models/{id}/color', `/api/models/${m}/color`, 404, { token: null });
  await w.call('GET /api/models/{id}/color', `/api/models/${hidden.id}/color`, 404, { token: null });
  const colorImage = `/api/models/${inputs.id}/color/images/p1.png`;
  await w.call('PUT /api/models/{id}/color/images/{name}', colorImage, 409, { body: { weight: 0.5 } });
  await w.call('PUT /api/models/{id}/color/images/{name}', `/api/models/${inputs.id}/color/images/nope.png`, 404, { body: { weight: 0.5 } });
  await w.call('PUT /api/models/{id}/color/images/{name}', colorImage, 400, { via: 'lenient', body: { tint: 1 } });
  await w.call('PUT /api/models/{id}/color/images/{name}', colorImage, 403, { token: 'viewer', body: { weight: 0.5 } });
  await w.call('PUT /api/models/{id}/color/images/{name}', colorImage, 415, { via: 'lenient', body: 'weight=1', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/color/images/{name}', colorImage, 413, { via: 'lenient', body: tooBig });

  // --- a colour bake from photos and cameras, its report, and a staff adjustment (202) ---
  // The photos and the mesh are binary, which Prism would forward as text: they go to the server
  // directly (their PUTs are walked above); the cameras (JSON) go through the strict proxy.
  const colored = (await w.call('POST /api/models', '/api/models', 201, { body: { name: 'relief', scene: { version: 1, kind: 'object', effects: { color: {} } } } })).json;
  for (const photo of photos.names) {
    await w.server.api('PUT', `/api/models/${colored.id}/photos/${photo}`, new Uint8Array(fs.readFileSync(path.join(photos.dir, photo))), { 'Content-Type': 'image/png' });
  }
  await w.call('PUT /api/models/{id}/cameras', `/api/models/${colored.id}/cameras`, 201, { body: fs.readFileSync(path.join(photos.dir, 'cameras.json'), 'utf8') });
  const relief = await w.server.api('PUT', `/api/models/${colored.id}/mesh?filename=relief.ply`, new Uint8Array(fs.readFileSync(path.join(photos.dir, 'relief.ply'))), { 'Content-Type': 'application/octet-stream' });
  await w.waitJob(relief.job);
  const report = (await w.call('GET /api/models/{id}/color', `/api/models/${colored.id}/color`, 200, { token: null })).json;
  if (report?.images?.length !== photos.names.length) w.failures.push(`the colour report has ${report?.images?.length} images, not ${photos.names.length}`);
  await w.call('PUT /api/models/{id}/color/images/{name}', `/api/models/${colored.id}/color/images/${photos.names[0]}`, 202, { body: { weight: 0.5 } });
  const notAffine = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 1, 1, 1]; // the last row must be 0 0 0 1
  await w.call('PUT /api/models/{id}/color/images/{name}', `/api/models/${colored.id}/color/images/${photos.names[1]}`, 400, { body: { correction: notAffine } });
  await w.call('PUT /api/models/{id}/color/images/{name}', `/api/models/${colored.id}/color/images/${photos.names[1]}`, 400, { via: 'lenient', body: { correction: [1, 0, 0] } });

  // --- hot spots: 201/200/304/404, and the ETag guards 428/412 ---
  const hs = `/api/models/${model.id}/hotspots`;
  const spot = await w.call('POST /api/models/{id}/hotspots', hs, 201, { body: { position: [0, 0, 10], title: 'pole', kind: 'text' } });
  const spotUrl = `${hs}/${spot.json.id}`;
  await w.call('POST /api/models/{id}/hotspots', hs, 400, { body: { position: [0, 0, 10], title: 'x', kind: 'link', target: 'ftp://example.org/' } });
  await w.call('POST /api/models/{id}/hotspots', hs, 400, { via: 'lenient', body: { position: [0, 0, 10], title: 'x', kind: 'planet' } });
  await w.call('POST /api/models/{id}/hotspots', `/api/models/${m}/hotspots`, 404, { body: { position: [0, 0, 10], title: 'x' } });
  await w.call('POST /api/models/{id}/hotspots', hs, 403, { token: 'viewer', body: { position: [0, 0, 10], title: 'x' } });
  await w.call('POST /api/models/{id}/hotspots', hs, 415, { via: 'lenient', body: 'x', type: 'text/plain' });
  await w.call('POST /api/models/{id}/hotspots', hs, 413, { via: 'lenient', body: tooBig });
  const list = await w.call('GET /api/models/{id}/hotspots', hs, 200, { token: null });
  await w.call('GET /api/models/{id}/hotspots', hs, 304, { token: null, headers: { 'If-None-Match': list.headers.get('etag') } });
  await w.call('GET /api/models/{id}/hotspots', `/api/models/${m}/hotspots`, 404, { token: null });
  await w.call('GET /api/models/{id}/hotspots/{hid}', spotUrl, 200, { token: null });
  await w.call('GET /api/models/{id}/hotspots/{hid}', spotUrl, 304, { token: null, headers: { 'If-None-Match': spot.headers.get('etag') } });
  await w.call('GET /api/models/{id}/hotspots/{hid}', `${hs}/${m}`, 404, { token: null });
  const edit = { position: [0, 0, 10], title: 'north pole', kind: 'text' };
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 428, { body: edit });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 412, { body: edit, headers: { 'If-Match': `"h${spot.json.id}-r99"` } });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 400, { body: { ...edit, kind: 'model', target: 'nope' }, headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 403, { token: 'viewer', body: edit, headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', `${hs}/${m}`, 404, { body: edit, headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 415, { via: 'lenient', body: 'x', type: 'text/plain', headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 413, { via: 'lenient', body: tooBig, headers: { 'If-Match': spot.headers.get('etag') } });
  const edited = await w.call('PUT /api/models/{id}/hotspots/{hid}', spotUrl, 200, { body: edit, headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('DELETE /api/models/{id}/hotspots/{hid}', spotUrl, 428);
  await w.call('DELETE /api/models/{id}/hotspots/{hid}', spotUrl, 412, { headers: { 'If-Match': spot.headers.get('etag') } });
  await w.call('DELETE /api/models/{id}/hotspots/{hid}', spotUrl, 403, { token: 'viewer', headers: { 'If-Match': edited.headers.get('etag') } });
  await w.call('DELETE /api/models/{id}/hotspots/{hid}', spotUrl, 204, { headers: { 'If-Match': edited.headers.get('etag') } });
  await w.call('DELETE /api/models/{id}/hotspots/{hid}', spotUrl, 404, { headers: { 'If-Match': edited.headers.get('etag') } });

  // --- hot-spot images: type by content (an ASCII WebP header: Prism forwards bodies as text),
  // 8 MiB limit, served immutable ---
  const iu = `/api/models/${model.id}/images`;
  const webp = 'RIFF\x10\x00\x00\x00WEBPVP8 not a real picture';
  const image = await w.call('POST /api/models/{id}/images', iu, 201, { body: webp, type: 'image/webp' });
  await w.call('POST /api/models/{id}/images', iu, 400, { body: 'GIF89a, not accepted', type: 'image/webp' });
  await w.call('POST /api/models/{id}/images', `/api/models/${m}/images`, 404, { body: webp, type: 'image/webp' });
  await w.call('POST /api/models/{id}/images', iu, 403, { token: 'viewer', body: webp, type: 'image/webp' });
  await w.call('POST /api/models/{id}/images', iu, 401, { via: 'lenient', token: null, body: webp, type: 'image/webp' });
  await w.call('POST /api/models/{id}/images', iu, 413, { via: 'lenient', body: 'RIFF0000WEBP' + 'x'.repeat(8 * 1024 * 1024), type: 'image/webp' });
  const imageUrl = image.json?.image?.url ?? `${iu}/${'0'.repeat(64)}.webp`;
  const img = await w.call('GET /api/models/{id}/images/{name}', imageUrl, 200, { token: null });
  await w.call('GET /api/models/{id}/images/{name}', imageUrl, 304, { token: null, headers: { 'If-None-Match': img.headers.get('etag') } });
  await w.call('GET /api/models/{id}/images/{name}', `${iu}/${'0'.repeat(64)}.png`, 404, { token: null });
  await w.call('GET /api/models/{id}/images/{name}', `/api/models/${hidden.id}/images/${'0'.repeat(64)}.png`, 404, { token: null });

  // --- the layout ---
  const lu = `/api/models/${model.id}/layout`;
  const layout = { version: 1, title: 'one view', panels: [{ id: 'main', kind: 'viewer', x: 0, y: 0, w: 1, h: 1 }], buttons: [{ label: 'Reset', action: 'resetView' }] };
  await w.call('GET /api/models/{id}/layout', lu, 404, { token: null });
  const fallback = await w.call('GET /api/models/{id}/layout', `${lu}?default=1`, 200, { token: null });
  if (JSON.stringify(fallback.json) !== '{"version":1}' || !/-r0"$/.test(fallback.headers.get('etag') ?? '')) w.failures.push(`?default=1 without a layout: ${fallback.text} (ETag ${fallback.headers.get('etag')})`);
  await w.call('PUT /api/models/{id}/layout', lu, 400, { body: { ...layout, sync: [['main', 'missing']] } });
  await w.call('PUT /api/models/{id}/layout', lu, 403, { token: 'viewer', body: layout });
  await w.call('PUT /api/models/{id}/layout', `/api/models/${m}/layout`, 404, { body: layout });
  await w.call('PUT /api/models/{id}/layout', lu, 415, { via: 'lenient', body: 'x', type: 'text/plain' });
  await w.call('PUT /api/models/{id}/layout', lu, 413, { via: 'lenient', body: tooBig });
  const stored = await w.call('PUT /api/models/{id}/layout', lu, 200, { body: layout });
  await w.call('PUT /api/models/{id}/layout', lu, 428, { body: layout });
  await w.call('PUT /api/models/{id}/layout', lu, 412, { body: layout, headers: { 'If-Match': `"l${model.id}-r99"` } });
  await w.call('PUT /api/models/{id}/layout', lu, 200, { body: { ...layout, title: 'two' }, headers: { 'If-Match': stored.headers.get('etag') } });
  const got = await w.call('GET /api/models/{id}/layout', lu, 200, { token: null });
  await w.call('GET /api/models/{id}/layout', lu, 304, { token: null, headers: { 'If-None-Match': got.headers.get('etag') } });

  // --- technical prints of the baked sphere (radius 10, no colour, no AO) ---
  const printsUrl = `/api/models/${model.id}/prints`;
  const printBody = { view: 'front', mmPerPixel: 0.5, style: 'lambert', sections: [{ point: [0, 0, 2], normal: [0, 0, 1] }] };
  await w.call('POST /api/models/{id}/prints', printsUrl, 409, { body: { ...printBody, style: 'color' } });
  await w.call('POST /api/models/{id}/prints', `/api/models/${inputs.id}/prints`, 409, { body: printBody });
  await w.call('POST /api/models/{id}/prints', printsUrl, 404, { body: { ...printBody, version: 99 } });
  await w.call('POST /api/models/{id}/prints', `/api/models/${m}/prints`, 404, { body: printBody });
  await w.call('POST /api/models/{id}/prints', printsUrl, 400, { body: { ...printBody, view: { direction: [0, 0, -1], up: [0, 0, 2] } } });
  await w.call('POST /api/models/{id}/prints', printsUrl, 400, { body: { ...printBody, extent: [50000, 10] } });
  await w.call('POST /api/models/{id}/prints', printsUrl, 400, { via: 'lenient', body: { ...printBody, style: 'sketch' } });
  await w.call('POST /api/models/{id}/prints', printsUrl, 403, { token: 'viewer', body: printBody });
  await w.call('POST /api/models/{id}/prints', printsUrl, 415, { via: 'lenient', body: 'x', type: 'text/plain' });
  await w.call('POST /api/models/{id}/prints', printsUrl, 413, { via: 'lenient', body: tooBig });
  const queued = (await w.call('POST /api/models/{id}/prints', printsUrl, 202, { body: printBody })).json;
  await w.waitJob(queued.print.job);
  const print = (await w.call('GET /api/prints/{pid}', `/api/prints/${queued.print.id}`, 200)).json;
  if (print?.files?.sections?.length !== 1) w.failures.push(`the print lists ${print?.files?.sections?.length} section files, not 1`);
  await w.call('GET /api/prints/{pid}', `/api/prints/${m}`, 404);
  await w.call('GET /api/prints/{pid}', `/api/prints/${queued.print.id}`, 403, { token: 'viewer' });
  await w.call('GET /api/prints/{pid}/files/{name}', print.files.json, 200);
  await w.call('GET /api/prints/{pid}/files/{name}', `/api/prints/${queued.print.id}/files/other.tif`, 404);
  await w.call('GET /api/prints/{pid}/files/{name}', print.files.json, 403, { token: 'viewer' });

  // --- exports of the baked sphere (issue 16): 202 with the job, then the file ---
  const glbUrl = `/api/models/${model.id}/export.glb`;
  await w.call('GET /api/models/{id}/export.glb', `${glbUrl}?error=-1`, 400, { via: 'lenient', token: null });
  await w.call('GET /api/models/{id}/export.glb', `/api/models/${m}/export.glb`, 404, { token: null });
  await w.call('GET /api/models/{id}/export.glb', `${glbUrl}?version=99`, 404, { token: null });
  await w.call('GET /api/models/{id}/export.glb', `/api/models/${inputs.id}/export.glb`, 409);
  const glbJob = (await w.call('GET /api/models/{id}/export.glb', `${glbUrl}?error=0`, 202, { token: null })).json;
  await w.waitJob(glbJob.job);
  await w.call('GET /api/models/{id}/export.glb', `${glbUrl}?error=0`, 200, { token: null });
  const tilesUrl = `/api/models/${model.id}/versions/1/tiles`;
  await w.call('GET /api/models/{id}/versions/{version}/tiles/{name}', `${tilesUrl}/n0.glb`, 404, { token: null });
  const tilesJob = (await w.call('GET /api/models/{id}/versions/{version}/tiles/{name}', `${tilesUrl}/tileset.json`, 202, { token: null })).json;
  await w.waitJob(tilesJob.job);
  await w.call('GET /api/models/{id}/versions/{version}/tiles/{name}', `${tilesUrl}/tileset.json`, 200, { token: null });
  await w.call('GET /api/models/{id}/versions/{version}/tiles/{name}', `${tilesUrl}/n0.glb`, 200, { token: null });
  await w.call('GET /api/models/{id}/versions/{version}/tiles/{name}', `${tilesUrl}/other.txt`, 404, { token: null });
}

async function main() {
  const started = Date.now();
  let passed = false;
  const web = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-contract-web-'));
  const photoDir = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-contract-photos-'));
  fs.writeFileSync(path.join(web, 'index.html'), '<!doctype html><title>Patina</title>\n');
  fs.writeFileSync(path.join(web, 'upload.html'), '<!doctype html><title>Patina upload</title>\n');
  // A small upload limit, so that the walk can send a PUT over it (413).
  // rate limits off: the walk sends each operation's cases back to back, and a 429 (its own
  // contract, tested by staff_integration_test) would stand in for the status under test
  const server = new PatinaServer({ workers: 1, web, args: ['--max-upload-bytes', String(kUploadLimit), '--rate-per-minute', '0'] });
  let prism = null;
  let lenient = null;
  try {
    // A registered photo set with a known answer (a relief, six photos, their cameras).
    execFileSync(path.join(path.dirname(paths.server), 'patina-bake'), ['generate-photos', '--out', photoDir, '--side', '64', '--shots', '6', '--size', '160x120'], { stdio: 'pipe' });
    const photos = { dir: photoDir, names: [0, 1, 2, 3, 4, 5].map((i) => `shot_${i}.png`) };
    await server.start();
    const viewer = execFileSync(paths.server, ['token', 'create', '--data', server.dataDir, '--role', 'viewer', '--label', 'contract'], { encoding: 'utf8' })
      .trim().split(/\s+/).pop();
    const tokens = { staff: server.token, viewer, bad: 'not-a-known-token' };

    prism = await startPrismCli(server.url);
    headAware();
    const operations = await getHttpOperationsFromSpec(document);
    const logStream = new PassThrough();
    let lenientLog = '';
    logStream.on('data', (d) => (lenientLog += d));
    const logger = createLogger('LENIENT', { level: 'warn' }, logStream);
    lenient = createServer(operations, {
      cors: false,
      config: { isProxy: true, upstream: new URL(server.url), validateRequest: false, validateResponse: true, checkSecurity: false, errors: true, mock: { dynamic: false } },
      components: { logger },
    });
    const lenientUrl = await lenient.listen(0, '127.0.0.1');
    const w = new ContractWalk(server, prism.url, lenientUrl, tokens);
    for (const problem of uncompilableSchemas(operations)) w.failures.push(`Prism cannot compile a schema, so it checks nothing against it: ${problem}`);
    try {
      await walkEverything(w, photos);
    } catch (e) {
      // an answer the walk needed to go on was refused (the failures so far say why)
      w.failures.push(`the walk stopped: ${e.stack ?? e}`);
    }

    // An unknown token is refused (401) on every route, public ones included, before the route
    // looks at anything else (lenient: the requests carry no body or parameters).
    for (const o of operations) {
      await w.call(`${o.method.toUpperCase()} ${o.path}`, o.path.replace(/\{[^}]+\}/g, '1'), 401, { via: 'lenient', token: 'bad' });
    }

    // Every documented operation was walked.
    const documented = operations.map((o) => `${o.method.toUpperCase()} ${o.path}`);
    const missed = documented.filter((op) => !w.touched.has(op));
    for (const op of missed) w.failures.push(`${op}: not walked`);
    for (const op of w.touched.keys()) if (!documented.includes(op)) w.failures.push(`${op}: walked but not in openapi.yaml`);
    const statuses = [...w.touched.values()].reduce((n, s) => n + s.size, 0);
    try {
      const health = await fetch(`${server.url}/api/health`);
      if (health.status !== 200) w.failures.push(`the server answers /api/health with ${health.status} after the walk`);
    } catch (e) {
      w.failures.push(`the server does not answer /api/health after the walk (${e.message}):\n${server.log}`);
    }
    const prismViolations = (prism.log.match(/Violation:/g) ?? []).length + (lenientLog.match(/Violation:/g) ?? []).length;
    if (prismViolations) w.failures.push(`Prism logged ${prismViolations} violations:\n${prism.log}\n${lenientLog}`);
    console.error(`prism walk: ${w.requests} requests, ${w.touched.size}/${documented.length} operations, ${statuses} (operation, status) pairs, ` +
      `${w.failures.length} failures, ${((Date.now() - started) / 1000).toFixed(1)} s`);
    for (const o of operations) {
      const op = `${o.method.toUpperCase()} ${o.path}`;
      const walked = [...(w.touched.get(op) ?? [])].sort();
      const unwalked = o.responses.map((r) => Number(r.code)).filter((c) => !walked.includes(c));
      console.error(`  ${op}: ${walked.join(' ')}${unwalked.length ? ` (documented, not walked: ${unwalked.join(' ')})` : ''}`);
    }
    for (const f of w.failures) console.error(`FAIL ${f}`);
    if (!w.failures.length) passed = true;
  } finally {
    if (lenient) await lenient.close();
    if (prism && prism.child.exitCode === null) prism.child.kill('SIGTERM');
    await server.stop();
    fs.rmSync(web, { recursive: true, force: true });
    fs.rmSync(photoDir, { recursive: true, force: true });
  }
  return passed;
}

// Fails unless the walk finished and passed (a promise left pending with nothing to wait on
// would otherwise end the process with 0).
process.exitCode = 1;
main().then((passed) => {
  process.exitCode = passed ? 0 : 1;
}, (e) => {
  console.error(e.stack ?? e);
  process.exit(1);
});
