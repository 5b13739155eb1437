// The frame loop of the core against a simulated network and decoder (async, no WebGL).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { StreamingModel } from '../../web-client/src/core/StreamingModel.js';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';
import { makeSyntheticDag } from './SyntheticDag.js';

const index = PatchIndex.parse(makeSyntheticDag({ n: 16 }), 'synthetic');
const view = (eye, target = [8, 8, 0]) =>
  ViewFrustum.lookAt({ eye, target, fovY: Math.PI / 3, aspect: 1, near: 0.01, far: 1000, viewportHeight: 600 });
const tick = () => new Promise((r) => setImmediate(r));

function makeModel(options = {}) {
  const fetched = [];
  const released = [];
  const aborted = [];
  const model = new StreamingModel({
    index,
    maxInFlight: 3,
    fetchChunk: (node, signal) => new Promise((resolve, reject) => {
      fetched.push(node.id);
      signal.addEventListener('abort', () => {
        aborted.push(node.id);
        reject(Object.assign(new Error('aborted'), { name: 'AbortError' }));
      });
      setImmediate(() => resolve(new ArrayBuffer(node.bytes)));
    }),
    decodeChunk: async (node) => ({ value: { id: node.id }, gpuBytes: node.triangles * 10 }),
    releaseChunk: (node) => released.push(node.id),
    ...options,
  });
  return { model, fetched, released, aborted };
}

async function runFrames(model, v, frames) {
  let cut;
  for (let i = 0; i < frames; ++i) {
    cut = model.update(v);
    await tick();
    await tick();
  }
  return cut;
}

test('streamingConvergesToTheTargetAndZoomingInLowersTheError', async () => {
  const { model, fetched } = makeModel({ selector: { targetError: 1, triangleBudget: 1e9 } });
  const far = await runFrames(model, view([8, 8, 40]), 30);
  assert.ok(far.errorReached <= 1, `far: ${far.errorReached}`);
  const farNodes = far.selected.size;
  const farFetched = fetched.length;
  const near = view([8, 8, 4]);
  const before = model.update(near);
  assert.ok(before.errorReached > 1, 'zooming in raises the on-screen error before finer nodes arrive');
  const after = await runFrames(model, near, 60);
  assert.ok(after.errorReached <= 1, `near: ${after.errorReached}`);
  assert.ok(after.selected.size > farNodes);
  assert.ok(fetched.length > farFetched, 'finer nodes were fetched');
  assert.equal(new Set(fetched).size, fetched.length, 'no chunk fetched twice');
  const s = model.stats();
  assert.equal(s.requestsInFlight, 0);
  assert.equal(s.bytesLoaded, fetched.reduce((sum, id) => sum + index.node(id).bytes, 0));
});

test('streamingStaysWithinTheCacheBudgetByEvicting', async () => {
  const budget = 25000;
  const { model, released } = makeModel({ cacheBudget: budget, selector: { targetError: 0.5, triangleBudget: 1e9 } });
  for (const eye of [[2, 2, 0.5], [14, 2, 0.5], [14, 14, 0.5], [2, 14, 0.5]]) {
    const cut = await runFrames(model, view(eye, [eye[0], eye[1], 0]), 25);
    assert.ok(cut.gpuBytes <= budget);
    assert.ok(model.cache.bytes <= budget, `${model.cache.bytes} > ${budget}`);
  }
  assert.ok(released.length > 0, 'moving around evicted nodes');
  for (const id of model.lastCut.selected) assert.ok(model.cache.has(id), 'the cut is resident');
});

test('streamingCancelsRequestsWhenTheViewMovesAway', async () => {
  const slow = [];
  const { model, aborted } = makeModel({
    selector: { targetError: 0.5, triangleBudget: 1e9, maxPrefetch: 0 },
  });
  await runFrames(model, view([8, 8, 40]), 20);
  // stall the network, then look at one corner and turn to the other before anything lands
  model.queue.fetchChunk = (id, signal) => new Promise((resolve, reject) => {
    slow.push(id);
    signal.addEventListener('abort', () => {
      aborted.push(id);
      reject(Object.assign(new Error('aborted'), { name: 'AbortError' }));
    });
  });
  model.update(view([1, 1, 0.5], [1, 1, 0]));
  assert.ok(slow.length > 0);
  model.update(view([15, 15, 0.5], [15, 15, 0]));
  assert.ok(aborted.length > 0, 'requests for the left corner were cancelled');
  for (const id of aborted) assert.ok(!model.queue.isInFlight(id));
  assert.ok(model.stats().requestsCancelled >= aborted.length);
});
