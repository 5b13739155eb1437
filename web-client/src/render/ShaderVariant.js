// GLSL (WebGL2 / GLSL ES 3.00, as three.js ShaderMaterial with glslVersion GLSL3) for exactly the
// attributes a model has: positions and normals always; per-vertex colour with its coverage,
// ambient occlusion, SH transfer and the deviation map only when the index lists them — no
// attribute, no code.
// Pure string building, so the Node tests check what each variant contains.
//
// Shading (thesis ch. 6.2 hybrid for objects): a static diffuse field (ambient x AO, or the SH
// relighting of the environment with the per-vertex transfer) plus a dynamic head-light and a
// movable light. `uTerm` selects what is shown: 0 everything, 1 the occlusion term alone (AO or
// SH irradiance), 2 the dynamic lights alone, 3 the albedo (colour) alone.
// The section plane (ui/ViewerTools.js, every variant, compiled in only while the material
// defines SECTION — a shader that may discard loses early depth testing): fragments where
// dot(uSectionPlane.xyz, p) + uSectionPlane.w > 0 (the removed half-space, model frame) are
// discarded, and back faces — the inside of the surface, seen through the cut — are drawn in the
// flat `uCapColor`: the cut face is capped.

/**
 * Which optional features a model's attribute list (and index `sky`, when given) enables.
 * `sun`: uint16 words per vertex of the `sunmask` attribute (0: none); `sky`: the index has a sky.
 */
export function featuresOf(attributes, { sky = null } = {}) {
  const byName = new Map(attributes.map((a) => [a.name, a]));
  const color = byName.get('color');
  const sh = byName.get('sh');
  const sunmask = byName.get('sunmask');
  const deviation = byName.get('deviation');
  return {
    normal: byName.has('normal'),
    color: Boolean(color),
    // coverage travels in the colour's fourth byte (protocol/README.md "color": 0 = no data,
    // 1..254 photos, 255 scanner) or as its own attribute; "srgb+alpha" (scan colours) has none
    coverage: Boolean(color && color.components === 4 && color.encoding !== 'srgb+alpha') || byName.has('coverage'),
    coverageAttribute: byName.has('coverage'),
    ao: byName.has('ao'),
    sh: sh ? sh.components : 0,
    sun: sunmask ? sunmask.components : 0,
    sky: Boolean(sky),
    // a deviation entry without a usable scale and range is not shaded (nothing to map it to)
    deviation: Boolean(deviation && deviation.scale > 0 && deviation.maxDistance > 0),
  };
}

/**
 * The deviation map's diverging ramp (ColorBrewer RdBu, 5 classes, sRGB 0..1): t = deviation /
 * range in [-1, 1], blue below the reference, white on it, red above. The legend draws the same
 * stops (DeviationLegend.js). "No match" is none of these: kNoMatchColor.
 */
export const kDeviationRamp = [
  { t: -1, rgb: [0.129, 0.4, 0.675] },
  { t: -0.5, rgb: [0.573, 0.773, 0.871] },
  { t: 0, rgb: [0.969, 0.969, 0.969] },
  { t: 0.5, rgb: [0.957, 0.647, 0.51] },
  { t: 1, rgb: [0.698, 0.094, 0.169] },
];
/** sRGB of a vertex with no reference point within maxDistance (mustard: outside the ramp). */
export const kNoMatchColor = [0.85, 0.72, 0.1];

/** The ramp's sRGB at t (clamped to [-1, 1]), as the shader computes it. */
export function deviationRamp(t) {
  const x = Math.min(1, Math.max(-1, t));
  if (x === kDeviationRamp[0].t) return kDeviationRamp[0].rgb.slice();
  for (let i = 1; i < kDeviationRamp.length; ++i) {
    const a = kDeviationRamp[i - 1];
    const b = kDeviationRamp[i];
    if (x === b.t) return b.rgb.slice();
    if (x < b.t) {
      const u = (x - a.t) / (b.t - a.t);
      return a.rgb.map((c, k) => c + (b.rgb[k] - c) * u);
    }
  }
  return kDeviationRamp[kDeviationRamp.length - 1].rgb.slice();
}

/**
 * The tone curves of the full shading and of a site's sky (uniform uToneCurve), applied to linear
 * radiance x exposure before the output encoding: 'clip' (0: x^(1/gamma), clipped by the output —
 * the look before issue 15 item 7), 'aces' (1: Narkowicz's fit of the ACES filmic curve, then
 * sRGB), 'reinhard' (2: x / (1 + x), then sRGB), 'none' (3: min(x, 1), then sRGB). docs/look.md
 * measures them on igea; the toolbar offers none / Reinhard / ACES filmic.
 */
export const kToneCurves = { clip: 0, aces: 1, reinhard: 2, none: 3 };
/** uToneCurve while the viewer meters a frame (Viewer.js meterExposure_): linear radiance x exposure out, no curve, no encoding. */
export const kMeteringCurve = 4;

/** The ACES fit as the shader computes it (linear in, display-linear out, [0, 1]). */
export function acesFilmic(x) {
  return Math.min(1, Math.max(0, (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)));
}

// IEC 61966-2-1 sRGB encoding of a display-linear value in [0, 1]
export const kGlslLinearToSrgb = [
  'vec3 linearToSrgb(vec3 c) {',
  '  c = clamp(c, 0.0, 1.0);',
  '  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));',
  '}',
];

// toneMap(rgb): kToneCurves on linear radiance x exposure (>= 0), then the output encoding (the
// gamma slider bends it: uGamma 2.2 is plain sRGB). The model's full shading and the sky dome
// (SkyDome.js) both end in it, so they share one exposure and one curve.
export const kGlslToneMap = [
  'vec3 toneMap(vec3 rgb) {',
  `  if (uToneCurve == ${kMeteringCurve}) return rgb;`,
  '  if (uToneCurve == 0) return pow(rgb, vec3(1.0 / uGamma));',
  '  if (uToneCurve == 1) rgb = clamp((rgb * (2.51 * rgb + 0.03)) / (rgb * (2.43 * rgb + 0.59) + 0.14), 0.0, 1.0);',
  '  else if (uToneCurve == 2) rgb = rgb / (1.0 + rgb);',
  '  else rgb = min(rgb, vec3(1.0));',
  '  return linearToSrgb(pow(rgb, vec3(2.2 / uGamma)));',
  '}',
];

const glslVec3 = (rgb) => `vec3(${rgb.map((c) => c.toFixed(3)).join(', ')})`;

// GLSL of deviationRamp: piecewise-linear between the stops.
function glslDeviationRamp() {
  const lines = ['vec3 deviationRamp(float t) {', '  float x = clamp(t, -1.0, 1.0);'];
  for (let i = 1; i < kDeviationRamp.length; ++i) {
    const a = kDeviationRamp[i - 1];
    const b = kDeviationRamp[i];
    const mix = `mix(${glslVec3(a.rgb)}, ${glslVec3(b.rgb)}, (x - (${a.t.toFixed(1)})) / ${(b.t - a.t).toFixed(1)})`;
    lines.push(i < kDeviationRamp.length - 1 ? `  if (x <= ${b.t.toFixed(1)}) return ${mix};` : `  return ${mix};`);
  }
  lines.push('}');
  return lines;
}

/** The integer vertex attributes the shader declares for the sunmask words (uvec4 slices). */
export function sunAttributeSlices(words) {
  const slices = [];
  for (let start = 0; start < words; start += 4) slices.push({ name: `sunWords${slices.length}`, start, size: Math.min(4, words - start) });
  return slices;
}

/** Names and sizes of the vertex attributes the shader declares for SH (split into vec4s). */
export function shAttributeSlices(components) {
  const slices = [];
  for (let start = 0; start < components; start += 4) slices.push({ name: `sh${slices.length}`, start, size: Math.min(4, components - start) });
  return slices;
}

const glslType = (n) => (n === 1 ? 'float' : `vec${n}`);
const glslUintType = (n) => (n === 1 ? 'uint' : `uvec${n}`);

// Y_j(d) of shBasis below, as GLSL over a unit vector `d`
const kGlslShBasis = [
  '0.282095', '0.488603 * d.y', '0.488603 * d.z', '0.488603 * d.x',
  '1.092548 * d.x * d.y', '1.092548 * d.y * d.z', '0.315392 * (3.0 * d.z * d.z - 1.0)', '1.092548 * d.x * d.z', '0.546274 * (d.x * d.x - d.y * d.y)',
];

/**
 * GLSL of the variant for `attributes` (the index's list); `options.sky` is the index's sky
 * (PatchIndex.sky) or null. Returns {features, vertexShader, fragmentShader}.
 */
export function buildShaderVariant(attributes, { sky = null } = {}) {
  const f = featuresOf(attributes, { sky });
  const defines = [];
  const vsDecl = [];
  const vsBody = [];
  const fsDecl = [];
  if (f.color) {
    vsDecl.push('in vec4 color;', 'out vec4 vColor;');
    vsBody.push(f.coverageAttribute ? 'vColor = vec4(color.rgb, coverage);' : 'vColor = color;');
    if (f.coverageAttribute) vsDecl.push('in float coverage;');
    fsDecl.push('in vec4 vColor;');
    if (f.coverage) fsDecl.push('uniform vec3 uNoDataTint;', 'uniform bool uShowNoData;');
  }
  if (f.ao) {
    vsDecl.push('in float ao;', 'uniform float uAoScale;', 'out float vAo;');
    vsBody.push('vAo = clamp(ao * uAoScale, 0.0, 1.0);');
    fsDecl.push('in float vAo;');
  }
  if (f.sh) {
    const slices = shAttributeSlices(f.sh);
    for (const s of slices) vsDecl.push(`in ${glslType(s.size)} ${s.name};`);
    const terms = [];
    for (const s of slices) {
      for (let i = 0; i < s.size; ++i) {
        const c = s.size === 1 ? s.name : `${s.name}[${i}]`;
        terms.push(`${c} * ${f.sky ? 'uSky' : 'uShLight'}[${s.start + i}]`);
      }
    }
    if (f.sky) {
      // the sky's RGB radiance through the shadowed transfer: E/π (klx/π for the clear sky)
      vsDecl.push(`uniform vec3 uSky[${f.sh}];`, 'uniform float uShScale;', 'out vec3 vSky;');
      vsBody.push(`vSky = max(vec3(0.0), uShScale * (${terms.join(' + ')}));`);
      fsDecl.push('in vec3 vSky;');
    } else {
      vsDecl.push(`uniform float uShLight[${f.sh}];`, 'uniform float uShScale;', 'out float vShIrradiance;');
      vsBody.push(`vShIrradiance = max(0.0, uShScale * (${terms.join(' + ')}));`);
      fsDecl.push('in float vShIrradiance;');
    }
  } else if (f.sky) {
    // no transfer: the unshadowed irradiance of the normal; uSky[j] = L_j Â_l / π (set by the CPU)
    vsDecl.push('uniform vec3 uSky[9];', 'out vec3 vSky;');
    if (f.normal) {
      vsBody.push('vec3 d = normalize(normal);');
      vsBody.push(`vSky = max(vec3(0.0), ${kGlslShBasis.map((y, j) => `uSky[${j}] * ${y}`).join(' + ')});`);
    } else {
      vsBody.push(`vSky = max(vec3(0.0), uSky[0] * ${kGlslShBasis[0]});`);
    }
    fsDecl.push('in vec3 vSky;');
  }
  if (f.sun) {
    const slices = sunAttributeSlices(f.sun);
    for (const s of slices) vsDecl.push(`in ${glslUintType(s.size)} ${s.name};`);
    vsDecl.push('uniform int uSunWord;', 'uniform int uSunBit;', 'out float vSunLit;');
    // word uSunWord of the concatenated slices (the CPU keeps it in range)
    let pick = '0u';
    for (let k = slices.length - 1; k >= 0; --k) {
      const s = slices[k];
      const word = s.size === 1 ? s.name : `${s.name}[uSunWord - ${s.start}]`;
      pick = k === slices.length - 1 ? word : `uSunWord < ${s.start + s.size} ? ${word} : (${pick})`;
    }
    vsBody.push(`uint sunWord = ${pick};`);
    vsBody.push('vSunLit = float((sunWord >> uint(uSunBit)) & 1u);');
    // uSunLight: the step's sun (RGB, display units: siteLighting), white 0.8 without a sky
    fsDecl.push('in float vSunLit;', 'uniform vec3 uSunDirection;', 'uniform vec3 uSunLight;');
  }
  if (f.sky) fsDecl.push('uniform float uSiteScale;');
  const fsFunctions = [];
  if (f.deviation) {
    // q = -32768: no match (protocol/README.md "deviation"); interpolating it into a neighbour's
    // value would invent distances, so it travels as its own flag
    vsDecl.push('in float deviation;', 'uniform float uDeviationScale;', 'out float vDeviation;', 'out float vNoMatch;');
    vsBody.push('vNoMatch = deviation < -32767.5 ? 1.0 : 0.0;');
    vsBody.push('vDeviation = deviation < -32767.5 ? 0.0 : deviation * uDeviationScale;');
    fsDecl.push('in float vDeviation;', 'in float vNoMatch;', 'uniform float uDeviationRange;', 'uniform vec3 uNoMatchColor;', 'uniform bool uShowDeviation;');
    fsFunctions.push(...glslDeviationRamp());
  }
  const vertexShader = [
    ...defines,
    'uniform mat4 modelViewMatrix;', 'uniform mat4 projectionMatrix;', 'uniform mat3 normalMatrix;',
    'in vec3 position;',
    f.normal ? 'in vec3 normal;' : '',
    'out vec3 vNormal;', 'out vec3 vViewPosition;',
    '#ifdef SECTION', 'out vec3 vModelPosition;', '#endif',
    ...vsDecl,
    'void main() {',
    '  vec4 mv = modelViewMatrix * vec4(position, 1.0);',
    '  vViewPosition = mv.xyz;',
    '#ifdef SECTION', '  vModelPosition = position;', '#endif',
    f.normal ? '  vNormal = normalize(normalMatrix * normal);' : '  vNormal = vec3(0.0);',
    ...vsBody.map((l) => `  ${l}`),
    '  gl_Position = projectionMatrix * mv;',
    '}',
  ].filter((l) => l !== '').join('\n');

  const luminance = (v) => `dot(${v}, vec3(0.2126, 0.7152, 0.0722))`;
  // the sky's irradiance (display units) replaces uAmbient x occlusion; AO darkens an unshadowed sky
  const skyLight = f.sky ? (f.sh || !f.ao ? 'vSky * uSiteScale' : 'vSky * uSiteScale * vAo') : null;
  const occlusion = f.sky ? luminance(skyLight) : f.sh ? 'vShIrradiance' : f.ao ? 'vAo' : '1.0';
  const fragmentShader = [
    'precision highp float;',
    'uniform vec3 uLightDirection;', // view space, towards the light
    'uniform float uLightIntensity;', 'uniform float uHeadLight;', 'uniform float uAmbient;',
    'uniform float uExposure;', 'uniform float uGamma;', 'uniform int uTerm;', 'uniform int uToneCurve;',
    f.ao ? 'uniform float uAoOnLights;' : '',
    'in vec3 vNormal;', 'in vec3 vViewPosition;',
    '#ifdef SECTION', 'in vec3 vModelPosition;', 'uniform vec4 uSectionPlane;', 'uniform vec3 uCapColor;', '#endif',
    ...fsDecl,
    'out vec4 fragColor;',
    ...kGlslLinearToSrgb,
    ...kGlslToneMap,
    ...fsFunctions,
    'void main() {',
    '#ifdef SECTION',
    '  if (dot(uSectionPlane.xyz, vModelPosition) + uSectionPlane.w > 0.0) discard;',
    '  if (!gl_FrontFacing) {',
    '    fragColor = vec4(uCapColor, 1.0);',
    '    return;',
    '  }',
    '#endif',
    f.normal
      ? '  vec3 n = normalize(vNormal);'
      : '  vec3 n = normalize(cross(dFdx(vViewPosition), dFdy(vViewPosition)));',
    '  if (!gl_FrontFacing) n = -n;',
    '  vec3 toEye = normalize(-vViewPosition);',
    '  float dynamicLight = uHeadLight * max(dot(n, toEye), 0.0) + uLightIntensity * max(dot(n, normalize(uLightDirection)), 0.0);',
    // the head-light comes from the eye, so it lights a crease seen head-on as brightly as a flat:
    // the baked AO darkens it by uAoOnLights (docs/look.md), or the form is lost next to it
    f.ao ? '  dynamicLight *= mix(1.0, vAo, uAoOnLights);' : '',
    f.sun ? '  vec3 sunLight = uSunLight * vSunLit * max(dot(n, normalize(uSunDirection)), 0.0);' : '  vec3 sunLight = vec3(0.0);',
    `  float occlusion = ${occlusion};`,
    f.sky ? `  vec3 staticLight = ${skyLight};` : '  float staticLight = uAmbient * occlusion;',
    f.color ? '  vec3 albedo = pow(vColor.rgb, vec3(2.2));' : '  vec3 albedo = vec3(0.8);', // colour is sRGB
    // no data: never shown as colour — the tint, or neutral grey with the tint off
    f.coverage ? '  if (vColor.a < 0.5 / 255.0) albedo = uShowNoData ? uNoDataTint : vec3(0.8);' : '',
    // the deviation map replaces the albedo (lit as the surface is); no match in its own colour
    f.deviation
      ? '  if (uShowDeviation) albedo = pow(vNoMatch > 0.5 ? uNoMatchColor : deviationRamp(vDeviation / uDeviationRange), vec3(2.2));'
      : '',
    '  vec3 rgb;',
    '  if (uTerm == 1) rgb = vec3(pow(occlusion, uGamma));', // shown as its value: grey level = occlusion
    '  else if (uTerm == 2) rgb = vec3(dynamicLight) + sunLight;',
    '  else if (uTerm == 3) rgb = albedo;',
    '  else rgb = albedo * (staticLight + dynamicLight + sunLight);',
    '  rgb = max(rgb * uExposure, 0.0);',
    // the tone curve (kToneCurves) shapes the full shading only; a term alone shows its values
    '  rgb = uTerm == 0 ? toneMap(rgb) : pow(rgb, vec3(1.0 / uGamma));',
    '  fragColor = vec4(rgb, 1.0);',
    '}',
  ].filter((l) => l !== '').join('\n');
  return { features: f, vertexShader, fragmentShader };
}

/** Real SH basis (orders 0..2, Sloan's ordering (l,m): 00, 1-1, 10, 11, 2-2, 2-1, 20, 21, 22) at unit direction d. */
export function shBasis(d, count) {
  const [x, y, z] = d;
  const all = [
    0.282095,
    0.488603 * y, 0.488603 * z, 0.488603 * x,
    1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1), 1.092548 * x * z, 0.546274 * (x * x - y * y),
  ];
  return all.slice(0, count);
}

/**
 * SH coefficients (radiance) of a lighting preset in world space, for transfer vectors t with
 * irradiance E = Σ t_i L_i (protocol/README.md "sh": a unit sky gives E = 2√π t_0).
 * 'overcast': radiance (1 + 2 cos θ)/3 about `up` (a CIE-like overcast sky, brightest at the
 * zenith); 'raking': a directional light of irradiance π from `direction` (L_i = π Y_i(d)),
 * which rotates at run time at no cost. The shader divides by π, so an open surface under a
 * unit sky shows 1 — the same range as AO.
 */
export function shLighting(preset, count, { direction = [0, 0, 1], up = [0, 1, 0] } = {}) {
  if (preset === 'raking') return shBasis(direction, count).map((v) => v * Math.PI);
  const out = new Array(count).fill(0);
  out[0] = (1 / 3) * 2 * Math.sqrt(Math.PI); // a · ∫Y00 dω
  if (count >= 4) {
    const b = (2 / 3) * 0.488603 * ((4 * Math.PI) / 3); // b · ∫cos θ · Y10 dω
    out[1] = b * up[1];
    out[2] = b * up[2];
    out[3] = b * up[0];
  }
  return out;
}

// Ramamoorthi & Hanrahan 2001: irradiance of the clamped cosine lobe, Â_l per coefficient j
const kZonalIrradiance = [Math.PI, (2 * Math.PI) / 3, (2 * Math.PI) / 3, (2 * Math.PI) / 3, Math.PI / 4, Math.PI / 4, Math.PI / 4, Math.PI / 4, Math.PI / 4];


/**
 * Sun irradiance (klx, white) the client assumes for a step whose index entry has no `sun` (an
 * index baked before sun radiance per step, protocol/README.md "sky"); the sky SH excludes it.
 */
export const kSunIrradianceKlx = 100;

/** The sun's angular radius (degrees; the 0.53° disc) and the radius the sky dome draws it with. */
export const kSunRadiusDeg = 0.265;
export const kSunDrawnRadiusDeg = 0.5;
const kSunSolidAngle = 2 * Math.PI * (1 - Math.cos((kSunRadiusDeg * Math.PI) / 180));

/** Linear-sRGB albedo of the ground the sky dome shows below the horizon (dry soil, ~0.2). */
export const kGroundAlbedo = [0.2, 0.17, 0.13];

/** Unshadowed irradiance [r,g,b] at unit normal `d` from 9 RGB SH radiance coefficients. */
export function skyIrradiance(sh, d) {
  const y = shBasis(d, 9);
  const e = [0, 0, 0];
  for (let j = 0; j < 9; ++j) for (let c = 0; c < 3; ++c) e[c] += kZonalIrradiance[j] * sh[j][c] * y[j];
  return e.map((v) => Math.max(0, v));
}

const luminanceOf = (rgb) => 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];

/**
 * The sun of clear-sky step `entry` (PatchIndex.sky.clear[i]): {irradiance: [r,g,b] klx facing the
 * sun, illuminance: klx}; the white kSunIrradianceKlx when the index predates per-step sun radiance.
 */
export function stepSun(entry) {
  if (entry?.sun) return { irradiance: entry.sun.irradiance.slice(), illuminance: entry.sun.illuminance };
  return { irradiance: [kSunIrradianceKlx, kSunIrradianceKlx, kSunIrradianceKlx], illuminance: kSunIrradianceKlx };
}

// the clear sky of step i, or null (no sun, or a sky without `clear`)
const clearStep = (sky, sun, i) => (sun && sky?.clear ? sky.clear[i] : null);

/**
 * The light a step puts on open horizontal ground as the display scale counts it (klx): the sky's
 * irradiance of +z plus the sun's illuminance facing it — what siteScale and auto exposure rest on.
 */
function stepKey(sky, sun, i) {
  const clear = clearStep(sky, sun, i);
  if (!clear) return luminanceOf(skyIrradiance(sky.overcast, [0, 0, 1]));
  return luminanceOf(skyIrradiance(clear.sh, [0, 0, 1])) + stepSun(clear).illuminance;
}

/** The display reference E_ref (klx): the brightest step's stepKey (1 when all are dark). */
function siteReference(sky, sun) {
  const steps = sun && sky.clear ? sun.steps : 1;
  let best = 0;
  for (let i = 0; i < steps; ++i) best = Math.max(best, stepKey(sky, sun, i));
  return best > 0 ? best : 1;
}

/**
 * What auto exposure meters at a step (klx): the irradiance averaged over all surface
 * orientations — the sky's (1/4) ∫ L dω = (√π / 2) L_00 plus the sun's E_sun / 4 (the mean of
 * max(n·s, 0) over the sphere). Unlike stepKey it weighs the sky as much as the sky is seen: a
 * low sun lights few faces, and the dawn sky is bright against them.
 */
function meterKey(sky, sun, i) {
  const clear = clearStep(sky, sun, i);
  const l00 = luminanceOf((clear ? clear.sh : sky.overcast)[0]);
  return (Math.sqrt(Math.PI) / 2) * l00 + (clear ? stepSun(clear).illuminance / 4 : 0);
}

/** Auto exposure's range (stops) and its smoothing over the day (Gaussian in time, minutes). */
export const kAutoExposureStops = [-4, 8];
export const kAutoExposureSigmaMinutes = 10;

/**
 * Automatic exposure per step of a site (PatchIndex.sky / .sun) as a factor on top of the EV,
 * before the viewer has metered a frame (Viewer.js meterExposure_, which then takes over) or where
 * it cannot: max_k meterKey_k / meterKey_i, so the day's light level is taken out (its colour
 * and the shadows stay), smoothed in log2
 * over time (Gaussian, σ = kAutoExposureSigmaMinutes, of the steps' local minutes) so a
 * time-lapse does not pump, and clamped to kAutoExposureStops. null without a clear sky per step.
 */
export function autoExposures({ sky, sun }) {
  if (!sky || !sun || !sky.clear) return null;
  const keys = Array.from({ length: sun.steps }, (_, i) => meterKey(sky, sun, i));
  const reference = Math.max(...keys);
  const [lo, hi] = kAutoExposureStops;
  const stops = [];
  for (let i = 0; i < sun.steps; ++i) {
    const key = keys[i];
    stops.push(key > 0 ? Math.min(hi, Math.max(lo, Math.log2(reference / key))) : hi);
  }
  const minutes = sun.minutes;
  if (!minutes) return stops.map((s) => 2 ** s); // without local minutes the spacing is unknown: unsmoothed
  return stops.map((_, i) => {
    let sum = 0;
    let weight = 0;
    for (let k = 0; k < stops.length; ++k) {
      const dt = minutes[k] - minutes[i];
      if (Math.abs(dt) > 3 * kAutoExposureSigmaMinutes) continue;
      const w = Math.exp(-0.5 * (dt / kAutoExposureSigmaMinutes) ** 2);
      sum += w * stops[k];
      weight += w;
    }
    return 2 ** (sum / weight);
  });
}

/**
 * Uniform values of a site variant at time step `step` (PatchIndex.sky / .sun, featuresOf).
 * Returns {sky: [[r,g,b], ...] for uSky, siteScale, sunLight: [r,g,b], sunDirection (model
 * frame) | null, word, bit, time, and for the sky dome (SkyDome.js) skyRadiance: 9 [r,g,b]
 * (display units), sunDisc: [r,g,b] (the disc's display radiance, 0 without a sun above the
 * horizon), ground: [r,g,b] (display radiance of kGroundAlbedo ground)}.
 * Display units: a horizontal open surface at the brightest step of the day (sky + sun facing
 * it) shows its albedo, so E_ref = max_i (E_sky,i(+z) + E_sun,i), siteScale = π / E_ref, a
 * radiance L shows as L · siteScale and sunLight = E_sun,i(rgb) / E_ref (the step's colour and
 * strength, protocol/README.md "sky" `sun`); without a sky the sun is a white light of 0.8
 * beside uAmbient.
 */
export function siteLighting({ sky, sun }, features, step = 0) {
  const out = { sky: null, siteScale: 1, sunLight: [0.8, 0.8, 0.8], sunDirection: null, word: 0, bit: 0, time: '', skyRadiance: null, sunDisc: [0, 0, 0], ground: [0, 0, 0] };
  let i = 0;
  if (sun) {
    i = Math.min(sun.steps - 1, Math.max(0, Math.round(step)));
    out.word = i >> 4;
    out.bit = i & 15;
    out.sunDirection = sun.directions[i].slice();
    out.time = sun.times[i] ?? '';
  }
  if (sky) {
    const clear = clearStep(sky, sun, i);
    const radiance = clear ? clear.sh : sky.overcast;
    const reference = siteReference(sky, sun);
    out.siteScale = Math.PI / reference;
    const sunE = clear ? stepSun(clear).irradiance : [0, 0, 0];
    out.sunLight = sunE.map((v) => v / reference);
    const count = features.sh || 9;
    // with a transfer attribute uSky = L_j (vSky = scale/π Σ q_j L_j = E/π); without, L_j Â_l / π
    out.sky = radiance.slice(0, count).map((c, j) => (features.sh ? c.slice() : c.map((v) => (v * kZonalIrradiance[j]) / Math.PI)));
    out.skyRadiance = radiance.map((c) => c.map((v) => v * out.siteScale));
    const up = out.sunDirection ? out.sunDirection[2] : -1;
    if (clear && up > -Math.sin((kSunDrawnRadiusDeg * Math.PI) / 180)) out.sunDisc = sunE.map((v) => (v / kSunSolidAngle) * out.siteScale);
    const ground = skyIrradiance(radiance, [0, 0, 1]).map((e, c) => e + sunE[c] * Math.max(0, up));
    out.ground = ground.map((e, c) => ((kGroundAlbedo[c] * e) / Math.PI) * out.siteScale);
  }
  return out;
}
