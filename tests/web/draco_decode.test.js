// The chunk decode path of the worker, run in Node on bitstreams made by Draco's own encoder
// (draco3d), split exactly as an index describes a chunk.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import { decodeNodePatches, gpuBytesOf } from '../../web-client/src/workers/DracoPatchDecoder.js';
import { splitChunk } from '../../web-client/src/core/ChunkLayout.js';

const require = createRequire(new URL('../../web-client/package.json', import.meta.url));
const draco3d = require('draco3d');

const decoderModule = await draco3d.createDecoderModule({});
const encoderModule = await draco3d.createEncoderModule({});

// A w x w grid of quads on z = x*y/10, with a uint8 "ao" generic attribute = vertex index mod 256.
function encodeGrid(w, withAo) {
  const e = encoderModule;
  const builder = new e.MeshBuilder();
  const mesh = new e.Mesh();
  const positions = [];
  const ao = [];
  const faces = [];
  for (let y = 0; y <= w; ++y) for (let x = 0; x <= w; ++x) {
    positions.push(x, y, (x * y) / 10);
    ao.push((y * (w + 1) + x) % 256);
  }
  for (let y = 0; y < w; ++y) for (let x = 0; x < w; ++x) {
    const v = y * (w + 1) + x;
    faces.push(v, v + 1, v + w + 1, v + 1, v + w + 2, v + w + 1);
  }
  builder.AddFacesToMesh(mesh, faces.length / 3, new Uint32Array(faces));
  const pos = builder.AddFloatAttributeToMesh(mesh, e.POSITION, positions.length / 3, 3, new Float32Array(positions));
  let aoId = -1;
  if (withAo) aoId = builder.AddUInt8Attribute(mesh, e.GENERIC, ao.length, 1, new Uint8Array(ao));
  const encoder = new e.Encoder();
  encoder.SetAttributeQuantization(e.POSITION, 16);
  encoder.SetEncodingMethod(e.MESH_SEQUENTIAL_ENCODING); // keeps vertex order, so values compare
  const out = new e.DracoInt8Array();
  const length = encoder.EncodeMeshToDracoBuffer(mesh, out);
  const bytes = new Uint8Array(length);
  for (let i = 0; i < length; ++i) bytes[i] = out.GetValue(i);
  e.destroy(out); e.destroy(encoder); e.destroy(mesh); e.destroy(builder);
  return { bytes, positionId: pos, aoId, vertexCount: positions.length / 3, triangleCount: faces.length / 3 };
}

test('decodeConcatenatesPatchesOfAChunk', () => {
  const a = encodeGrid(3, true);
  const b = encodeGrid(5, true);
  const chunk = new Uint8Array(a.bytes.length + b.bytes.length);
  chunk.set(a.bytes, 0);
  chunk.set(b.bytes, a.bytes.length);
  const node = {
    url: 'nodes/7',
    bytes: chunk.length,
    patches: [
      { child: 3, triangles: a.triangleCount, offset: 0, size: a.bytes.length },
      { child: null, triangles: b.triangleCount, offset: a.bytes.length, size: b.bytes.length },
    ],
  };
  const attributes = [
    { name: 'position', dracoId: a.positionId, type: 'float32', components: 3 },
    { name: 'ao', dracoId: a.aoId, type: 'uint8', components: 1 },
  ];
  const result = decodeNodePatches(decoderModule, splitChunk(node, chunk.buffer), attributes, node.url);
  assert.equal(result.vertexCount, a.vertexCount + b.vertexCount);
  assert.deepEqual(result.patchRanges, [
    { start: 0, count: a.triangleCount * 3 },
    { start: a.triangleCount * 3, count: b.triangleCount * 3 },
  ]);
  assert.ok(result.indices instanceof Uint16Array);
  // second patch's indices point into its own vertices
  const second = result.indices.subarray(a.triangleCount * 3);
  assert.ok(Math.min(...second) >= a.vertexCount && Math.max(...second) < result.vertexCount);
  assert.ok(result.arrays.ao.data instanceof Uint8Array);
  assert.equal(result.arrays.ao.data[a.vertexCount + 7], 7);
  // positions within 16-bit quantization of the grid
  const p = result.arrays.position.data;
  const last = (result.vertexCount - 1) * 3;
  assert.ok(Math.abs(p[last] - 5) < 1e-3 && Math.abs(p[last + 2] - 2.5) < 1e-3, `${p.subarray(last, last + 3)}`);
  assert.equal(gpuBytesOf(result), result.indices.byteLength + p.byteLength + result.arrays.ao.data.byteLength);
});

test('decodeRejectsMissingAttribute', () => {
  const a = encodeGrid(2, false);
  const attributes = [
    { name: 'position', dracoId: a.positionId, type: 'float32', components: 3 },
    { name: 'ao', dracoId: 5, type: 'uint8', components: 1 },
  ];
  assert.throws(() => decodeNodePatches(decoderModule, [a.bytes], attributes, 'nodes/1'),
    { message: 'nodes/1: patch 0: attribute "ao" (draco id 5) missing' });
});

test('decodeRejectsCorruptBitstream', () => {
  const a = encodeGrid(2, false);
  const broken = a.bytes.slice(0, 20);
  const attributes = [{ name: 'position', dracoId: a.positionId, type: 'float32', components: 3 }];
  assert.throws(() => decodeNodePatches(decoderModule, [broken], attributes, 'nodes/2'), /^Error: nodes\/2: patch 0: /);
});

test('splitChunkRejectsWrongSizeAndNonDraco', () => {
  const node = { url: 'nodes/4', bytes: 10, patches: [{ child: null, triangles: 1, offset: 0, size: 10 }] };
  assert.throws(() => splitChunk(node, new ArrayBuffer(9)), { message: 'nodes/4: chunk 0: 9 bytes, the index says 10' });
  assert.throws(() => splitChunk(node, new ArrayBuffer(10)), { message: 'nodes/4: patch 0: not a Draco bitstream' });
});
