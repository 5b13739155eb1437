// The client half of the golden vectors (tests/golden/README.md): the index and chunks the C++
// encoder wrote (and tests/unit/protocol/golden_vectors_test.cpp re-encodes byte for byte), read
// through PatchIndex.js, ChunkLayout.js and the Draco decode path of the worker.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { ChunkSource } from '../../web-client/src/core/ChunkSource.js';
import { splitChunk } from '../../web-client/src/core/ChunkLayout.js';
import { decodeNodePatches } from '../../web-client/src/workers/DracoPatchDecoder.js';

const require = createRequire(new URL('../../web-client/package.json', import.meta.url));
const draco3d = require('draco3d');
const decoderModule = await draco3d.createDecoderModule({});

const golden = new URL('../golden/', import.meta.url);
const indexText = readFileSync(new URL('index.json', golden), 'utf8');
const raw = JSON.parse(indexText);
const index = PatchIndex.parse(indexText, 'tests/golden/index.json');
const chunkOf = (node) => {
  const bytes = readFileSync(new URL(node.url, golden));
  return bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
};

// The golden mesh (golden_vectors_test.cpp): 32 x 24 quads, two triangles each.
const kTriangles = 32 * 24 * 2;

test('goldenIndexParsesWithTheEncodersNodesAndAttributes', () => {
  assert.equal(index.version, 1);
  assert.equal(raw.format, 'patina-model/1');
  assert.equal(index.units, 'mm');
  assert.equal(index.nodes.length, raw.nodes.length);
  assert.ok(index.nodes.length >= 4, `${index.nodes.length} nodes`);
  assert.deepEqual(index.roots, raw.roots);
  assert.deepEqual(index.attributes.map((a) => [a.name, a.type, a.components]), [
    ['position', 'float32', 3],
    ['normal', 'float32', 3],
    ['color', 'uint8', 4],
    ['nodeTag', 'uint16', 1],
  ]);
  assert.equal(index.attribute('nodeTag').encoding, 'node-id');
  const finest = index.nodes.flatMap((n) => n.patches).filter((p) => p.child === null);
  assert.equal(finest.reduce((s, p) => s + p.triangles, 0), kTriangles);
  assert.equal(index.topologicalOrder.length, index.nodes.length);
});

test('goldenChunksHaveTheSizesAndPatchOffsetsOfTheIndex', () => {
  assert.equal(readdirSync(new URL('nodes/', golden)).length, index.nodes.length);
  let total = 0;
  for (const node of index.nodes) {
    const chunk = chunkOf(node);
    assert.equal(chunk.byteLength, node.bytes, node.url);
    let end = 0;
    for (const p of node.patches) {
      assert.equal(p.offset, end, `${node.url}: patches are back to back`);
      end += p.size;
    }
    assert.equal(end, node.bytes, `${node.url}: the patches fill the chunk`);
    total += chunk.byteLength;
  }
  assert.equal(total, index.totalBytes);
});

test('goldenChunksDecodeToTheIndexedTrianglesAndAttributes', () => {
  const step = raw.grid.step;
  for (const node of index.nodes) {
    const result = decodeNodePatches(decoderModule, splitChunk(node, chunkOf(node)), index.attributes, node.url);
    assert.equal(result.patchRanges.length, node.patches.length, node.url);
    node.patches.forEach((p, k) => assert.equal(result.patchRanges[k].count, p.triangles * 3, `${node.url} patch ${k}`));
    assert.ok(result.vertexCount >= node.vertices && result.vertexCount <= 65535, `${node.url}: ${result.vertexCount} vertices`);
    assert.ok(Math.max(...result.indices) < result.vertexCount);

    const tag = result.arrays.nodeTag;
    assert.ok(tag.data instanceof Uint16Array);
    assert.equal(tag.components, 1);
    assert.ok(tag.data.every((v) => v === node.id), `${node.url}: nodeTag is the node id on every vertex`);

    const color = result.arrays.color;
    assert.equal(color.components, 4);
    for (let v = 0; v < result.vertexCount; ++v) {
      assert.equal(color.data[v * 4 + 2], 128, `${node.url}: vertex ${v} blue`);
      assert.equal(color.data[v * 4 + 3], 255, `${node.url}: vertex ${v} alpha`);
    }

    // Positions (relative to the index origin) lie in the node's bounding sphere and the
    // model's bounds, within a grid step.
    const p = result.arrays.position.data;
    const [cx, cy, cz, r] = node.sphere;
    for (let v = 0; v < result.vertexCount; ++v) {
      const x = p[v * 3], y = p[v * 3 + 1], z = p[v * 3 + 2];
      assert.ok(Math.hypot(x - cx, y - cy, z - cz) <= r + 2 * step, `${node.url}: vertex ${v} outside the sphere`);
      [x, y, z].forEach((c, k) => {
        assert.ok(c >= raw.bounds.min[k] - step && c <= raw.bounds.max[k] + step, `${node.url}: vertex ${v} outside the bounds`);
      });
    }
    const n = result.arrays.normal.data;
    for (let v = 0; v < result.vertexCount; ++v) {
      const length = Math.hypot(n[v * 3], n[v * 3 + 1], n[v * 3 + 2]);
      assert.ok(Math.abs(length - 1) < 0.01, `${node.url}: normal ${v} has length ${length}`);
    }
  }
});

test('anIndexOfAnotherVersionOrFormatIsRefused', () => {
  const v2 = { ...raw, version: 2 };
  assert.throws(() => PatchIndex.parse(JSON.stringify(v2), 'idx'), { message: 'idx: document 0: version 2 is not supported (this client reads version 1)' });
  const nexus = { ...raw, format: 'nexus/4' };
  assert.throws(() => PatchIndex.parse(JSON.stringify(nexus), 'idx'), { message: 'idx: document 0: format "nexus/4" is not patina-model/1 or patina-model/2' });
});

// patina-model/2 (tests/golden/pack/): the same nodes, each chunk at its offset in chunks.pack.
const packIndexText = readFileSync(new URL('pack/index.json', golden), 'utf8');
const packBytes = readFileSync(new URL('pack/chunks.pack', golden));
const packBase = 'https://cdn.example/models/7/3/index.json';
const packIndex = PatchIndex.parse(packIndexText, 'tests/golden/pack/index.json', packBase);

// A static server's answers for the pack: 206 for one range, 200 when `ignoreRange`.
const staticPack = ({ ignoreRange = false, contentRange = null } = {}) => {
  const requests = [];
  const fetchImpl = async (url, init) => {
    requests.push({ url, range: init.headers.Range ?? null });
    const m = /^bytes=(\d+)-(\d+)$/.exec(init.headers.Range ?? '');
    const whole = packBytes.buffer.slice(packBytes.byteOffset, packBytes.byteOffset + packBytes.byteLength);
    if (ignoreRange || !m) return new Response(whole, { status: 200 });
    const [first, last] = [Number(m[1]), Number(m[2])];
    return new Response(whole.slice(first, last + 1), {
      status: 206,
      headers: { 'Content-Range': contentRange ?? `bytes ${first}-${last}/${packBytes.byteLength}` },
    });
  };
  return { fetchImpl, requests };
};

test('packIndexNamesThePackAndEveryNodeOffset', () => {
  assert.equal(packIndex.format, 'patina-model/2');
  assert.equal(packIndex.packUrl, 'https://cdn.example/models/7/3/chunks.pack');
  assert.equal(packIndex.nodes.length, index.nodes.length);
  assert.equal(packIndex.totalBytes, packBytes.byteLength);
  assert.equal(index.packUrl, null);
});

test('packChunksReadWithRangeAreByteIdenticalToTheNodeChunks', async () => {
  const { fetchImpl, requests } = staticPack();
  const source = new ChunkSource(packIndex, { fetchImpl });
  assert.equal(source.usesPack, true);
  for (const node of packIndex.nodes) {
    const buffer = await source.fetch(node, { headers: { Authorization: 'Bearer t' } });
    assert.deepEqual(new Uint8Array(buffer), new Uint8Array(chunkOf(index.node(node.id))), `node ${node.id}`);
    const patches = splitChunk(node, buffer);
    assert.equal(patches.length, node.patches.length);
  }
  assert.deepEqual(requests[1], { url: packIndex.packUrl, range: `bytes=${packIndex.node(1).offset}-${packIndex.node(1).offset + packIndex.node(1).bytes - 1}` });
});

test('packChunkFromAServerThatIgnoresRangeIsCutFromTheWholePack', async () => {
  const source = new ChunkSource(packIndex, staticPack({ ignoreRange: true }));
  const node = packIndex.node(packIndex.nodes.length - 1);
  assert.deepEqual(new Uint8Array(await source.fetch(node)), new Uint8Array(chunkOf(index.node(node.id))));
});

test('packChunkWithAnotherContentRangeIsRefused', async () => {
  const source = new ChunkSource(packIndex, staticPack({ contentRange: 'bytes 0-9/99' }));
  const node = packIndex.node(1);
  const range = `bytes ${node.offset}-${node.offset + node.bytes - 1}`;
  await assert.rejects(source.fetch(node), { message: `${packIndex.packUrl} (node 1, ${range}): answered Content-Range "bytes 0-9/99"` });
});

test('nodeModeAndPatinaModel1IndexesReadNodeUrls', () => {
  const node = packIndex.node(2);
  assert.deepEqual(new ChunkSource(packIndex, { mode: 'node' }).request(node), { url: node.url, range: null });
  assert.deepEqual(new ChunkSource(index).request(index.node(2)), { url: index.node(2).url, range: null });
});

test('packIndexWithAPackOutsideItsFolderOrOverlappingNodesIsRefused', () => {
  const doc = JSON.parse(packIndexText);
  assert.throws(() => PatchIndex.parse({ ...doc, pack: '../other/chunks.pack' }, 'idx'), { message: 'idx: document 0: "pack" "../other/chunks.pack" is not a relative path below the index' });
  const overlapping = JSON.parse(packIndexText);
  overlapping.nodes[1].offset = overlapping.nodes[0].offset + 1;
  assert.throws(() => PatchIndex.parse(overlapping, 'idx'), /idx: node \d+: overlaps node \d+ in the pack/);
  const missing = JSON.parse(packIndexText);
  delete missing.nodes[3].offset;
  assert.throws(() => PatchIndex.parse(missing, 'idx'), { message: 'idx: node 3: "offset" (in the pack) is not a non-negative integer' });
});
