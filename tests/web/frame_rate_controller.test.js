// FrameRateController against a simulated renderer whose frame time follows the cut it is asked
// to draw: a surface needs ~1/error² triangles, and a CPU-bound frame costs a fixed part plus a
// part per triangle.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { FrameRateController } from '../../web-client/src/core/FrameRateController.js';

// frame time (ms) at error target e (px): fixed + perTriangle / e², times a noise factor
const plant = ({ fixed = 2, perTriangle = 60, noise = 0, seed = 1 } = {}) => {
  let s = seed;
  const random = () => ((s = (s * 1664525 + 1013904223) >>> 0) / 2 ** 32);
  return (e) => (fixed + perTriangle / (e * e)) * (1 + noise * (2 * random() - 1));
};

function run(controller, frameTime, frames) {
  const errors = [];
  const times = [];
  let e = controller.error;
  for (let i = 0; i < frames; ++i) {
    const t = frameTime(e, i);
    times.push(t);
    e = controller.update(t);
    errors.push(e);
  }
  return { errors, times };
}

const reversals = (xs) => {
  let count = 0;
  let direction = 0;
  for (let i = 1; i < xs.length; ++i) {
    const d = Math.sign(xs[i] - xs[i - 1]);
    if (d !== 0 && direction !== 0 && d !== direction) ++count;
    if (d !== 0) direction = d;
  }
  return count;
};

test('relaxesTheTargetWhenFramesAreSlow', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8 });
  const { errors } = run(c, () => 100, 200); // 3x the 33 ms budget whatever the cut
  for (let i = 1; i < errors.length; ++i) assert.ok(errors[i] >= errors[i - 1], `frame ${i}: ${errors[i - 1]} -> ${errors[i]}`);
  assert.equal(errors.at(-1), 8, 'relaxed up to maxError');
});

test('tightensTheTargetWhenFramesAreFast', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: 8 });
  const { errors } = run(c, () => 4, 200);
  for (let i = 1; i < errors.length; ++i) assert.ok(errors[i] <= errors[i - 1]);
  assert.equal(errors.at(-1), 1, 'tightened down to minError');
});

test('staysWithinItsBoundsWhateverTheFrameTimes', () => {
  const c = new FrameRateController({ targetFps: 60, minError: 1.5, maxError: 6, initialError: 3 });
  const times = [0, 1e9, 16, 0.001, 5000, 16.7, 1e-9, 250, 3, 1e6];
  for (let i = 0; i < 2000; ++i) {
    const e = c.update(times[(i * 7) % times.length] * (1 + (i % 5)));
    assert.ok(e >= 1.5 && e <= 6, `frame ${i}: error ${e} outside [1.5, 6]`);
  }
  assert.throws(() => new FrameRateController({ minError: 0 }), /FrameRateController: bounds \[0, 8\] are not 0 < min <= max/);
  assert.throws(() => new FrameRateController({ minError: 4, maxError: 2 }), /bounds \[4, 2\]/);
  assert.equal(new FrameRateController({ minError: 2, maxError: 4, initialError: 10 }).error, 4, 'the initial error is clamped');
});

test('ignoresNonFiniteAndNegativeFrameTimes', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: 2 });
  for (const t of [NaN, Infinity, -5, undefined, null]) assert.equal(c.update(t), 2);
  run(c, () => 33, 50);
  assert.equal(c.error, 2, 'frames on budget after the bad samples: no change');
  assert.equal(c.medianMs, 33, 'the bad samples never entered the window');
});

test('settlesOnTheBudgetWithoutOscillating', () => {
  // the budget (33.3 ms) is met at e = sqrt(60 / 31.3) = 1.38 px
  for (const [start, seed] of [[1, 1], [8, 2], [3, 3]]) {
    const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: start });
    const { errors, times } = run(c, plant({ noise: 0.1, seed }), 600);
    assert.ok(reversals(errors) <= 1, `from ${start}: the target changed direction ${reversals(errors)} times`);
    const last = errors.slice(300);
    assert.ok(last.every((e) => e === last[0]), `from ${start}: still moving after 300 frames (${Math.min(...last)}..${Math.max(...last)})`);
    const tail = times.slice(300).sort((a, b) => a - b);
    const median = tail[tail.length >> 1];
    assert.ok(median > 33.3 * 0.8 && median < 33.3 * 1.2, `from ${start}: median frame ${median.toFixed(1)} ms is off the 33.3 ms budget`);
    assert.ok(c.changes <= 8, `from ${start}: ${c.changes} changes to get there`);
  }
});

test('hysteresisKeepsTheTargetWhileFramesStayNearTheBudget', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: 2 });
  // frame times wandering within ±15 % of the budget: inside the ±20 % band
  const { errors } = run(c, (e, i) => 33.3 * (1 + 0.15 * Math.sin(i / 3)), 400);
  assert.ok(errors.every((e) => e === 2), 'no change inside the band');
  assert.equal(c.changes, 0);
});

test('aSingleSlowFrameDoesNotMoveTheTarget', () => {
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: 2 });
  // a 500 ms hitch every 20 frames (a GC pause, a burst of chunk uploads) among on-budget frames
  const { errors } = run(c, (e, i) => (i % 20 === 10 ? 500 : 32), 400);
  assert.ok(errors.every((e) => e === 2), `moved to ${Math.max(...errors)}`);
});

test('followsALoadChangeBothWays', () => {
  // the scene gets 4x heavier (a closer view) and then light again
  const heavy = plant({ perTriangle: 240 });
  const light = plant({ perTriangle: 60 });
  const c = new FrameRateController({ targetFps: 30, minError: 1, maxError: 8, initialError: 1.38 });
  const { errors } = run(c, (e, i) => (i >= 100 && i < 400 ? heavy(e) : light(e)), 700);
  const settled = (i) => errors[i];
  assert.ok(settled(399) > 2.4 && settled(399) < 3.2, `heavy: ${settled(399)} px (2.77 meets the budget)`);
  assert.ok(settled(699) > 1.2 && settled(699) < 1.6, `light again: ${settled(699)} px (1.38 meets the budget)`);
  assert.ok(reversals(errors) <= 2, `${reversals(errors)} reversals`);
});
