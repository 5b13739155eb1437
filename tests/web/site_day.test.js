// A site's day in the client (issue 18 items 1-4): the sun's colour and strength per step
// (protocol/README.md "sky", `clear.steps[i].sun`), the sky dome behind the model, auto exposure
// per step under an EV, and the time-lapse's clock. The GLSL expressions the sky dome generates
// are evaluated here as JavaScript (their GLSL-only tokens rewritten), on siteLighting's values.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PatchIndex } from '../../web-client/src/core/PatchIndex.js';
import { ModelRenderer } from '../../web-client/src/render/ModelRenderer.js';
import {
  autoExposures, buildShaderVariant, kAutoExposureSigmaMinutes, kAutoExposureStops, kGroundAlbedo, kSunDrawnRadiusDeg, kSunRadiusDeg,
  shBasis, siteLighting, skyIrradiance, stepSun,
} from '../../web-client/src/render/ShaderVariant.js';
import { skyDomeFragmentShader, skyDomeVertexShader } from '../../web-client/src/render/SkyDome.js';
import { TimeLapse, localClock } from '../../web-client/src/ui/TimeLapse.js';

const position = { name: 'position', dracoId: 0, type: 'float32', components: 3 };
const normal = { name: 'normal', dracoId: 1, type: 'float32', components: 3 };
const luminance = (c) => 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];

// a day of `steps` steps from 06:00 to 20:00 local time: the sun rises in the east (+x) to 70°
// at noon; the clear sky scales with the sun's height; with `sun`, a red, dim sun at the ends of
// the day and a white, strong one at noon
function dayIndex({ steps = 12, sun = true, minutes = true } = {}) {
  const elevation = (i) => 70 * Math.sin((Math.PI * (i + 0.5)) / steps);
  const overcast = Array.from({ length: 9 }, (_, j) => (j === 0 ? [1.18, 1.18, 1.18] : j === 2 ? [1.36, 1.36, 1.36] : [0, 0, 0]));
  const clear = Array.from({ length: steps }, (_, i) => {
    const k = Math.sin((elevation(i) * Math.PI) / 180);
    const step = { time: `t${i}`, sunUp: true, sh: overcast.map(([v], j) => [v * k * 4, v * k * 5, v * k * (j === 0 ? 7 : 6)]) };
    if (sun) {
      const airMass = 1 / Math.max(0.05, k);
      const t = Math.exp(-0.1 * airMass);
      step.sun = { irradiance: [110 * t, 100 * t ** 1.6, 90 * t ** 2.6], illuminance: 0, airMass };
      step.sun.illuminance = luminance(step.sun.irradiance);
    }
    return step;
  });
  const schedule = {
    timeZone: '+03:00',
    times: Array.from({ length: steps }, (_, i) => `2004-08-01T${String(6 + Math.floor((i * 14) / steps)).padStart(2, '0')}:${String(Math.round(((i * 14 * 60) / steps) % 60)).padStart(2, '0')}:00+03:00`),
    elevationDeg: Array.from({ length: steps }, (_, i) => elevation(i)),
    directions: Array.from({ length: steps }, (_, i) => {
      const e = (elevation(i) * Math.PI) / 180;
      const a = (Math.PI * (i + 0.5)) / steps; // east to west through the south
      return [Math.cos(a) * Math.cos(e), -Math.sin(a) * Math.cos(e), Math.sin(e)];
    }),
    ...(minutes ? { minutes: Array.from({ length: steps }, (_, i) => 360 + ((i + 0.5) * 840) / steps) } : {}),
  };
  return {
    version: 1, units: 'm',
    attributes: [position, normal, { name: 'sunmask', dracoId: 2, type: 'uint16', components: Math.ceil(steps / 16), encoding: 'bitmask-uint16', steps, firstStep: 0, stepCount: steps, schedule }],
    sky: { basis: 'sh-real-orthonormal', order: 2, coefficients: 9, overcast: { model: 'cie-overcast', sh: overcast }, clear: { model: 'preetham1999', steps: clear } },
    nodes: [{ id: 0, error: 0, sphere: [0, 0, 0, 1], triangles: 1, vertices: 3, bytes: 10, url: 'nodes/0', children: [], patches: [{ child: null, triangles: 1, offset: 0, size: 10 }] }],
  };
}

const parse = (json) => PatchIndex.parse(json, 'site');
const featuresOf = (index) => buildShaderVariant(index.attributes, { sky: index.sky }).features;

test('theSunOfEachStepHasItsOwnColourAndStrengthOnOneDisplayScale', () => {
  const index = parse(dayIndex());
  const f = featuresOf(index);
  // E_ref: the brightest step's sky on open ground plus its sun facing it
  const keys = index.sky.clear.map((s) => luminance(skyIrradiance(s.sh, [0, 0, 1])) + s.sun.illuminance);
  const reference = Math.max(...keys);
  const dawn = siteLighting(index, f, 0);
  const noon = siteLighting(index, f, 5);
  for (const [l, i] of [[dawn, 0], [noon, 5]]) {
    assert.ok(Math.abs(l.siteScale - Math.PI / reference) < 1e-12);
    l.sunLight.forEach((c, k) => assert.ok(Math.abs(c - index.sky.clear[i].sun.irradiance[k] / reference) < 1e-12, `step ${i} channel ${k}`));
  }
  assert.ok(luminance(dawn.sunLight) < 0.5 * luminance(noon.sunLight), 'the low sun is dimmer');
  assert.ok(dawn.sunLight[0] / dawn.sunLight[2] > 1.3 * (noon.sunLight[0] / noon.sunLight[2]), 'and redder');
  // open horizontal ground never shows brighter than its albedo at any step
  for (let i = 0; i < 12; ++i) {
    const l = siteLighting(index, f, i);
    const shown = luminance(skyIrradiance(index.sky.clear[i].sh, [0, 0, 1])) / reference + luminance(l.sunLight) * Math.max(0, l.sunDirection[2]);
    assert.ok(shown <= 1 + 1e-9, `step ${i}: ${shown}`);
  }
  // the renderer's uniform is the step's RGB
  const r = new ModelRenderer(index, null);
  r.setSunStep(0);
  assert.deepEqual(r.uniforms.uSunLight.value.toArray(), dawn.sunLight);
});

test('anIndexWithoutSunPerStepKeepsTheWhite100KlxSun', () => {
  const index = parse(dayIndex({ sun: false }));
  assert.deepEqual(stepSun(index.sky.clear[3]), { irradiance: [100, 100, 100], illuminance: 100 });
  const l = siteLighting(index, featuresOf(index), 3);
  assert.ok(l.sunLight[0] === l.sunLight[1] && l.sunLight[1] === l.sunLight[2]);
});

// Issue 18 item 6: an index with uploaded probes (sky.probe) lights each step with its probe's sky
// and separated sun instead of the analytic clear sky; a probe without a disc gives no sun.
test('anIndexWithProbesPrefersTheProbesSkyAndSun', () => {
  const j = dayIndex();
  const probeSh = j.sky.clear.steps[0].sh.map((c) => c.map((v) => v * 0.5));
  j.sky.probe = {
    source: 'upload', files: ['0800.exr'], times: ['08:00'],
    steps: j.sky.clear.steps.map((s, i) => ({
      time: s.time, probe: '0800.exr', probeTime: '08:00', sh: probeSh,
      sun: i === 3 ? null : { direction: [0, 0, 1], irradiance: [30, 20, 10], illuminance: luminance([30, 20, 10]), solidAngle: 6.8e-5, angleToScheduleDeg: 1 },
      ...(i === 3 ? { sunNote: 'no pixel brighter than 100 x the median luminance' } : {}),
    })),
  };
  const index = parse(j);
  assert.equal(index.sky.source, 'probe');
  assert.deepEqual(index.sky.clear[0].sh, probeSh);
  assert.deepEqual(stepSun(index.sky.clear[0]), { irradiance: [30, 20, 10], illuminance: luminance([30, 20, 10]) });
  assert.deepEqual(stepSun(index.sky.clear[3]), { irradiance: [0, 0, 0], illuminance: 0 });
  const f = featuresOf(index);
  const lit = siteLighting(index, f, 0);
  const dark = siteLighting(index, f, 3);
  assert.deepEqual(dark.sunLight, [0, 0, 0], 'a probe without a disc lights with its sky alone');
  assert.ok(lit.sunLight[0] > lit.sunLight[2], 'the probe sun is the probe\'s colour');
  assert.equal(parse(dayIndex()).sky.source, 'clear');
  const bad = dayIndex();
  bad.sky.probe = { steps: [{ sh: [[1, 2, 3]] }] };
  assert.throws(() => parse(bad), /"probe.steps" has 1 entries, the sunmask 12 steps/);
  const badSh = dayIndex();
  badSh.sky.probe = { steps: badSh.sky.clear.steps.map((s) => ({ ...s, sh: [[1, 2, 3]] })) };
  assert.throws(() => parse(badSh), /"probe.steps" entry 0: "sh" is not 9/);
});

const sunRejections = [
  ['notAnObject', (s) => (s.sun = 7), '"clear.steps" entry 4: "sun" is not an object'],
  ['irradianceShort', (s) => (s.sun.irradiance = [1, 2]), '"clear.steps" entry 4: "sun" "irradiance" is not [r,g,b] of finite numbers >= 0'],
  ['irradianceNegative', (s) => (s.sun.irradiance = [1, -2, 3]), '"clear.steps" entry 4: "sun" "irradiance" is not [r,g,b] of finite numbers >= 0'],
  ['illuminanceMissing', (s) => delete s.sun.illuminance, '"clear.steps" entry 4: "sun" "illuminance" is not a finite number >= 0'],
  ['airMassZero', (s) => (s.sun.airMass = 0), '"clear.steps" entry 4: "sun" "airMass" is neither null nor a number > 0'],
];
for (const [name, mutate, message] of sunRejections) {
  test(`patchIndexRejectsAStepSun_${name}`, () => {
    const j = dayIndex();
    mutate(j.sky.clear.steps[4]);
    assert.throws(() => parse(j), (e) => e.message === `site: sky 0: ${message}` || assert.fail(`got: ${e.message}`));
  });
}

test('aStepSunWithTheSunDownHasANullAirMass', () => {
  const j = dayIndex();
  j.sky.clear.steps[0].sun = { irradiance: [0, 0, 0], illuminance: 0, airMass: null };
  assert.equal(parse(j).sky.clear[0].sun.airMass, null);
});

test('autoExposureTakesTheDaysLightLevelOutSmoothedOverTime', () => {
  // what is metered: the irradiance averaged over all orientations, (√π/2) L_00 + E_sun / 4
  const meter = (s) => (Math.sqrt(Math.PI) / 2) * luminance(s.sh[0]) + s.sun.illuminance / 4;
  // without minutes there is no smoothing: exactly max_k meter_k / meter_i
  const raw = parse(dayIndex({ minutes: false }));
  const keys = raw.sky.clear.map(meter);
  const reference = Math.max(...keys);
  const exact = autoExposures(raw);
  exact.forEach((e, i) => assert.ok(Math.abs(e - Math.min(2 ** kAutoExposureStops[1], reference / keys[i])) < 1e-9, `step ${i}`));
  assert.equal(Math.min(...exact), 1, 'the brightest step keeps EV 0');
  assert.ok(exact[0] > 2, 'the dawn is brightened');
  // with minutes: a Gaussian of σ = kAutoExposureSigmaMinutes in log2 over the steps' times
  const j = dayIndex({ steps: 96 });
  const index = parse(j);
  const smooth = autoExposures(index);
  const brightest = Math.max(...index.sky.clear.map(meter));
  const stops = index.sky.clear.map((s) => Math.log2(brightest / meter(s)));
  let sum = 0;
  let weight = 0;
  for (let k = 0; k < 96; ++k) {
    const dt = index.sun.minutes[k] - index.sun.minutes[40];
    if (Math.abs(dt) > 3 * kAutoExposureSigmaMinutes) continue;
    const w = Math.exp(-0.5 * (dt / kAutoExposureSigmaMinutes) ** 2);
    sum += w * stops[k];
    weight += w;
  }
  assert.ok(Math.abs(Math.log2(smooth[40]) - sum / weight) < 1e-9);
  const jump = (e, i) => Math.abs(Math.log2(e[i] / e[i - 1]));
  let rawJump = 0;
  let smoothJump = 0;
  for (let i = 1; i < 96; ++i) {
    rawJump = Math.max(rawJump, Math.abs(stops[i] - stops[i - 1]));
    smoothJump = Math.max(smoothJump, jump(smooth, i));
  }
  assert.ok(smoothJump < rawJump, `the largest step-to-step change is smaller smoothed: ${smoothJump} vs ${rawJump} stops`);
  // a dark step is clamped to the range
  j.sky.clear.steps[0].sh = j.sky.clear.steps[0].sh.map(() => [0, 0, 0]);
  j.sky.clear.steps[0].sun = { irradiance: [0, 0, 0], illuminance: 0, airMass: null };
  assert.ok(autoExposures(parse(j))[0] <= 2 ** kAutoExposureStops[1]);
  // no clear sky per step, no auto exposure
  assert.equal(autoExposures({ sky: index.sky, sun: null }), null);
});

test('exposureIsTwoToTheEvTimesTheStepsAutoExposure', () => {
  const index = parse(dayIndex());
  const r = new ModelRenderer(index, null);
  const table = autoExposures(index);
  assert.equal(r.autoExposure, true, 'on by default for a site');
  assert.equal(r.look().toneCurve, 'aces');
  r.setSunStep(0);
  assert.ok(Math.abs(r.exposure() - table[0]) < 1e-12);
  r.setExposureEv(-1.5);
  assert.ok(Math.abs(r.exposure() - 2 ** -1.5 * table[0]) < 1e-12);
  assert.ok(Math.abs(r.exposureEv() + 1.5) < 1e-12);
  r.setSunStep(7);
  assert.ok(Math.abs(r.uniforms.uExposure.value - 2 ** -1.5 * table[7]) < 1e-12, 'the step changes the auto part only');
  r.setAutoExposure(false);
  assert.ok(Math.abs(r.exposure() - 2 ** -1.5) < 1e-12);
  assert.deepEqual(r.setLook({ exposure: 0.5 }).exposure, 0.5, 'setLook sets the user part (linear)');
  assert.throws(() => r.setExposureEv(Number.NaN), /exposure: EV NaN is not a finite number/);
  // an object has no auto exposure and keeps its linear exposure
  const object = new ModelRenderer({ attributes: [position, normal], node: () => null }, null);
  assert.equal(object.autoExposures, null);
  assert.equal(object.setAutoExposure(true), object.look().exposure);
  assert.equal(object.autoExposure, false);
  assert.equal(object.skyDome, undefined, 'no sky, no dome');
});

// the dome's sky expression as JavaScript: the radiance at direction d from uSkyRadiance (one channel)
function domeSky(fragmentShader) {
  const line = /vec3 sky = max\(vec3\(0\.0\), (.*)\);/.exec(fragmentShader)[1];
  return new Function('uSkyRadiance', 'd', `return Math.max(0, ${line});`);
}

test('theSkyDomeShowsTheStepsSkyRadianceOnTheModelsDisplayScale', () => {
  const index = parse(dayIndex());
  const f = featuresOf(index);
  const l = siteLighting(index, f, 3);
  const sky = domeSky(skyDomeFragmentShader);
  const sh = index.sky.clear[3].sh;
  for (const d of [[0, 0, 1], [0.6, 0, 0.8], [0, -0.8, 0.6], [0.48, 0.6, 0.64]]) {
    for (let c = 0; c < 3; ++c) {
      const expected = Math.max(0, shBasis(d, 9).reduce((s, y, j) => s + y * sh[j][c], 0)) * l.siteScale;
      const shown = sky(l.skyRadiance.map((v) => v[c]), { x: d[0], y: d[1], z: d[2] });
      assert.ok(Math.abs(shown - expected) < 1e-9, `at ${d}, channel ${c}: ${shown} vs ${expected}`);
    }
  }
  // a white surface under this step's sky and sun shows as its radiance (E/π) x siteScale: the
  // sky's radiance is on the same scale as the shading, so one exposure serves both
  const e = skyIrradiance(sh, [0, 0, 1]);
  const sunE = index.sky.clear[3].sun.irradiance;
  const up = l.sunDirection[2];
  l.ground.forEach((g, c) => assert.ok(Math.abs(g - ((kGroundAlbedo[c] * (e[c] + sunE[c] * up)) / Math.PI) * l.siteScale) < 1e-12));
  // the disc: the sun's irradiance over the real disc's solid angle, in the sun's colour
  const omega = 2 * Math.PI * (1 - Math.cos((kSunRadiusDeg * Math.PI) / 180));
  l.sunDisc.forEach((v, c) => assert.ok(Math.abs(v - (sunE[c] / omega) * l.siteScale) < 1e-6 * v));
  assert.ok(kSunDrawnRadiusDeg >= kSunRadiusDeg);
  // the dome shares the model's exposure, curve and gamma (the same uniform objects)
  const r = new ModelRenderer(index, null);
  for (const u of ['uExposure', 'uToneCurve', 'uGamma']) assert.equal(r.skyDome.uniforms[u], r.uniforms[u], u);
  assert.ok(r.group.children.includes(r.skyDome.mesh));
  assert.match(skyDomeFragmentShader, /vec3 rgb = toneMap\(max\(radiance \* uExposure, 0\.0\)\);/);
  assert.match(skyDomeFragmentShader, /vec3 toneMap\(vec3 rgb\) \{/);
  assert.match(skyDomeVertexShader, /gl_Position = vec4\(position\.xy, 1\.0, 1\.0\);/);
  r.setSunStep(3);
  assert.deepEqual(r.skyDome.uniforms.uSunDisc.value.toArray().map((v) => Math.fround(v)), l.sunDisc.map((v) => Math.fround(v)));
  // the dome is drawn with the full shading only
  r.uniforms.uTerm.value = 2;
  r.updateSun({ matrixWorldInverse: r.skyDome.uniforms.uCameraToWorld.value.clone() });
  assert.equal(r.skyDome.mesh.visible, false);
  r.uniforms.uTerm.value = 0;
  r.updateSun({ matrixWorldInverse: r.skyDome.uniforms.uCameraToWorld.value.clone() });
  assert.equal(r.skyDome.mesh.visible, true);
});

test('theSunDiscIsNotDrawnWithTheSunBelowTheHorizon', () => {
  const j = dayIndex();
  j.attributes[2].schedule.directions[2] = [0.6, 0, -0.8];
  const index = parse(j);
  assert.deepEqual(siteLighting(index, featuresOf(index), 2).sunDisc, [0, 0, 0]);
  assert.ok(siteLighting(index, featuresOf(index), 3).sunDisc[0] > 0);
});

test('timeLapseStepsAtItsSpeedAndLoopsOrStops', () => {
  const t = new TimeLapse({ steps: 10, speed: 4 });
  assert.equal(t.tick(0, 3), null, 'not playing');
  assert.equal(t.play(3), 3);
  assert.equal(t.tick(1000, 3), null, 'the first tick starts the clock');
  assert.equal(t.tick(1200, 3), null, '0.8 steps due');
  assert.equal(t.tick(1300, 3), 4, '1.2 steps: one, 0.2 carried');
  assert.equal(t.tick(2300, 4), 8, '4 steps per second');
  assert.equal(t.tick(2800, 8), 0, 'loops past the last step');
  t.loop = false;
  t.setSpeed(16);
  assert.equal(t.tick(3300, 8), 9, 'stops at the last step');
  assert.equal(t.playing, false);
  assert.equal(t.play(9), 0, 'playing a finished day starts it again');
  assert.equal(t.toggle(0), 0);
  assert.equal(t.playing, false);
  assert.throws(() => t.setSpeed(0), /time-lapse: speed 0 is not a number of steps per second > 0/);
  assert.throws(() => new TimeLapse({ steps: 0 }), /time-lapse: steps 0 is not an integer >= 1/);
  assert.equal(localClock('2004-08-01T06:21:40+03:00'), '06:21');
  assert.equal(localClock(undefined), '');
});
