// GLSL (WebGL2 / GLSL ES 3.00, as three.js ShaderMaterial with glslVersion GLSL3) for exactly the
// attributes a model has: positions and normals always; per-vertex colour with its coverage,
// ambient occlusion and SH transfer only when the index lists them — no attribute, no code.
// Pure string building, so the Node tests check what each variant contains.
//
// Shading (thesis ch. 6.2 hybrid for objects): a static diffuse field (ambient x AO, or the SH
// relighting of the environment with the per-vertex transfer) plus a dynamic head-light and a
// movable light. `uTerm` selects what is shown: 0 everything, 1 the occlusion term alone (AO or
// SH irradiance), 2 the dynamic lights alone, 3 the albedo (colour) alone.

/** Which optional features a model's attribute list enables. */
export function featuresOf(attributes) {
  const byName = new Map(attributes.map((a) => [a.name, a]));
  const color = byName.get('color');
  const sh = byName.get('sh');
  return {
    normal: byName.has('normal'),
    color: Boolean(color),
    // coverage travels in the colour's fourth byte (protocol/README.md "color": 0 = no data,
    // 1..254 photos, 255 scanner) or as its own attribute; "srgb+alpha" (scan colours) has none
    coverage: Boolean(color && color.components === 4 && color.encoding !== 'srgb+alpha') || byName.has('coverage'),
    coverageAttribute: byName.has('coverage'),
    ao: byName.has('ao'),
    sh: sh ? sh.components : 0,
  };
}

/** Names and sizes of the vertex attributes the shader declares for SH (split into vec4s). */
export function shAttributeSlices(components) {
  const slices = [];
  for (let start = 0; start < components; start += 4) slices.push({ name: `sh${slices.length}`, start, size: Math.min(4, components - start) });
  return slices;
}

const glslType = (n) => (n === 1 ? 'float' : `vec${n}`);

export function buildShaderVariant(attributes) {
  const f = featuresOf(attributes);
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
    vsDecl.push(`uniform float uShLight[${f.sh}];`, 'uniform float uShScale;', 'out float vShIrradiance;');
    const terms = [];
    for (const s of slices) {
      for (let i = 0; i < s.size; ++i) {
        const c = s.size === 1 ? s.name : `${s.name}[${i}]`;
        terms.push(`${c} * uShLight[${s.start + i}]`);
      }
    }
    vsBody.push(`vShIrradiance = max(0.0, uShScale * (${terms.join(' + ')}));`);
    fsDecl.push('in float vShIrradiance;');
  }
  const vertexShader = [
    ...defines,
    'uniform mat4 modelViewMatrix;', 'uniform mat4 projectionMatrix;', 'uniform mat3 normalMatrix;',
    'in vec3 position;',
    f.normal ? 'in vec3 normal;' : '',
    'out vec3 vNormal;', 'out vec3 vViewPosition;',
    ...vsDecl,
    'void main() {',
    '  vec4 mv = modelViewMatrix * vec4(position, 1.0);',
    '  vViewPosition = mv.xyz;',
    f.normal ? '  vNormal = normalize(normalMatrix * normal);' : '  vNormal = vec3(0.0);',
    ...vsBody.map((l) => `  ${l}`),
    '  gl_Position = projectionMatrix * mv;',
    '}',
  ].filter((l) => l !== '').join('\n');

  const occlusion = f.sh ? 'vShIrradiance' : f.ao ? 'vAo' : '1.0';
  const fragmentShader = [
    'precision highp float;',
    'uniform vec3 uLightDirection;', // view space, towards the light
    'uniform float uLightIntensity;', 'uniform float uHeadLight;', 'uniform float uAmbient;',
    'uniform float uExposure;', 'uniform float uGamma;', 'uniform int uTerm;',
    'in vec3 vNormal;', 'in vec3 vViewPosition;',
    ...fsDecl,
    'out vec4 fragColor;',
    'void main() {',
    f.normal
      ? '  vec3 n = normalize(vNormal);'
      : '  vec3 n = normalize(cross(dFdx(vViewPosition), dFdy(vViewPosition)));',
    '  if (!gl_FrontFacing) n = -n;',
    '  vec3 toEye = normalize(-vViewPosition);',
    '  float dynamicLight = uHeadLight * max(dot(n, toEye), 0.0) + uLightIntensity * max(dot(n, normalize(uLightDirection)), 0.0);',
    `  float occlusion = ${occlusion};`,
    '  float staticLight = uAmbient * occlusion;',
    f.color ? '  vec3 albedo = pow(vColor.rgb, vec3(2.2));' : '  vec3 albedo = vec3(0.8);', // colour is sRGB
    // no data: never shown as colour — the tint, or neutral grey with the tint off
    f.coverage ? '  if (vColor.a < 0.5 / 255.0) albedo = uShowNoData ? uNoDataTint : vec3(0.8);' : '',
    '  vec3 rgb;',
    '  if (uTerm == 1) rgb = vec3(pow(occlusion, uGamma));', // shown as its value: grey level = occlusion
    '  else if (uTerm == 2) rgb = vec3(dynamicLight);',
    '  else if (uTerm == 3) rgb = albedo;',
    '  else rgb = albedo * (staticLight + dynamicLight);',
    '  rgb = pow(max(rgb * uExposure, 0.0), vec3(1.0 / uGamma));',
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
