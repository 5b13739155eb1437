// The deviation map's client part (issue 15 item 2): its shader code exists only when the index
// has a `deviation` attribute; the ramp, the no-match flag and the legend's numbers.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { buildShaderVariant, deviationRamp, kDeviationRamp, kNoMatchColor } from '../../web-client/src/render/ShaderVariant.js';
import { formatDeviation, legendTicks, rampGradient } from '../../web-client/src/ui/DeviationLegend.js';
import { ModelRenderer } from '../../web-client/src/render/ModelRenderer.js';
import * as THREE from '../../web-client/node_modules/three/build/three.module.js';

const position = { name: 'position', dracoId: 0, type: 'float32', components: 3 };
const normal = { name: 'normal', dracoId: 1, type: 'float32', components: 3 };
const deviation = {
  name: 'deviation', dracoId: 2, type: 'int16', components: 1, encoding: 'snorm16', scale: 1 / 32767,
  noMatch: -32768, maxDistance: 1, range: [-0.2, 0.5], units: 'mm', quantity: 'signedDistance', align: 'none',
};

test('aModelWithoutDeviationHasNoDeviationCode', () => {
  const { features, vertexShader, fragmentShader } = buildShaderVariant([position, normal, { name: 'ao', dracoId: 2, type: 'uint8', components: 1 }]);
  assert.equal(features.deviation, false);
  for (const word of ['deviation', 'vDeviation', 'vNoMatch', 'deviationRamp', 'uDeviationScale', 'uShowDeviation', 'uNoMatchColor']) {
    assert.ok(!new RegExp(`\\b${word}\\b`).test(vertexShader + fragmentShader), `"${word}" in a shader without deviation`);
  }
});

test('deviationAttributeDrivesTheRampAndFlagsNoMatch', () => {
  const { features, vertexShader, fragmentShader } = buildShaderVariant([position, normal, deviation]);
  assert.equal(features.deviation, true);
  assert.match(vertexShader, /in float deviation;/);
  // the no-match value (-32768) is a flag of its own, never a distance
  assert.match(vertexShader, /vNoMatch = deviation < -32767\.5 \? 1\.0 : 0\.0;/);
  assert.match(vertexShader, /vDeviation = deviation < -32767\.5 \? 0\.0 : deviation \* uDeviationScale;/);
  assert.match(fragmentShader, /vec3 deviationRamp\(float t\) \{/);
  assert.match(fragmentShader, /if \(uShowDeviation\) albedo = pow\(vNoMatch > 0\.5 \? uNoMatchColor : deviationRamp\(vDeviation \/ uDeviationRange\), vec3\(2\.2\)\);/);
  // the ramp function is defined before main() uses it
  assert.ok(fragmentShader.indexOf('vec3 deviationRamp') < fragmentShader.indexOf('void main()'));
});

test('aDeviationEntryWithoutScaleOrRangeIsNotShaded', () => {
  assert.equal(buildShaderVariant([position, { ...deviation, scale: undefined }]).features.deviation, false);
  assert.equal(buildShaderVariant([position, { ...deviation, maxDistance: 0 }]).features.deviation, false);
});

test('theRampIsDivergingAndNoMatchIsNotOnIt', () => {
  assert.deepEqual(deviationRamp(0), [0.969, 0.969, 0.969]);
  assert.deepEqual(deviationRamp(-1), kDeviationRamp[0].rgb);
  assert.deepEqual(deviationRamp(5), kDeviationRamp[4].rgb); // clamped
  const below = deviationRamp(-0.75);
  const above = deviationRamp(0.75);
  assert.ok(below[2] > below[0], 'below the reference is blue');
  assert.ok(above[0] > above[2], 'above the reference is red');
  for (let t = -1; t <= 1; t += 0.05) {
    const c = deviationRamp(t);
    const distance = Math.hypot(...c.map((v, k) => v - kNoMatchColor[k]));
    assert.ok(distance > 0.3, `no-match colour too close to the ramp at t=${t}`);
  }
  assert.equal(rampGradient().split('rgb(').length - 1, kDeviationRamp.length);
});

test('legendIsInModelUnits', () => {
  assert.deepEqual(legendTicks(0.5, 'mm').map((t) => t.label), ['−0.500 mm', '−0.250 mm', '0.000 mm', '+0.250 mm', '+0.500 mm']);
  assert.deepEqual(legendTicks(2, 'mm').map((t) => t.t), [0, 0.25, 0.5, 0.75, 1]);
  assert.equal(formatDeviation(0.0123, 0.001, 'm'), '+0.01230 m');
  assert.equal(formatDeviation(-0.1234, 1, 'mm'), '−0.12 mm');
  assert.equal(formatDeviation('noMatch', 1, 'mm'), 'no match');
  assert.equal(formatDeviation(null, 1, 'mm'), '—');
});

test('theValueUnderTheCursorIsInterpolatedAndNoMatchIsReported', () => {
  const r = new ModelRenderer({ attributes: [position, deviation], node: () => null }, null);
  assert.equal(r.uniforms.uDeviationScale.value, 1 / 32767);
  assert.equal(r.uniforms.uDeviationRange.value, 1);
  assert.equal(r.uniforms.uShowDeviation.value, true);
  const geometry = r.buildGeometry_({
    vertexCount: 3, indices: new Uint16Array([0, 1, 2]), patchRanges: [{ start: 0, count: 3 }],
    arrays: {
      position: { data: new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0]), components: 3 },
      deviation: { data: new Int16Array([32767, 0, -32768]), components: 1 },
    },
  });
  assert.equal(geometry.attributes.deviation.normalized, false, 'raw int16 values x uDeviationScale');
  const mesh = new THREE.Mesh(geometry);
  mesh.updateMatrixWorld();
  const hit = (x, y) => ({ object: mesh, face: { a: 0, b: 1, c: 2 }, point: new THREE.Vector3(x, y, 0) });
  // nearest corner 0 (+1 mm), corner 2 has no match: the matched corners' weighted mean
  const value = r.deviationAt(hit(0.2, 0.1));
  assert.ok(Math.abs(value - 0.7 / 0.9) < 1e-6, `got ${value}`);
  assert.equal(r.deviationAt(hit(0.05, 0.9)), 'noMatch');
  assert.equal(r.deviationAt(null), null);
  const plain = new ModelRenderer({ attributes: [position], node: () => null }, null);
  assert.equal(plain.deviationAt(hit(0.2, 0.1)), null);
  assert.equal(plain.uniforms.uDeviationScale, undefined);
});
