// The sky behind a site (issue 18 item 2): one full-screen triangle drawn before the model, no
// depth test or write, whose fragment shader looks up the view ray's direction in the step's sky —
// the radiance rebuilt from its 9 SH coefficients (protocol/README.md "sky"), the ground's
// radiance below the horizon (or black with the ground off), and the sun disc at the step's
// direction — through the model's own exposure and tone curve (kGlslToneMap), so the background
// and the shading are one picture. Uniform values come from siteLighting (ShaderVariant.js).
import * as THREE from 'three';
import { kGlslLinearToSrgb, kGlslToneMap, kSunDrawnRadiusDeg } from './ShaderVariant.js';

// Y_j(d), j = 0..8, in Sloan's order (ShaderVariant.js shBasis)
const kBasis = [
  '0.282095', '0.488603 * d.y', '0.488603 * d.z', '0.488603 * d.x',
  '1.092548 * d.x * d.y', '1.092548 * d.y * d.z', '0.315392 * (3.0 * d.z * d.z - 1.0)', '1.092548 * d.x * d.z', '0.546274 * (d.x * d.x - d.y * d.y)',
];

/** Half-width (in d.z, ~0.2°) of the blend from the ground to the sky at the horizon. */
export const kHorizonBlend = 0.004;

export const skyDomeVertexShader = [
  'uniform mat4 uInverseProjection;', // the camera's projectionMatrixInverse
  'uniform mat4 uCameraToWorld;', // the camera's matrixWorld (the model frame: the model is not moved)
  'in vec3 position;',
  'out vec3 vDirection;',
  'void main() {',
  // the ray through this clip-space point, from its near to its far point: linear in x, y for a
  // perspective and an orthographic camera alike, so interpolating it is exact
  '  vec4 nearPoint = uInverseProjection * vec4(position.xy, -1.0, 1.0);',
  '  vec4 farPoint = uInverseProjection * vec4(position.xy, 1.0, 1.0);',
  '  vDirection = mat3(uCameraToWorld) * (farPoint.xyz / farPoint.w - nearPoint.xyz / nearPoint.w);',
  '  gl_Position = vec4(position.xy, 1.0, 1.0);',
  '}',
].join('\n');

export const skyDomeFragmentShader = [
  'precision highp float;',
  'uniform float uExposure;', 'uniform float uGamma;', 'uniform int uToneCurve;',
  'uniform vec3 uSkyRadiance[9];', // L_j x siteScale (display units)
  'uniform vec3 uGround;', 'uniform bool uShowGround;',
  'uniform vec3 uSunDisc;', // the disc's display radiance (0: no sun)
  'uniform vec3 uSunDirection;', // model frame, unit, towards the sun
  'uniform float uSunSin;', // sin of the drawn disc's angular radius
  'in vec3 vDirection;',
  'out vec4 fragColor;',
  ...kGlslLinearToSrgb,
  ...kGlslToneMap,
  'void main() {',
  '  vec3 d = normalize(vDirection);',
  `  vec3 sky = max(vec3(0.0), ${kBasis.map((y, j) => `uSkyRadiance[${j}] * ${y}`).join(' + ')});`,
  `  float above = smoothstep(${-kHorizonBlend.toFixed(4)}, ${kHorizonBlend.toFixed(4)}, d.z);`,
  '  vec3 radiance = mix(uShowGround ? uGround : vec3(0.0), sky, above);',
  '  vec3 rgb = toneMap(max(radiance * uExposure, 0.0));',
  // the sun disc: its radiance is ~10^5 x the sky's, so any curve clips it; it is drawn with its
  // hue kept (the brightest channel at the curve's white), antialiased over a pixel's width
  '  vec3 sun = uSunDisc * uExposure;',
  '  float peak = max(sun.r, max(sun.g, sun.b));',
  '  if (peak > 0.0 && dot(d, uSunDirection) > 0.0) {',
  '    float s = length(cross(d, uSunDirection));',
  '    float edge = max(fwidth(s), 1e-5);',
  '    float disc = (1.0 - smoothstep(uSunSin - edge, uSunSin + edge, s)) * above;',
  '    vec3 colour = linearToSrgb(pow(sun / peak, vec3(2.2 / uGamma))) * min(toneMap(vec3(peak)).r, 1.0);',
  '    rgb = mix(rgb, colour, disc);',
  '  }',
  '  fragColor = vec4(rgb, 1.0);',
  '}',
].join('\n');

export class SkyDome {
  /** `shared`: the model's uniforms whose objects the dome shares (uExposure, uGamma, uToneCurve). */
  constructor(shared) {
    this.uniforms = {
      uExposure: shared.uExposure,
      uGamma: shared.uGamma,
      uToneCurve: shared.uToneCurve,
      uInverseProjection: { value: new THREE.Matrix4() },
      uCameraToWorld: { value: new THREE.Matrix4() },
      uSkyRadiance: { value: Array.from({ length: 9 }, () => new THREE.Vector3()) },
      uGround: { value: new THREE.Vector3() },
      uShowGround: { value: true },
      uSunDisc: { value: new THREE.Vector3() },
      uSunDirection: { value: new THREE.Vector3(0, 0, 1) },
      uSunSin: { value: Math.sin((kSunDrawnRadiusDeg * Math.PI) / 180) },
    };
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array([-1, -1, 0, 3, -1, 0, -1, 3, 0]), 3));
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: skyDomeVertexShader,
      fragmentShader: skyDomeFragmentShader,
      uniforms: this.uniforms,
      depthTest: false,
      depthWrite: false,
    });
    this.mesh = new THREE.Mesh(geometry, this.material);
    this.mesh.frustumCulled = false;
    this.mesh.renderOrder = -1; // before the model's opaque meshes
    this.mesh.userData.skyDome = true;
    // the camera of the draw (the main view's, perspective or orthographic)
    this.mesh.onBeforeRender = (renderer, scene, camera) => {
      this.uniforms.uInverseProjection.value.copy(camera.projectionMatrixInverse);
      this.uniforms.uCameraToWorld.value.copy(camera.matrixWorld);
    };
  }

  /** Sets the step's sky from siteLighting's result and the model-frame sun direction (or null). */
  setLighting(lighting) {
    const u = this.uniforms;
    lighting.skyRadiance.forEach((c, j) => u.uSkyRadiance.value[j].set(c[0], c[1], c[2]));
    u.uGround.value.set(...lighting.ground);
    u.uSunDisc.value.set(...lighting.sunDisc);
    if (lighting.sunDirection) u.uSunDirection.value.set(...lighting.sunDirection).normalize();
  }

  dispose() {
    this.mesh.geometry.dispose();
    this.material.dispose();
  }
}
