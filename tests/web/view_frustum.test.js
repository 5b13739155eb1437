import { test } from 'node:test';
import assert from 'node:assert/strict';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';

const view = ViewFrustum.lookAt({ eye: [0, 0, 10], target: [0, 0, 0], fovY: Math.PI / 2, aspect: 2, near: 0.1, far: 100, viewportHeight: 500 });

test('frustumContainsWhatTheCameraSees', () => {
  assert.ok(view.intersectsSphere([0, 0, 0, 0.01]));
  assert.ok(view.intersectsSphere([19, 0, 0, 0.01]), 'aspect 2: x up to 2*tan(45°)*10 = 20 is inside');
  assert.ok(!view.intersectsSphere([21, 0, 0, 0.3]), "1 unit past the edge: 0.447 from the plane");
  assert.ok(!view.intersectsSphere([0, 11, 0, 0.5]));
  assert.ok(!view.intersectsSphere([0, 0, 11, 0.5]), 'behind the eye');
  assert.ok(!view.intersectsSphere([0, 0, -95, 1]), 'beyond the far plane');
  assert.ok(view.intersectsSphere([0, 0, 11, 1.5]), 'a sphere around the eye');
});

test('projectedErrorIsErrorTimesPixelsPerUnitOverDistance', () => {
  // fov 90°: 500 px span 2*d at distance d -> 250/d px per unit
  assert.ok(Math.abs(view.projectedError(0.1, [0, 0, 0, 0]) - (0.1 * 250) / 10) < 1e-9);
  assert.ok(Math.abs(view.projectedError(0.1, [0, 0, 0, 5]) - (0.1 * 250) / 5) < 1e-9, 'measured at the nearest point of the sphere');
  assert.ok(Math.abs(view.projectedError(0.1, [0, 0, 10, 3]) - 250) < 1e-9, "clamped at near inside the sphere");
});

test('fromMatrixAgreesWithLookAt', () => {
  // column-major projection*view of the same camera (as three.js builds it)
  const f = 1 / Math.tan(Math.PI / 4);
  const near = 0.1;
  const far = 100;
  const P = [f / 2, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
  const V = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -10, 1];
  const M = new Array(16).fill(0);
  for (let c = 0; c < 4; ++c) for (let r = 0; r < 4; ++r) for (let k = 0; k < 4; ++k) M[c * 4 + r] += P[k * 4 + r] * V[c * 4 + k];
  const m = ViewFrustum.fromMatrix({ eye: [0, 0, 10], matrix: M, fovY: Math.PI / 2, viewportHeight: 500, near });
  for (const s of [[0, 0, 0, 0.01], [19, 0, 0, 0.01], [21, 0, 0, 0.5], [0, 11, 0, 0.5], [0, 0, 11, 0.5], [0, 0, -95, 1]]) {
    assert.equal(m.intersectsSphere(s), view.intersectsSphere(s), `sphere ${s}`);
  }
});
