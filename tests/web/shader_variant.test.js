import { test } from 'node:test';
import assert from 'node:assert/strict';
import { acesFilmic, buildShaderVariant, kToneCurves, shAttributeSlices, shBasis, shLighting } from '../../web-client/src/render/ShaderVariant.js';

const position = { name: 'position', dracoId: 0, type: 'float32', components: 3 };
const normal = { name: 'normal', dracoId: 1, type: 'float32', components: 3 };

test('geometryOnlyModelCompilesNoAttributeCode', () => {
  const { vertexShader, fragmentShader } = buildShaderVariant([position, normal]);
  for (const word of ['ao', 'vAo', 'color', 'vColor', 'sh0', 'uShLight', 'coverage', 'NoData']) {
    assert.ok(!new RegExp(`\\b${word}\\b`).test(vertexShader + fragmentShader), `"${word}" in a geometry-only shader`);
  }
  assert.match(fragmentShader, /float occlusion = 1.0;/);
});

test('aoModulatesAmbient', () => {
  const { features, vertexShader, fragmentShader } = buildShaderVariant([position, normal, { name: 'ao', dracoId: 2, type: 'uint8', components: 1 }]);
  assert.equal(features.ao, true);
  assert.match(vertexShader, /in float ao;/);
  assert.match(fragmentShader, /float occlusion = vAo;\n {2}float staticLight = uAmbient \* occlusion;/);
  assert.ok(!/uShLight/.test(vertexShader));
});

test('shVariantDeclaresSplitAttributesAndReplacesAmbient', () => {
  const sh9 = { name: 'sh', dracoId: 3, type: 'int16', components: 9, scale: 1 / 32767 };
  const { features, vertexShader, fragmentShader } = buildShaderVariant([position, normal, sh9]);
  assert.equal(features.sh, 9);
  assert.deepEqual(shAttributeSlices(9).map((s) => [s.name, s.size]), [['sh0', 4], ['sh1', 4], ['sh2', 1]]);
  assert.match(vertexShader, /in vec4 sh0;\nin vec4 sh1;\nin float sh2;/);
  assert.match(vertexShader, /sh2 \* uShLight\[8\]/);
  assert.match(fragmentShader, /float occlusion = vShIrradiance;/);
  assert.ok(!/vAo/.test(fragmentShader));
});

test('colourWithCoverageGetsTheNoDataTint', () => {
  const color = { name: 'color', dracoId: 4, type: 'uint8', components: 4, encoding: 'srgb8+coverage', normalized: true };
  const { features, fragmentShader } = buildShaderVariant([position, color]);
  assert.equal(features.coverage, true);
  assert.equal(features.normal, false);
  // coverage 0 (of 255) is no data; 1 photo is data
  assert.match(fragmentShader, /if \(vColor.a < 0.5 \/ 255.0\) albedo = uShowNoData \? uNoDataTint : vec3\(0.8\);/);
  assert.match(fragmentShader, /vec3 albedo = pow\(vColor.rgb, vec3\(2.2\)\);/, 'sRGB decoded before shading');
  const scan = buildShaderVariant([position, { ...color, encoding: 'srgb+alpha' }]);
  assert.equal(scan.features.coverage, false, 'scanner colours with alpha have no coverage');
  assert.ok(!/uNoDataTint/.test(scan.fragmentShader));
  assert.match(fragmentShader, /dFdx/, 'no normals: flat shading from derivatives');
});

test('shBasisIsOrthonormalOverTheSphere', () => {
  // Monte-Carlo-free check: a Fibonacci sphere quadrature of Y_i Y_j ≈ δ_ij
  const n = 20000;
  const acc = Array.from({ length: 9 }, () => new Array(9).fill(0));
  for (let k = 0; k < n; ++k) {
    const z = 1 - (2 * (k + 0.5)) / n;
    const r = Math.sqrt(1 - z * z);
    const phi = k * Math.PI * (3 - Math.sqrt(5));
    const y = shBasis([r * Math.cos(phi), r * Math.sin(phi), z], 9);
    for (let i = 0; i < 9; ++i) for (let j = 0; j < 9; ++j) acc[i][j] += (y[i] * y[j] * 4 * Math.PI) / n;
  }
  for (let i = 0; i < 9; ++i) for (let j = 0; j < 9; ++j) assert.ok(Math.abs(acc[i][j] - (i === j ? 1 : 0)) < 2e-3, `<Y${i},Y${j}> = ${acc[i][j]}`);
});

test('overcastSkyLightingIntegratesLikeItsRadiance', () => {
  // Σ t_i L_i for the transfer of an unoccluded surface facing `up` (t = projection of max(cos,0))
  // must equal ∫ L(ω) max(cos θ, 0) dω of the radiance (1 + 2 cos θ)/3 — within order-1 truncation.
  const L = shLighting('overcast', 4, { up: [0, 0, 1] });
  const n = 40000;
  let t = [0, 0, 0, 0];
  let exact = 0;
  for (let k = 0; k < n; ++k) {
    const z = 1 - (2 * (k + 0.5)) / n;
    const r = Math.sqrt(1 - z * z);
    const phi = k * Math.PI * (3 - Math.sqrt(5));
    const d = [r * Math.cos(phi), r * Math.sin(phi), z];
    const w = (4 * Math.PI) / n;
    const cos = Math.max(z, 0);
    t = t.map((v, i) => v + shBasis(d, 4)[i] * cos * w);
    exact += ((1 + 2 * z) / 3) * cos * w;
  }
  const e = t.reduce((s, v, i) => s + v * L[i], 0);
  assert.ok(Math.abs(e - exact) / exact < 0.05, `SH ${e} vs exact ${exact}`);
});

// Issue 15 item 7: the tone curves and the AO on the dynamic lights (docs/look.md)
test('toneCurveShapesOnlyTheFullShadingAndMatchesTheAcesFit', () => {
  const { fragmentShader } = buildShaderVariant([position, normal]);
  assert.match(fragmentShader, /rgb = uTerm == 0 \? toneMap\(rgb\) : pow\(rgb, vec3\(1\.0 \/ uGamma\)\);/);
  assert.match(fragmentShader, /if \(uToneCurve == 1\) rgb = clamp\(\(rgb \* \(2\.51 \* rgb \+ 0\.03\)\) \/ \(rgb \* \(2\.43 \* rgb \+ 0\.59\) \+ 0\.14\), 0\.0, 1\.0\);/);
  assert.match(fragmentShader, /vec3 linearToSrgb\(vec3 c\) \{/);
  // 'none' (issue 18): clipped at 1, then sRGB like the other curves
  assert.match(fragmentShader, /else rgb = min\(rgb, vec3\(1\.0\)\);\n {2}return linearToSrgb\(pow\(rgb, vec3\(2\.2 \/ uGamma\)\)\);/);
  // Narkowicz's fit: 0 -> 0, monotonic, 1 -> 0.80, saturates to 1
  assert.equal(acesFilmic(0), 0);
  assert.ok(Math.abs(acesFilmic(1) - 2.54 / 3.16) < 1e-12);
  assert.equal(acesFilmic(1e6), 1);
  for (let x = 0; x < 8; x += 0.01) assert.ok(acesFilmic(x + 0.01) >= acesFilmic(x));
  assert.deepEqual(kToneCurves, { clip: 0, aces: 1, reinhard: 2, none: 3 });
});

test('aoDarkensTheDynamicLightsOnlyInAnAoVariant', () => {
  const withAo = buildShaderVariant([position, normal, { name: 'ao', dracoId: 2, type: 'uint8', components: 1 }]);
  assert.match(withAo.fragmentShader, /uniform float uAoOnLights;/);
  assert.match(withAo.fragmentShader, /dynamicLight \*= mix\(1\.0, vAo, uAoOnLights\);/);
  assert.ok(!/uAoOnLights/.test(buildShaderVariant([position, normal]).fragmentShader));
});
