// SharedBudget (the compare view's one triangle / GPU budget over two models) and CompareSync
// (the sides a compare page names, the shared frame, the camera state in a side's frame), with
// real CutSelectors over synthetic DAGs for the budget.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';
import { FrameRateController } from '../../web-client/src/core/FrameRateController.js';
import { SharedBudget, splitBudget } from '../../web-client/src/core/SharedBudget.js';
import { compareFrames, compareSpec, parseCompareSide, sectionFromFrame, sectionToFrame, viewFromFrame, viewToFrame } from '../../web-client/src/core/CompareSync.js';
import { makeSyntheticDag } from './SyntheticDag.js';

const index = PatchIndex.parse(makeSyntheticDag({ n: 16 }), 'synthetic');
const view = (distance) => ViewFrustum.lookAt({ eye: [8, 8, distance], target: [8, 8, 0], up: [0, 1, 0], fovY: Math.PI / 3, aspect: 1, near: 0.01, far: 1000, viewportHeight: 600 });

// a side as the Viewer drives it: budget hook, then the cut (every chunk resident)
function side() {
  const selector = new CutSelector(index, { targetError: 0.1 });
  return { selector, streaming: { selector, cache: { budget: 0 } } };
}
function frame(budget, sides, views) {
  return sides.map((s, i) => {
    budget.beforeCut(i, s.streaming);
    const cut = s.selector.select(views[i], () => true);
    budget.afterCut(i, cut, 10);
    return cut;
  });
}

test('splitBudgetSharesEquallyWhenBothOrNeitherAreLimited', () => {
  assert.deepEqual(splitBudget(1000, [null, null]), [500, 500]);
  assert.deepEqual(splitBudget(1000, [{ used: 500, limited: true }, { used: 500, limited: true }]), [500, 500]);
  assert.deepEqual(splitBudget(1000, [{ used: 100, limited: false }, { used: 120, limited: false }]), [500, 500]);
});

test('splitBudgetGivesTheLimitedSideWhatTheSatisfiedOneLeavesAndNeverMoreThanTheTotal', () => {
  // the left needs 100 (keeps 125), the right is limited: it may take the rest, once the left's
  // last cut is no longer on screen with it
  assert.deepEqual(splitBudget(1000, [{ used: 100, limited: false }, { used: 500, limited: true }]), [125, 875]);
  // while the right still draws 900 the left gets only what is left of the total
  assert.deepEqual(splitBudget(1000, [{ used: 100, limited: true }, { used: 900, limited: false }]), [100, 500]);
  for (const last of [[{ used: 0, limited: false }, { used: 1000, limited: true }], [{ used: 300, limited: false }, null]]) {
    const shares = splitBudget(1000, last);
    assert.ok(shares.every((s) => s >= 0));
    assert.ok(shares[0] + shares[1] <= 1000, `${shares}`);
  }
});

test('twoCutsTogetherStayWithinOneTriangleBudgetAndTheBusySideGetsWhatTheOtherDoesNotNeed', () => {
  const total = 6000;
  const budget = new SharedBudget({ triangles: total, gpuBytes: 1e12 });
  const sides = [side(), side()];
  // the left sees the square from far (about 1k triangles meet the target), the right from near
  // (it wants all 16k)
  const views = [view(400), view(40)];
  let cuts;
  for (let f = 0; f < 12; ++f) {
    cuts = frame(budget, sides, views);
    assert.ok(cuts[0].triangles + cuts[1].triangles <= total, `frame ${f}: ${cuts[0].triangles} + ${cuts[1].triangles} > ${total}`);
  }
  assert.notEqual(cuts[0].stopReason, 'triangles');
  assert.equal(cuts[1].stopReason, 'triangles');
  // the right side draws more than an equal half: the left's unused share went to it
  assert.ok(cuts[1].triangles > total / 2, `right drew ${cuts[1].triangles}`);
  assert.ok(budget.allocations[1].triangles > total / 2);
  // both close: both limited, equal halves
  views[0] = view(40);
  for (let f = 0; f < 12; ++f) cuts = frame(budget, sides, views);
  assert.equal(budget.allocations[0].triangles, total / 2);
  assert.equal(budget.allocations[1].triangles, total / 2);
  assert.ok(cuts[0].triangles + cuts[1].triangles <= total);
});

test('theGpuBudgetIsSharedTooAndBoundsEachSidesCache', () => {
  const budget = new SharedBudget({ triangles: 1e9, gpuBytes: 200000 });
  const sides = [side(), side()];
  let cuts;
  for (let f = 0; f < 8; ++f) cuts = frame(budget, sides, [view(40), view(40)]);
  assert.equal(cuts[0].stopReason, 'memory');
  assert.ok(cuts[0].gpuBytes + cuts[1].gpuBytes <= 200000);
  assert.equal(sides[0].streaming.cache.budget, budget.allocations[0].gpuBytes);
});

test('oneFrameRateControllerDrivesBothSidesFromTheSumOfTheirFrameTimes', () => {
  const adaptive = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, window: 3 });
  const budget = new SharedBudget({ adaptive });
  const sides = [side(), side()];
  // each side draws in 25 ms: alone within 33 ms, together 50 ms: over the budget
  for (let f = 0; f < 3; ++f) {
    for (const [i, s] of sides.entries()) {
      budget.beforeCut(i, s.streaming);
      budget.afterCut(i, s.selector.select(view(40), () => true), 25);
    }
  }
  assert.ok(adaptive.error > 1, `error target ${adaptive.error}`);
  for (const [i, s] of sides.entries()) budget.beforeCut(i, s.streaming);
  assert.equal(sides[0].selector.targetError, adaptive.error);
  assert.equal(sides[1].selector.targetError, adaptive.error);
});

test('compareSidesParseAndRejectWithTheSideNamed', () => {
  assert.deepEqual(parseCompareSide('left', '5'), { model: 5, version: null });
  assert.deepEqual(parseCompareSide('right', '5@2'), { model: 5, version: 2 });
  assert.throws(() => parseCompareSide('left', null), { message: 'left: missing (open /compare?left=ID[@v]&right=ID[@v])' });
  assert.throws(() => parseCompareSide('right', '5@x'), { message: 'right: "5@x" is not a model id or ID@version' });
  assert.throws(() => parseCompareSide('right', '0'), { message: 'right: "0" is not a model id or ID@version' });
  const spec = compareSpec(new URLSearchParams('left=5@1&right=5@2&mode=swipe&link=camera,light'));
  assert.deepEqual(spec, { left: { model: 5, version: 1 }, right: { model: 5, version: 2 }, mode: 'swipe', link: { camera: true, light: true, section: false, time: false, display: false } });
  assert.throws(() => compareSpec(new URLSearchParams('left=1&right=2&mode=overlay')), { message: 'mode: "overlay" is not sideBySide or swipe' });
  assert.equal(compareSpec(new URLSearchParams('left=1&right=2&link=camera,section')).link.section, true);
  assert.throws(() => compareSpec(new URLSearchParams('left=1&right=2&link=camera,plane')), { message: 'link: "plane" is not one of camera, light, section, time, display' });
});

test('aLayoutsComparePairingOpensWithItsLinksAndTheQueryWins', () => {
  const layout = { left: { model: 3, version: 1 }, right: { model: 3 }, mode: 'swipe', link: { light: false } };
  assert.deepEqual(compareSpec(new URLSearchParams(''), layout), {
    left: { model: 3, version: 1 }, right: { model: 3, version: null }, mode: 'swipe', link: { camera: true, light: false, section: true, time: true, display: true },
  });
  assert.deepEqual(compareSpec(new URLSearchParams('right=4@2&mode=sideBySide'), layout).right, { model: 4, version: 2 });
});

test('twoVersionsShareOneFrameAndOtherObjectsKeepTheirOwn', () => {
  const a = [10, 0, 0, 100];
  const b = [12, 1, 0, 98];
  const same = compareFrames(a, b);
  assert.equal(same.same, true);
  assert.deepEqual(same.frames[0], same.frames[1]);
  // the union contains both spheres
  for (const s of [a, b]) {
    const u = same.frames[0];
    assert.ok(Math.hypot(s[0] - u[0], s[1] - u[1], s[2] - u[2]) + s[3] <= u[3] + 1e-9);
  }
  const other = compareFrames(a, [0.1, 0.2, 0, 0.1]);
  assert.equal(other.same, false);
  assert.deepEqual(other.frames, [a, [0.1, 0.2, 0, 0.1]]);
});

test('aCameraStateMeansTheSameViewInTheOtherSidesFrame', () => {
  const view = { target: [15, -5, 2], distance: 250, orientation: [0, 0.3826834, 0, 0.9238795], fov: 40 };
  const a = [10, 0, 0, 100];
  const b = [0, 0, 0, 0.5];
  const state = viewToFrame(view, a);
  assert.deepEqual(state.target.map((x) => Math.round(x * 1e9) / 1e9), [0.05, -0.05, 0.02]);
  const there = viewFromFrame(state, b);
  assert.ok(Math.abs(there.distance - 1.25) < 1e-12);
  assert.deepEqual(there.orientation, view.orientation);
  const back = viewFromFrame(viewToFrame(there, b), a);
  for (let i = 0; i < 3; ++i) assert.ok(Math.abs(back.target[i] - view.target[i]) < 1e-9);
  assert.ok(Math.abs(back.distance - view.distance) < 1e-9);
});

test('aSectionPlaneMeansTheSamePlaneInTheOtherSidesFrame', () => {
  const a = [10, 0, 0, 100];
  const b = [0, 2, 0, 0.5];
  const section = { enabled: true, point: [30, -10, 5], normal: [0, 0.6, 0.8] };
  const state = sectionToFrame(section, a);
  assert.deepEqual(state.point.map((x) => Math.round(x * 1e9) / 1e9), [0.2, -0.1, 0.05]);
  const there = sectionFromFrame(state, b);
  assert.deepEqual(there.point.map((x) => Math.round(x * 1e9) / 1e9), [0.1, 1.95, 0.025]);
  assert.deepEqual(there.normal, section.normal);
  assert.equal(there.enabled, true);
  const back = sectionFromFrame(sectionToFrame(there, b), a);
  for (let i = 0; i < 3; ++i) assert.ok(Math.abs(back.point[i] - section.point[i]) < 1e-9);
  assert.equal(sectionToFrame({ ...section, enabled: false }, a).enabled, false);
});
