import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { makeSyntheticDag } from './SyntheticDag.js';

function minimal() {
  return {
    version: 1, units: 'mm', bounds: [0, 0, 0, 1, 1, 1],
    attributes: [{ name: 'position', dracoId: 0, type: 'float32', components: 3 }],
    nodes: [
      { id: 0, error: 1, sphere: [0, 0, 0, 2], triangles: 3, vertices: 5, bytes: 30, url: 'nodes/0', children: [1],
        patches: [{ child: 1, triangles: 2, offset: 0, size: 20 }, { child: null, triangles: 1, offset: 20, size: 10 }] },
      { id: 1, error: 0, sphere: [0, 0, 0, 1], triangles: 4, vertices: 6, bytes: 12, url: 'nodes/1', children: [],
        patches: [{ child: null, triangles: 4, offset: 0, size: 12 }] },
    ],
  };
}

test('parseBuildsParentsRootsAndTopologicalOrder', () => {
  const dag = makeSyntheticDag({ n: 8 });
  const index = PatchIndex.parse(JSON.stringify(dag), 'synthetic', 'http://127.0.0.1:1/api/models/3/versions/1/index.json');
  assert.deepEqual(index.roots, [0]);
  assert.equal(index.node(5).url, 'http://127.0.0.1:1/api/models/3/versions/1/nodes/5');
  const position = new Map(index.topologicalOrder.map((id, i) => [id, i]));
  for (const n of index.nodes) for (const c of n.children) assert.ok(position.get(n.id) < position.get(c));
  assert.ok(index.nodes.some((n) => n.parents.length > 1), 'the synthetic DAG has shared children');
  assert.equal(index.totalBytes, dag.nodes.reduce((s, n) => s + n.bytes, 0));
});

const rejections = [
  ['notJson', () => '{', /^idx: document 0: not JSON/],
  ['missingNodes', (j) => { delete j.nodes; return j; }, 'idx: document 0: missing "nodes" array'],
  ['noPosition', (j) => { j.attributes[0].name = 'normal'; return j; }, 'idx: document 0: attributes lack "position"'],
  ['unknownType', (j) => { j.attributes[0].type = 'float64'; return j; }, 'idx: attribute 0: unknown type "float64"'],
  ['duplicateId', (j) => { j.nodes[1].id = 0; return j; }, 'idx: node 0: duplicate id'],
  ['nanError', (j) => { j.nodes[1].error = null; return j; }, 'idx: node 1: "error" is not a finite number >= 0'],
  ['patchPastChunk', (j) => { j.nodes[0].patches[1].size = 11; return j; }, 'idx: node 0: patch 1 ends at byte 31, past the chunk\'s 30 bytes'],
  ['overlappingPatches', (j) => { j.nodes[0].patches[1].offset = 19; j.nodes[0].patches[1].size = 5; return j; }, 'idx: node 0: patch 1 overlaps the previous patch'],
  ['patchChildNotAChild', (j) => { j.nodes[0].patches[0].child = 9; return j; }, 'idx: node 0: patch 0 child 9 is not among the node\'s children'],
  ['triangleSumMismatch', (j) => { j.nodes[0].triangles = 4; return j; }, 'idx: node 0: patch triangles sum to 3, not 4'],
  ['tooManyVertices', (j) => { j.nodes[1].vertices = 70000; return j; }, 'idx: node 1: 70000 vertices exceed 65535'],
  ['missingChild', (j) => { j.nodes[1].children = [4]; return j; }, 'idx: node 1: child 4 does not exist'],
  ['cycle', (j) => { j.nodes[1].children = [0]; return j; }, 'idx: document 0: no root node (every node has a parent)'],
];
for (const [name, mutate, message] of rejections) {
  test(`parseRejects_${name}`, () => {
    const doc = mutate(minimal());
    const expected = { message };
    assert.throws(() => PatchIndex.parse(typeof doc === 'string' ? doc : JSON.stringify(doc), 'idx'), expected);
  });
}

test('parseRejectsCycleBelowARoot', () => {
  const j = minimal();
  j.nodes.push({ id: 2, error: 0, sphere: [0, 0, 0, 1], triangles: 1, vertices: 3, bytes: 1, url: 'n/2', children: [1],
    patches: [{ child: 1, triangles: 1, offset: 0, size: 1 }] });
  j.nodes[1].children = [2];
  j.nodes[1].patches = [{ child: 2, triangles: 4, offset: 0, size: 12 }];
  assert.throws(() => PatchIndex.parse(j, 'idx'), { message: 'idx: node 1: is part of a cycle' });
});

// Issue 15 item 7: the index's up direction (protocol/README.md "up")
test('upIsReadUnitAndDefaultsToPlusYForAnOlderIndex', () => {
  assert.deepEqual(PatchIndex.parse(JSON.stringify(minimal()), 'idx').up, [0, 1, 0]);
  const zUp = PatchIndex.parse(JSON.stringify({ ...minimal(), up: { vector: [0, 0, 2], source: 'format' } }), 'idx');
  assert.deepEqual(zUp.up, [0, 0, 1]);
  assert.equal(zUp.upSource, 'format');
  for (const up of [{ vector: [0, 0, 0] }, { vector: [0, 1] }, { vector: [0, 'a', 1] }, null, {}]) {
    assert.throws(() => PatchIndex.parse(JSON.stringify({ ...minimal(), up }), 'idx'), { message: 'idx: up 0: "vector" is not a non-zero [x,y,z] of finite numbers' });
  }
});
