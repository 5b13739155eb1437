import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';
import { makeSyntheticDag } from './SyntheticDag.js';

const dag = makeSyntheticDag({ n: 16 });
const index = PatchIndex.parse(dag, 'synthetic');
const patchLeaves = new Map(dag.nodes.map((n) => [n.id, n.patches.map((p) => p.leaves)]));
const all = () => true;

function view(eye, target = [8, 8, 0], viewportHeight = 600) {
  return ViewFrustum.lookAt({ eye, target, up: [0, 1, 0], fovY: Math.PI / 3, aspect: 1, near: 0.01, far: 1000, viewportHeight });
}

// A deterministic PRNG so failures reproduce.
function random(seed) {
  let s = seed >>> 0;
  return () => {
    s = (s * 1664525 + 1013904223) >>> 0;
    return s / 2 ** 32;
  };
}

// Every leaf cell is drawn by exactly one patch, no drawn patch points to a selected child, and
// every selected node has all its parents selected.
function assertCrackFree(cut) {
  const covered = new Array(dag.leafCount).fill(0);
  for (const [id, drawn] of cut.drawnPatches) {
    const node = index.node(id);
    for (const k of drawn) {
      const patch = node.patches[k];
      assert.ok(patch.child === null || !cut.selected.has(patch.child), `node ${id} patch ${k} drawn over selected child ${patch.child}`);
      for (const leaf of patchLeaves.get(id)[k]) covered[leaf] += 1;
    }
  }
  for (const id of cut.selected) {
    for (const p of index.node(id).parents) assert.ok(cut.selected.has(p), `node ${id} selected without its parent ${p}`);
  }
  covered.forEach((c, leaf) => assert.equal(c, 1, `leaf ${leaf} drawn ${c} times`));
}

test('cutMeetsErrorTargetWhenBudgetAllows', () => {
  for (const eye of [[8, 8, 30], [2, 2, 3], [8, 8, 1.5], [-10, 8, 5]]) {
    const selector = new CutSelector(index, { targetError: 1, triangleBudget: 1e9, gpuBudget: 1e12 });
    const cut = selector.select(view(eye), all);
    assert.ok(cut.errorReached <= 1, `eye ${eye}: reached ${cut.errorReached}`);
    assert.equal(cut.stopReason, 'target');
    assertCrackFree(cut);
  }
});

test('cutRefinesOnlyWhereNeeded', () => {
  const selector = new CutSelector(index, { targetError: 1, triangleBudget: 1e9, gpuBudget: 1e12 });
  const far = selector.select(view([8, 8, 400]), all);
  const near = selector.select(view([8, 8, 3]), all);
  assert.ok(far.triangles < near.triangles, `${far.triangles} vs ${near.triangles}`);
  // close to one corner: the leaves near it are selected, the far corner stays coarse
  const corner = selector.select(view([1, 1, 0.6], [1, 1, 0]), all);
  const leafNear = dag.nodes.find((n) => n.level === 0 && n.sphere[0] < 2 && n.sphere[1] < 2);
  const leafFar = dag.nodes.find((n) => n.level === 0 && n.sphere[0] > 14 && n.sphere[1] > 14);
  assert.ok(corner.selected.has(leafNear.id));
  assert.ok(!corner.selected.has(leafFar.id));
  assertCrackFree(corner);
});

test('cutNeverExceedsTriangleBudget', () => {
  const rnd = random(7);
  for (let i = 0; i < 200; ++i) {
    const budget = 200 + Math.floor(rnd() * 8000);
    const eye = [rnd() * 20 - 2, rnd() * 20 - 2, 0.3 + rnd() * 20];
    const selector = new CutSelector(index, { targetError: 0.2 + rnd() * 3, triangleBudget: budget, gpuBudget: 1e12 });
    const cut = selector.select(view(eye), all);
    assert.ok(cut.triangles <= budget, `eye ${eye}: ${cut.triangles} > ${budget}`);
    let drawn = 0;
    for (const [id, ks] of cut.drawnPatches) for (const k of ks) drawn += index.node(id).patches[k].triangles;
    assert.equal(drawn, cut.triangles);
    assertCrackFree(cut);
  }
});

test('cutNeverExceedsGpuBudget', () => {
  const rnd = random(11);
  for (let i = 0; i < 100; ++i) {
    const gpuBudget = 20000 + Math.floor(rnd() * 400000);
    const gpuBytes = (node) => node.triangles * 10 + 100;
    const selector = new CutSelector(index, { targetError: 0.5, triangleBudget: 1e9, gpuBudget, gpuBytes });
    const cut = selector.select(view([rnd() * 16, rnd() * 16, 0.5 + rnd() * 10]), all);
    const used = [...cut.selected].reduce((s, id) => s + gpuBytes(index.node(id)), 0);
    assert.equal(used, cut.gpuBytes);
    assert.ok(used <= gpuBudget, `${used} > ${gpuBudget}`);
    if (cut.stopReason === 'memory') assert.ok(cut.errorReached > 0.5);
  }
});

test('cutIsCrackFreeWithAnyResidentSet', () => {
  const rnd = random(3);
  for (let i = 0; i < 200; ++i) {
    const resident = new Set(dag.nodes.filter(() => rnd() < 0.7).map((n) => n.id));
    resident.add(index.roots[0]);
    const selector = new CutSelector(index, { targetError: 0.3, triangleBudget: 1e9, gpuBudget: 1e12 });
    const cut = selector.select(view([rnd() * 16, rnd() * 16, 0.5 + rnd() * 5]), (id) => resident.has(id));
    for (const id of cut.selected) assert.ok(resident.has(id), `non-resident node ${id} selected`);
    assertCrackFree(cut);
  }
});

test('tighterBudgetNeverLowersReachedError', () => {
  const v = view([4, 4, 1.2]);
  let previous = -1;
  for (const budget of [1e6, 20000, 8000, 3000, 1000, 300]) {
    const cut = new CutSelector(index, { targetError: 0.1, triangleBudget: budget, gpuBudget: 1e12 }).select(v, all);
    assert.ok(cut.errorReached >= previous, `budget ${budget}: ${cut.errorReached} < ${previous}`);
    previous = cut.errorReached;
  }
});

test('missingChunksAreRequestedByPriorityRootsFirst', () => {
  const none = new CutSelector(index, { targetError: 1 }).select(view([8, 8, 3]), () => false);
  assert.deepEqual(none.requests.map((r) => r.id), index.roots);
  assert.equal(none.selected.size, 0);
  assert.equal(none.stopReason, 'missing');

  const rootOnly = new Set(index.roots);
  const cut = new CutSelector(index, { targetError: 1 }).select(view([3, 3, 2]), (id) => rootOnly.has(id));
  assert.ok(cut.requests.length > 0);
  for (let i = 1; i < cut.requests.length; ++i) assert.ok(cut.requests[i - 1].priority >= cut.requests[i].priority);
  for (const r of cut.requests) assert.ok(index.node(r.id).parents.every((p) => rootOnly.has(p)), `request ${r.id} below a missing node`);
});

test('nodesOutsideTheFrustumAreNotRefined', () => {
  // looking away from the model: only the roots are drawn
  const cut = new CutSelector(index, { targetError: 0.1, triangleBudget: 1e9, gpuBudget: 1e12 }).select(view([8, 8, 60], [8, 8, 100]), all);
  assert.deepEqual([...cut.selected], index.roots);
  assert.equal(cut.requests.length, 0);
});

test('prefetchAsksForCandidatesJustBelowTheTarget', () => {
  const v = view([8, 8, 20]);
  const full = new CutSelector(index, { targetError: 1, triangleBudget: 1e9, gpuBudget: 1e12 }).select(v, all);
  const resident = new Set(full.selected);
  const cut = new CutSelector(index, { targetError: 1, prefetchRatio: 0.1, maxPrefetch: 3 }).select(v, (id) => resident.has(id));
  assert.ok(cut.requests.length > 0 && cut.requests.length <= 3);
  for (const r of cut.requests) {
    assert.ok(r.priority <= 1 && r.priority > 0.1, `priority ${r.priority}`);
    assert.ok(!resident.has(r.id));
  }
});
