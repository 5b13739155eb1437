// Sun masks and sky in the client (protocol/README.md "sunmask", "sky"): the shader variant
// exists only when the model has them, reads the chosen step's bit from WebGL2 integer
// attributes, and relights with the sky's SH. The GLSL expressions the variant generates for the
// bit pick and the sky irradiance are evaluated here (they are also valid JavaScript once the
// GLSL-only tokens are rewritten), on the attribute slices the renderer really builds.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { ModelRenderer, defaultSunStep } from '../../web-client/src/render/ModelRenderer.js';
import { buildShaderVariant, kSunIrradianceKlx, shBasis, siteLighting, skyIrradiance, sunAttributeSlices } from '../../web-client/src/render/ShaderVariant.js';

const position = { name: 'position', dracoId: 0, type: 'float32', components: 3 };
const normal = { name: 'normal', dracoId: 1, type: 'float32', components: 3 };
const sunmaskOf = (steps) => ({
  name: 'sunmask', dracoId: 2, type: 'uint16', components: Math.ceil(steps / 16), encoding: 'bitmask-uint16', steps, firstStep: 0, stepCount: steps,
  schedule: {
    times: Array.from({ length: steps }, (_, i) => `2004-08-01T${String(6 + Math.floor((i * 14) / steps)).padStart(2, '0')}:00:00+03:00`),
    elevationDeg: Array.from({ length: steps }, (_, i) => 70 * Math.sin((Math.PI * (i + 0.5)) / steps)),
    directions: Array.from({ length: steps }, (_, i) => {
      const a = (Math.PI * (i + 0.5)) / steps;
      return [Math.cos(a), 0, Math.sin(a)];
    }),
  },
});

// the CIE overcast sky of unit zenith luminance, exactly (protocol/README.md "sky")
const overcast = [
  [2 * Math.sqrt(Math.PI) / 3, 0, 0], [0, 0, 0], [7 * Math.sqrt(3 * Math.PI) / 18, 0, 0], [0, 0, 0],
  [0, 0, 0], [0, 0, 0], [Math.sqrt(5 * Math.PI) / 12, 0, 0], [0, 0, 0], [0, 0, 0],
].map(([v]) => [v, v, v]);

// a random bit pattern per vertex and word
function masks(vertices, words, seed = 7) {
  let s = seed;
  return Uint16Array.from({ length: vertices * words }, () => ((s = (s * 1103515245 + 12345) >>> 0) >>> 8) & 0xffff);
}

// the vertex shader's `uint sunWord = ...;` and `vSunLit = ...;` lines, as JavaScript
function sunPick(vertexShader) {
  const word = /uint sunWord = (.*);/.exec(vertexShader)[1];
  const lit = /vSunLit = float\((.*)\);/.exec(vertexShader)[1].replace(/uint\(/g, '(').replace(/(\d)u\b/g, '$1');
  return new Function('slices', 'uSunWord', 'uSunBit', `const { ${Object.keys(Object.fromEntries(sunAttributeSlices(16).map((s) => [s.name]))).join(', ')} } = slices; const sunWord = ${word}; return ${lit};`);
}

test('noSunNoSkyNoSiteCode', () => {
  for (const attributes of [[position, normal], [position, normal, { name: 'ao', dracoId: 2, type: 'uint8', components: 1 }]]) {
    const { features, vertexShader, fragmentShader } = buildShaderVariant(attributes, { sky: null });
    assert.equal(features.sun, 0);
    assert.equal(features.sky, false);
    for (const word of ['sunWords0', 'uSunWord', 'uSunBit', 'vSunLit', 'uSunDirection', 'uSky', 'vSky', 'uSiteScale', 'uint']) {
      assert.ok(!new RegExp(`\\b${word}\\b`).test(vertexShader + fragmentShader), `"${word}" in a variant without sun or sky`);
    }
  }
  const r = new ModelRenderer({ attributes: [position, normal], node: () => null }, null);
  for (const u of ['uSunWord', 'uSunBit', 'uSunDirection', 'uSunLight', 'uSky', 'uSiteScale']) assert.ok(!(u in r.uniforms), u);
});

test('sunmaskVariantPicksTheStepBitFromIntegerAttributeWords', () => {
  for (const steps of [8, 16, 17, 80, 92, 256]) {
    const attribute = sunmaskOf(steps);
    const words = attribute.components;
    const { features, vertexShader, fragmentShader } = buildShaderVariant([position, normal, attribute]);
    assert.equal(features.sun, words);
    const slices = sunAttributeSlices(words);
    for (const s of slices) {
      const type = s.size === 1 ? 'uint' : `uvec${s.size}`;
      assert.match(vertexShader, new RegExp(`\\nin ${type} ${s.name};\\n`), `${steps} steps: ${s.name} is a ${type}`);
    }
    assert.match(fragmentShader, /uniform vec3 uSunLight;/, 'the sun is coloured (issue 18)');
    assert.match(fragmentShader, /vec3 sunLight = uSunLight \* vSunLit \* max\(dot\(n, normalize\(uSunDirection\)\), 0\.0\);/);
    assert.match(fragmentShader, /rgb = albedo \* \(staticLight \+ dynamicLight \+ sunLight\);/);
    // the renderer's geometry for 5 vertices with random masks, read back as the shader reads it
    const r = new ModelRenderer(PatchIndex.parse({ attributes: [position, normal, attribute], nodes: siteIndex({ steps, sky: false }).nodes }, 'site'), null);
    assert.equal(r.uniforms.uSunWord.value * 16 + r.uniforms.uSunBit.value, defaultSunStep(r.index.sun), 'starts at the highest sun');
    const data = masks(5, words, steps);
    const g = r.buildGeometry_({
      vertexCount: 5, indices: new Uint16Array([0, 1, 2]), patchRanges: [{ start: 0, count: 3 }],
      arrays: { position: { data: new Float32Array(15), components: 3 }, normal: { data: new Float32Array(15), components: 3 }, sunmask: { data, components: words } },
    });
    assert.equal(g.attributes.sunmask, undefined, 'the raw attribute is replaced by its slices');
    const pick = sunPick(vertexShader);
    for (let v = 0; v < 5; ++v) {
      const perVertex = {};
      for (const s of slices) {
        const a = g.attributes[s.name];
        assert.ok(a.array instanceof Uint16Array && a.gpuType === 1013, `${s.name}: uint16 with gpuType IntType (vertexAttribIPointer)`);
        const c = a.array.slice(v * s.size, (v + 1) * s.size);
        perVertex[s.name] = s.size === 1 ? c[0] : c;
      }
      for (let step = 0; step < steps; ++step) {
        const expected = (data[v * words + (step >> 4)] >> (step & 15)) & 1;
        assert.equal(pick(perVertex, step >> 4, step & 15), expected, `${steps} steps, vertex ${v}, step ${step}`);
      }
    }
  }
});

test('stepsPast256AreNotShadedAndNeedNoAttributeSlots', () => {
  const first = sunmaskOf(256);
  const more = { name: 'sunmask1', dracoId: 3, type: 'uint16', components: 4, encoding: 'bitmask-uint16', steps: 320, firstStep: 256, stepCount: 64 };
  const { vertexShader } = buildShaderVariant([position, normal, first, more]);
  assert.equal((vertexShader.match(/\bin uvec4 sunWords\d;/g) ?? []).length, 4, '16 words: four uvec4');
  assert.ok(!/sunmask1/.test(vertexShader));
});

test('sunStepSelectsWordBitDirectionAndTime', () => {
  const index = PatchIndex.parse(siteIndex({ steps: 92, sky: true }), 'site');
  const f = buildShaderVariant(index.attributes, { sky: index.sky }).features;
  const l = siteLighting(index, f, 37);
  assert.deepEqual([l.word, l.bit], [2, 5]);
  assert.deepEqual(l.sunDirection, index.sun.directions[37]);
  assert.equal(l.time, index.sun.times[37]);
  assert.deepEqual([siteLighting(index, f, 500).word, siteLighting(index, f, 500).bit], [5, 11], 'clamped to the last step (91)');
  assert.deepEqual([siteLighting(index, f, -3).word, siteLighting(index, f, -3).bit], [0, 0]);
  assert.equal(defaultSunStep(index.sun), 45, 'the highest sun');
  // the sky of that step, as the clear sky's SH (with an sh transfer attribute: L_j as they are)
  const sh = siteLighting(index, { ...f, sh: 9 }, 37).sky;
  assert.deepEqual(sh, index.sky.clear[37].sh);
});

test('skyWithoutTransferIsTheUnshadowedIrradianceOfTheNormal', () => {
  const attributes = [position, normal];
  const sky = { overcast, clear: null };
  const { features, vertexShader } = buildShaderVariant(attributes, { sky });
  assert.equal(features.sky, true);
  const line = /vSky = max\(vec3\(0\.0\), (.*)\);/.exec(vertexShader)[1];
  const evaluate = new Function('uSky', 'd', `return ${line};`);
  const l = siteLighting({ sky, sun: null }, features);
  for (const d of [[0, 0, 1], [1, 0, 0], [0, 0.6, 0.8], [0.48, -0.6, 0.64], [0, 0, -1]]) {
    const dv = { x: d[0], y: d[1], z: d[2] };
    const shaded = evaluate(l.sky.map((c) => c[0]), dv) * Math.PI; // vSky = E/π
    assert.ok(Math.abs(shaded - skyIrradiance(overcast, d)[0]) < 1e-9 || (shaded < 0 && skyIrradiance(overcast, d)[0] === 0), `at ${d}: ${shaded}`);
  }
  // against the exact irradiance of the CIE overcast sky, E(n) = ∫ L max(n·ω, 0) dω over the dome
  const exact = (n) => {
    let e = 0;
    const rings = 400;
    const segments = 400;
    for (let i = 0; i < rings; ++i) {
      const z = (i + 0.5) / rings; // cos θ, uniform in solid angle over the upper hemisphere
      const r = Math.sqrt(1 - z * z);
      for (let k = 0; k < segments; ++k) {
        const phi = ((k + 0.5) * 2 * Math.PI) / segments;
        const w = [r * Math.cos(phi), r * Math.sin(phi), z];
        const cos = Math.max(0, n[0] * w[0] + n[1] * w[1] + n[2] * w[2]);
        e += (((1 + 2 * z) / 3) * cos * 2 * Math.PI) / (rings * segments);
      }
    }
    return e;
  };
  assert.ok(Math.abs(exact([0, 0, 1]) - (7 * Math.PI) / 9) < 1e-3, 'the quadrature is right: E(up) = 7π/9');
  for (const n of [[0, 0, 1], [0, 0.6, 0.8], [1, 0, 0]]) {
    const e = skyIrradiance(overcast, n)[0];
    assert.ok(Math.abs(e - exact(n)) / exact(n) < 0.03, `order-2 irradiance at ${n}: ${e.toFixed(4)} vs exact ${exact(n).toFixed(4)}`);
  }
  assert.ok(Math.abs(l.siteScale - Math.PI / skyIrradiance(overcast, [0, 0, 1])[0]) < 1e-12, 'open ground under the overcast sky shows its albedo');
});

test('skyWithTransferRelightsEachChannelThroughTheShadowedTransfer', () => {
  const sh = { name: 'sh', dracoId: 3, type: 'int16', components: 9, encoding: 'int16-scaled', scale: 1e-3, order: 2 };
  const { vertexShader, fragmentShader } = buildShaderVariant([position, normal, sh], { sky: { overcast, clear: null } });
  assert.match(vertexShader, /uniform vec3 uSky\[9\];/);
  assert.match(vertexShader, /vSky = max\(vec3\(0\.0\), uShScale \* \(sh0\[0\] \* uSky\[0\] \+ .* \+ sh2 \* uSky\[8\]\)\);/);
  assert.ok(!/uShLight/.test(vertexShader), 'the synthetic overcast/raking presets give way to the baked sky');
  assert.match(fragmentShader, /vec3 staticLight = vSky \* uSiteScale;/);
  // an open horizontal vertex: its transfer is the projection of max(cos θ, 0) about +z
  const t = new Array(9).fill(0);
  const n = 200000;
  for (let k = 0; k < n; ++k) {
    const z = 1 - (2 * (k + 0.5)) / n;
    const r = Math.sqrt(1 - z * z);
    const phi = k * Math.PI * (3 - Math.sqrt(5));
    const y = shBasis([r * Math.cos(phi), r * Math.sin(phi), z], 9);
    for (let j = 0; j < 9; ++j) t[j] += (y[j] * Math.max(z, 0) * 4 * Math.PI) / n;
  }
  const e = t.reduce((s, tj, j) => s + tj * overcast[j][0], 0); // E = Σ t_j L_j
  assert.ok(Math.abs(e - skyIrradiance(overcast, [0, 0, 1])[0]) < 2e-3, `transfer ${e} vs irradiance formula`);
});

test('clearSkyAndSunShareOneDisplayScale', () => {
  const index = PatchIndex.parse(siteIndex({ steps: 12, sky: true }), 'site');
  const f = buildShaderVariant(index.attributes, { sky: index.sky }).features;
  const skyMax = Math.max(...index.sky.clear.map((s) => {
    const e = skyIrradiance(s.sh, [0, 0, 1]);
    return 0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2];
  }));
  for (let step = 0; step < 12; ++step) {
    const l = siteLighting(index, f, step);
    assert.ok(Math.abs(l.siteScale - Math.PI / (skyMax + kSunIrradianceKlx)) < 1e-12);
    // an index without per-step sun radiance: the white 100 klx sun of before
    for (const c of l.sunLight) assert.ok(Math.abs(c - kSunIrradianceKlx / (skyMax + kSunIrradianceKlx)) < 1e-12);
    // open horizontal ground in full sun never exceeds its albedo
    const e = skyIrradiance(index.sky.clear[step].sh, [0, 0, 1]);
    const shown = (0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]) * (l.siteScale / Math.PI) + l.sunLight[1] * Math.max(0, l.sunDirection[2]);
    assert.ok(shown <= 1 + 1e-9, `step ${step}: ${shown}`);
  }
  const sunOnly = PatchIndex.parse(siteIndex({ steps: 12, sky: false }), 'site');
  const g = buildShaderVariant(sunOnly.attributes, { sky: null });
  assert.equal(g.features.sky, false);
  assert.match(g.fragmentShader, /float staticLight = uAmbient \* occlusion;/, 'a sun without a sky keeps the ambient term');
  assert.deepEqual(siteLighting(sunOnly, g.features, 3).sunLight, [0.8, 0.8, 0.8]);
});

function siteIndex({ steps, sky }) {
  const clear = Array.from({ length: steps }, (_, i) => {
    const k = Math.sin((Math.PI * (i + 0.5)) / steps);
    return { time: `t${i}`, sunUp: true, sh: overcast.map(([v], j) => [v * k * 10 * (j === 0 ? 1 : 0.8), v * k * 11, v * k * 13]) };
  });
  return {
    version: 1, units: 'm', attributes: [position, normal, sunmaskOf(steps)],
    ...(sky ? { sky: { basis: 'sh-real-orthonormal', order: 2, coefficients: 9, overcast: { model: 'cie-overcast', sh: overcast.map((c) => c.slice()) }, clear: { model: 'preetham1999', steps: clear } } } : {}),
    nodes: [{ id: 0, error: 0, sphere: [0, 0, 0, 1], triangles: 1, vertices: 3, bytes: 10, url: 'nodes/0', children: [], patches: [{ child: null, triangles: 1, offset: 0, size: 10 }] }],
  };
}

const siteRejections = [
  ['sunmaskNotUint16', (j) => { j.attributes[2].type = 'uint32'; }, 'site: attribute 2: sunmask is uint32 "bitmask-uint16", expected uint16 "bitmask-uint16"'],
  ['stepCountPastTheWords', (j) => { j.attributes[2].stepCount = 33; }, 'site: attribute 2: sunmask "stepCount" is not an integer in [1, 16]'],
  ['noSchedule', (j) => { delete j.attributes[2].schedule; }, 'site: attribute 2: sunmask has no "schedule"'],
  ['tooFewDirections', (j) => { j.attributes[2].schedule.directions.pop(); }, 'site: attribute 2: sunmask "schedule.directions" has 11 entries, expected 12'],
  ['nanDirection', (j) => { j.attributes[2].schedule.directions[4] = [0, null, 1]; }, 'site: attribute 2: sunmask "schedule.directions" entry 4 is not [x,y,z] with finite numbers'],
  ['skyBasis', (j) => { j.sky.coefficients = 4; }, 'site: sky 0: basis "sh-real-orthonormal" with 4 coefficients, expected "sh-real-orthonormal" with 9'],
  ['overcastShort', (j) => { j.sky.overcast.sh.pop(); }, 'site: sky 0: "overcast.sh" is not 9 [r,g,b] triples of finite numbers'],
  ['clearStepBad', (j) => { j.sky.clear.steps[3].sh[2] = [1, 2]; }, 'site: sky 0: "clear.steps" entry 3: "sh" is not 9 [r,g,b] triples of finite numbers'],
  ['clearStepsFewerThanSunSteps', (j) => { j.sky.clear.steps.length = 10; }, 'site: sky 0: "clear.steps" has 10 entries, the sunmask 12 steps'],
];
for (const [name, mutate, message] of siteRejections) {
  test(`patchIndexRejects_${name}`, () => {
    const j = siteIndex({ steps: 12, sky: true });
    mutate(j);
    assert.throws(() => PatchIndex.parse(j, 'site'), (e) => e.message === message || assert.fail(`got: ${e.message}`));
  });
}
