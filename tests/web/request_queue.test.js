import { test } from 'node:test';
import assert from 'node:assert/strict';
import { RequestQueue } from '../../web-client/src/core/RequestQueue.js';
import { ChunkCache } from '../../web-client/src/core/ChunkCache.js';
import { FrameRateController } from '../../web-client/src/core/FrameRateController.js';

// fetches that complete only when the test says so
function manualFetcher() {
  const pending = new Map();
  const fetchChunk = (id, signal) => new Promise((resolve, reject) => {
    pending.set(id, { resolve, reject, signal });
    signal.addEventListener('abort', () => reject(Object.assign(new Error('aborted'), { name: 'AbortError' })));
  });
  return { pending, fetchChunk };
}
const tick = () => new Promise((r) => setImmediate(r));

test('queueKeepsAtMostKInFlightMostUrgentFirst', async () => {
  const { pending, fetchChunk } = manualFetcher();
  const loaded = [];
  const q = new RequestQueue({ fetchChunk, onLoaded: (id) => loaded.push(id), maxInFlight: 2 });
  const wanted = [{ id: 9, priority: 50 }, { id: 4, priority: 20 }, { id: 7, priority: 10 }];
  assert.deepEqual(q.update(wanted), [9, 4]);
  assert.equal(q.inFlight, 2);
  assert.deepEqual(q.update(wanted), []);
  pending.get(9).resolve(new ArrayBuffer(100));
  await tick();
  assert.deepEqual(loaded, [9]);
  assert.deepEqual(q.update(wanted.slice(1)), [7]);
  assert.equal(q.bytesReceived, 100);
});

test('queueCancelsRequestsThatLeftTheCut', async () => {
  const { pending, fetchChunk } = manualFetcher();
  const loaded = [];
  const failed = [];
  const q = new RequestQueue({ fetchChunk, onLoaded: (id) => loaded.push(id), onFailed: (id) => failed.push(id), maxInFlight: 3 });
  q.update([{ id: 1, priority: 3 }, { id: 2, priority: 2 }, { id: 3, priority: 1 }]);
  q.update([{ id: 2, priority: 5 }]);
  assert.equal(pending.get(1).signal.aborted, true);
  assert.equal(pending.get(3).signal.aborted, true);
  assert.equal(pending.get(2).signal.aborted, false);
  assert.equal(q.cancelled, 2);
  pending.get(2).resolve(new ArrayBuffer(1));
  await tick();
  assert.deepEqual(loaded, [2]);
  assert.deepEqual(failed, [], 'a cancelled request is not a failure');
});

test('queueRetriesAFailedChunkOnlyAfterTheDelay', async () => {
  let now = 1000;
  const { pending, fetchChunk } = manualFetcher();
  const failed = [];
  const q = new RequestQueue({ fetchChunk, onLoaded: () => {}, onFailed: (id, e) => failed.push([id, e.message]), retryDelayMs: 500, now: () => now });
  q.update([{ id: 5, priority: 1 }]);
  pending.get(5).reject(new Error('HTTP 503'));
  await tick();
  assert.deepEqual(failed, [[5, 'HTTP 503']]);
  assert.deepEqual(q.update([{ id: 5, priority: 1 }]), []);
  now += 501;
  assert.deepEqual(q.update([{ id: 5, priority: 1 }]), [5]);
});

test('cacheEvictsLeastRecentlyUsedFinestFirstAndKeepsTheCut', () => {
  const evicted = [];
  const cache = new ChunkCache({ budget: 300, onEvict: (id) => evicted.push(id) });
  cache.put(1, 'a', 100, 8, 1); // coarse, old
  cache.put(2, 'b', 100, 1, 1); // fine, old
  cache.put(3, 'c', 100, 4, 2);
  cache.put(4, 'd', 100, 2, 3);
  assert.equal(cache.bytes, 400);
  assert.deepEqual(cache.evict(new Set([4])), [2]);
  assert.deepEqual(evicted, [2]);
  cache.budget = 100;
  cache.touch([1], 5);
  assert.deepEqual(cache.evict(new Set([4])), [3, 1]);
  assert.equal(cache.bytes, 100);
  cache.budget = 0;
  assert.deepEqual(cache.evict(new Set([4])), [], 'the cut stays even over budget');
  assert.equal(cache.has(4), true);
});

test('frameRateControllerRelaxesAndTightensWithinBounds', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 4 });
  for (let i = 0; i < 100; ++i) c.update(100);
  assert.equal(c.error, 4);
  for (let i = 0; i < 200; ++i) c.update(5);
  assert.equal(c.error, 1);
  const steady = new FrameRateController({ targetFps: 30, minError: 1, maxError: 4, initialError: 2 });
  for (let i = 0; i < 50; ++i) steady.update(1000 / 30);
  assert.equal(steady.error, 2);
});
