// Draws the resident nodes of a StreamingModel with three.js: one BufferGeometry per node (its
// patches' vertices concatenated), and per frame the geometry groups set to the node's drawn
// patches, so a node draws only the patches whose child is not selected. The shader is built
// from the attributes the index declares (ShaderVariant.js).
import * as THREE from 'three';
import { autoExposures, buildShaderVariant, kNoMatchColor, kToneCurves, shAttributeSlices, shLighting, siteLighting, sunAttributeSlices } from './ShaderVariant.js';
import { SkyDome } from './SkyDome.js';

const kMeasuredChunks = 4096;

/**
 * The look of an object variant as a new user opens it (docs/look.md: chosen from before/after
 * renders of igea baked with AO + SH occlusion, tests/bench/look_bench.mjs): the static light
 * (ambient x occlusion) carries the form, the head-light and the movable light only model it,
 * both darkened by the baked AO, through the ACES filmic curve and sRGB. `ambient` is for an
 * AO variant; with SH transfer the overcast sky's irradiance of a surface facing the viewer is
 * about a third of an open surface's AO, so the SH variant's weight is `shAmbient`.
 * `kLegacyLook` is the look before issue 15 item 7, kept so the measurement renders both.
 */
export const kDefaultLook = Object.freeze({ exposure: 0.8, ambient: 0.4, shAmbient: 1.2, headLight: 0.15, light: 0.15, toneCurve: 'aces', aoOnLights: 1 });
export const kLegacyLook = Object.freeze({ exposure: 1.0, ambient: 0.35, headLight: 0.45, light: 0.3, toneCurve: 'clip', aoOnLights: 0 });
/**
 * A site with a sky (issue 18, docs/look.md "Sites"): its light is calibrated (siteLighting: open
 * ground at the brightest step shows its albedo) and the sky is the fill, so no head-light and no
 * movable light (they would brighten a dim dawn with white), EV 0 (auto exposure on top of it
 * where the index has a sky per step), the ACES curve the sky dome shares.
 */
export const kSiteLook = Object.freeze({ exposure: 1.0, ambient: 0.35, headLight: 0, light: 0, toneCurve: 'aces', aoOnLights: 0 });

/** The look a variant with `features` (featuresOf) opens with, as setLook's argument. */
export function defaultLookOf(features) {
  const { shAmbient, ...look } = kDefaultLook;
  if (features.sky) return { ...kSiteLook };
  // a sun without a sky: the sun is the light, the head-light only fills, the movable light off
  if (features.sun) return { ...kLegacyLook, headLight: 0.1, light: 0 };
  return features.sh ? { ...look, ambient: shAmbient } : look;
}

export class ModelRenderer {
  constructor(index, decoderPool) {
    this.index = index;
    this.pool = decoderPool;
    this.group = new THREE.Group();
    this.meshes_ = new Map();
    this.measuredChunks_ = 0;  // chunks whose decode-result/upload went on the performance timeline
    const variant = buildShaderVariant(index.attributes, { sky: index.sky ?? null });
    this.features = variant.features;
    this.encodings_ = new Map(index.attributes.map((a) => [a.name, a]));
    const ao = this.encodings_.get('ao');
    const sh = this.encodings_.get('sh');
    this.uniforms = {
      uLightDirection: { value: new THREE.Vector3(0.5, 0.5, 0.7).normalize() },
      uLightIntensity: { value: 0 },
      uHeadLight: { value: 0 },
      uAmbient: { value: 0 },
      uExposure: { value: 1 },
      uGamma: { value: 2.2 },
      uTerm: { value: 0 },
      uToneCurve: { value: 0 },
      uAoOnLights: { value: 0 },
      // the section plane (setSection; its code is compiled in only while one is on)
      uSectionPlane: { value: new THREE.Vector4(0, 0, 0, 0) },
      uCapColor: { value: new THREE.Color(0.78, 0.36, 0.2) },
    };
    if (this.features.coverage) {
      this.uniforms.uNoDataTint = { value: new THREE.Color(1.0, 0.0, 0.85) };
      this.uniforms.uShowNoData = { value: true };
    }
    // exposure = 2^EV (the user's, setLook / setExposureEv) x the step's auto exposure when on
    this.userExposure_ = 1;
    /** Per step auto exposure factors (autoExposures) of a site with a sky per step, else null. */
    this.autoExposures = autoExposures({ sky: index.sky ?? null, sun: index.sun ?? null });
    this.autoExposure = this.autoExposures !== null; // on by default for sites
    /** The auto exposure the viewer metered on its frames (null: none yet, the table's). */
    this.meteredExposure = null;
    this.setLook(defaultLookOf(this.features));
    if (this.features.ao) this.uniforms.uAoScale = { value: ao.scale ?? 1 };
    if (this.features.deviation) {
      const deviation = this.encodings_.get('deviation');
      this.uniforms.uDeviationScale = { value: deviation.scale };
      // the ramp spans ±maxDistance unless the viewer narrows it (DeviationLegend)
      this.uniforms.uDeviationRange = { value: deviation.maxDistance };
      this.uniforms.uNoMatchColor = { value: new THREE.Color(...kNoMatchColor) };
      this.uniforms.uShowDeviation = { value: true };
    }
    if (this.features.sh) {
      if (!this.features.sky) this.uniforms.uShLight = { value: shLighting('overcast', this.features.sh, { up: index.up ?? [0, 1, 0] }) };
      this.uniforms.uShScale = { value: (sh.scale ?? 1) / Math.PI };
    }
    if (this.features.sun || this.features.sky) {
      if (this.features.sun) {
        this.uniforms.uSunWord = { value: 0 };
        this.uniforms.uSunBit = { value: 0 };
        this.uniforms.uSunDirection = { value: new THREE.Vector3(0, 0, 1) };
        this.uniforms.uSunLight = { value: new THREE.Vector3(0.8, 0.8, 0.8) };
      }
      if (this.features.sky) {
        this.uniforms.uSky = { value: Array.from({ length: this.features.sh || 9 }, () => new THREE.Vector3()) };
        this.uniforms.uSiteScale = { value: 1 };
        /** The step's sky behind the model (SkyDome.js), in `group`, drawn first. */
        this.skyDome = new SkyDome(this.uniforms);
        this.group.add(this.skyDome.mesh);
      }
      /** Model-frame direction towards the sun at the current step (null: no sun). */
      this.sunDirection = null;
      this.setSunStep(index.sun ? defaultSunStep(index.sun) : 0);
    }
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: variant.vertexShader,
      fragmentShader: variant.fragmentShader,
      uniforms: this.uniforms,
      side: THREE.DoubleSide,
    });
    this.variant = variant;
  }

  /**
   * Sets the look: any of {exposure, ambient, headLight, light, toneCurve ('clip'|'aces'|'reinhard'),
   * aoOnLights} (kDefaultLook's members); the rest stay. Returns the look now in effect.
   */
  setLook(look = {}) {
    const u = this.uniforms;
    if (look.toneCurve !== undefined) {
      if (!(look.toneCurve in kToneCurves)) throw new Error(`toneCurve: ${look.toneCurve} is none of ${Object.keys(kToneCurves).join(', ')}`);
      u.uToneCurve.value = kToneCurves[look.toneCurve];
    }
    const numbers = { ambient: 'uAmbient', headLight: 'uHeadLight', light: 'uLightIntensity', aoOnLights: 'uAoOnLights' };
    for (const [key, name] of Object.entries(numbers)) if (Number.isFinite(look[key])) u[name].value = look[key];
    if (Number.isFinite(look.exposure) && look.exposure > 0) {
      this.userExposure_ = look.exposure;
      this.applyExposure_();
    }
    return this.look();
  }

  /**
   * The look in effect (setLook's members). `exposure` is the user's (2^EV), without the auto
   * exposure of the step (exposure() gives the product the shader uses).
   */
  look() {
    const u = this.uniforms;
    return {
      exposure: this.userExposure_, ambient: u.uAmbient.value, headLight: u.uHeadLight.value, light: u.uLightIntensity.value,
      toneCurve: Object.keys(kToneCurves).find((k) => kToneCurves[k] === u.uToneCurve.value), aoOnLights: u.uAoOnLights.value,
    };
  }

  /** The user's exposure in stops (EV: exposure = 2^EV). */
  exposureEv() {
    return Math.log2(this.userExposure_);
  }

  /** Sets the user's exposure in stops; returns the exposure the shader now uses. */
  setExposureEv(ev) {
    if (!Number.isFinite(ev)) throw new Error(`exposure: EV ${ev} is not a finite number`);
    this.userExposure_ = 2 ** ev;
    return this.applyExposure_();
  }

  /** Turns the per-step auto exposure on or off (a model without a sky per step has none). */
  setAutoExposure(on) {
    this.autoExposure = Boolean(on) && this.autoExposures !== null;
    return this.applyExposure_();
  }

  /** The exposure factor the shader uses: 2^EV x the step's auto exposure when on. */
  exposure() {
    return this.uniforms.uExposure.value;
  }

  applyExposure_() {
    // the frame's metering (Viewer.js) when it has one, else the step's table
    const auto = this.autoExposure && this.autoExposures ? this.meteredExposure ?? this.autoExposures[this.sunStep ?? 0] : 1;
    this.uniforms.uExposure.value = this.userExposure_ * auto;
    return this.uniforms.uExposure.value;
  }

  /**
   * Compiles the shader variant now (a CPU renderer spends ~100 ms on it), using a one-vertex
   * stand-in geometry with the model's attributes, so the first chunk is drawn as it lands.
   */
  precompile(renderer, camera) {
    const geometry = new THREE.BufferGeometry();
    for (const a of this.index.attributes) {
      if (a.name === 'sh') {
        for (const s of shAttributeSlices(a.components)) geometry.setAttribute(s.name, new THREE.BufferAttribute(new Float32Array(s.size), s.size));
      } else if (a.name === 'sunmask') {
        for (const s of sunAttributeSlices(a.components)) {
          const words = new THREE.BufferAttribute(new Uint16Array(s.size), s.size);
          words.gpuType = THREE.IntType;
          geometry.setAttribute(s.name, words);
        }
      } else if (/^sunmask\d$/.test(a.name)) {
        continue;
      } else {
        geometry.setAttribute(a.name, new THREE.BufferAttribute(new Float32Array(a.components), a.components));
      }
    }
    const scene = new THREE.Scene();
    scene.add(new THREE.Mesh(geometry, this.material));
    if (this.skyDome) scene.add(this.skyDome.mesh.clone());
    renderer.compile(scene, camera);
    geometry.dispose();
  }

  /**
   * Makes three.js upload each new node's buffers as it lands (`renderer`, `camera`: the main
   * view's), instead of inside the next frame's draw: the upload is then timed on its own.
   */
  setUploader(renderer, camera) {
    this.uploader_ = { renderer, camera };
  }

  /**
   * StreamingModel.decodeChunk: Draco in the worker pool (or `decoded`, a promise of a result the
   * head start already has), then a GPU geometry. The main-thread part — building the geometry
   * from the transferred arrays, and the buffer upload — is on the performance timeline as
   * measures `patina:decode-result` and `patina:upload` (detail: node id), each a few ms: the
   * decoding itself is in a worker.
   */
  async decodeChunk(node, buffer, decoded = null) {
    const result = await (decoded ?? this.pool.decode(node, buffer, this.index.attributes));
    const started = performance.now();
    const geometry = this.buildGeometry_(result);
    geometry.boundingSphere = new THREE.Sphere(new THREE.Vector3(...node.sphere), node.sphere[3]);
    const mesh = new THREE.Mesh(geometry, [this.material]);
    mesh.frustumCulled = false; // the cut culls by node sphere
    mesh.visible = false;
    mesh.userData.nodeId = node.id;
    mesh.userData.patchRanges = result.patchRanges;
    mesh.userData.drawnKey = '';
    this.group.add(mesh);
    this.meshes_.set(node.id, mesh);
    let gpuBytes = result.indices.byteLength;
    for (const a of Object.values(geometry.attributes)) gpuBytes += a.array.byteLength;
    // the timeline keeps every entry: measure the first kMeasuredChunks chunks, not a whole session
    const measured = ++this.measuredChunks_ <= kMeasuredChunks;
    if (measured) performance.measure('patina:decode-result', { start: started, detail: node.id });
    if (this.uploader_) this.upload_(mesh, node, measured);
    return { value: mesh, gpuBytes };
  }

  // A draw of zero indices makes three.js create the node's vertex buffers, index buffer and
  // vertex array now (WebGLObjects.update + WebGLBindingStates.setup) and rasterize nothing.
  upload_(mesh, node, measured) {
    const started = performance.now();
    const { renderer, camera } = this.uploader_;
    const geometry = mesh.geometry;
    const groups = geometry.groups;
    geometry.groups = [{ start: 0, count: 0, materialIndex: 0 }];
    mesh.visible = true;
    const parent = mesh.parent;
    this.uploadScene_ ??= new THREE.Scene();
    this.uploadScene_.add(mesh);
    renderer.render(this.uploadScene_, camera);
    this.uploadScene_.remove(mesh);
    parent?.add(mesh);
    mesh.visible = false;
    geometry.groups = groups;
    if (measured) performance.measure('patina:upload', { start: started, detail: node.id });
  }

  buildGeometry_(decoded) {
    const geometry = new THREE.BufferGeometry();
    geometry.setIndex(new THREE.BufferAttribute(decoded.indices, 1));
    for (const [name, { data, components }] of Object.entries(decoded.arrays)) {
      const encoding = this.encodings_.get(name);
      if (name === 'sunmask') {
        // integer attributes (vertexAttribIPointer): the shader reads the bits as uvec4 words
        const n = decoded.vertexCount;
        for (const s of sunAttributeSlices(components)) {
          const part = new Uint16Array(n * s.size);
          for (let v = 0; v < n; ++v) for (let i = 0; i < s.size; ++i) part[v * s.size + i] = data[v * components + s.start + i];
          const words = new THREE.BufferAttribute(part, s.size);
          words.gpuType = THREE.IntType;
          geometry.setAttribute(s.name, words);
        }
        continue;
      }
      if (/^sunmask\d$/.test(name)) continue; // steps past 256: not shaded (PatchIndex.sun)
      if (name === 'sh') {
        const n = decoded.vertexCount;
        for (const s of shAttributeSlices(components)) {
          const part = new data.constructor(n * s.size);
          for (let v = 0; v < n; ++v) for (let i = 0; i < s.size; ++i) part[v * s.size + i] = data[v * components + s.start + i];
          geometry.setAttribute(s.name, new THREE.BufferAttribute(part, s.size, encoding.scale === undefined));
        }
        continue;
      }
      // integer attributes without an explicit scale are unorm/snorm; with a scale, raw values
      const normalized = !(data instanceof Float32Array) && encoding.scale === undefined;
      geometry.setAttribute(name, new THREE.BufferAttribute(data, components, normalized));
    }
    return geometry;
  }

  /** StreamingModel.releaseChunk */
  releaseChunk(node, mesh) {
    this.group.remove(mesh);
    mesh.geometry.dispose();
    this.meshes_.delete(node.id);
  }

  /**
   * The section plane: `equation` [a,b,c,d] removes a*x+b*y+c*z+d > 0 (model frame); null: none.
   */
  setSection(equation) {
    if (equation) this.uniforms.uSectionPlane.value.set(...equation);
    const on = equation !== null;
    if (on === Boolean(this.material.defines?.SECTION)) return;
    // a shader that may discard loses early depth testing: the variant has it only while needed
    this.material.defines = on ? { SECTION: 1 } : {};
    this.material.needsUpdate = true;
  }

  /**
   * Shows the cut: selected, in-frustum nodes with groups = their drawn patches, less the patches
   * whose region (the child's sphere; a sink patch's: its node's) a section plane removes whole.
   */
  applyCut(cut, view) {
    for (const [id, mesh] of this.meshes_) {
      let drawn = cut.drawnPatches.get(id);
      const node = this.index.node(id);
      mesh.visible = Boolean(drawn && drawn.length > 0 && view.intersectsSphere(node.sphere));
      if (!mesh.visible) continue;
      if (view.clipPlanes?.length) {
        drawn = drawn.filter((k) => {
          const child = node.patches[k].child;
          return view.keepsSphere(child === null ? node.sphere : this.index.node(child).sphere);
        });
        mesh.visible = drawn.length > 0;
        if (!mesh.visible) continue;
      }
      const key = drawn.join(',');
      if (key === mesh.userData.drawnKey) continue;
      mesh.userData.drawnKey = key;
      const ranges = mesh.userData.patchRanges;
      const geometry = mesh.geometry;
      geometry.clearGroups();
      // merge adjacent patches into one draw call
      let start = -1;
      let end = -1;
      for (const k of drawn) {
        const r = ranges[k];
        if (r.start === end) end = r.start + r.count;
        else {
          if (start >= 0) geometry.addGroup(start, end - start, 0);
          start = r.start;
          end = r.start + r.count;
        }
      }
      if (start >= 0) geometry.addGroup(start, end - start, 0);
    }
  }

  mesh(id) {
    return this.meshes_.get(id);
  }

  /**
   * The deviation (model units) at a three.js intersection with one of this renderer's meshes:
   * the face's values interpolated at the hit; 'noMatch' when the nearest corner has no match;
   * null without a deviation attribute or face.
   */
  deviationAt(hit) {
    const attribute = hit?.object?.geometry?.getAttribute('deviation');
    if (!this.features.deviation || !attribute || !hit.face) return null;
    const { noMatch = -32768, scale } = this.encodings_.get('deviation');
    const corners = [hit.face.a, hit.face.b, hit.face.c];
    const position = hit.object.geometry.getAttribute('position');
    const local = hit.object.worldToLocal(hit.point.clone());
    const points = corners.map((i) => new THREE.Vector3().fromBufferAttribute(position, i));
    const weights = new THREE.Vector3();
    THREE.Triangle.getBarycoord(local, points[0], points[1], points[2], weights);
    const w = weights.toArray();
    const nearest = w.indexOf(Math.max(...w));
    const q = corners.map((i) => attribute.getX(i));
    if (q[nearest] === noMatch) return 'noMatch';
    let sum = 0;
    let total = 0;
    for (let k = 0; k < 3; ++k) {
      if (q[k] === noMatch) continue;
      sum += w[k] * q[k] * scale;
      total += w[k];
    }
    return total > 0 ? sum / total : 'noMatch';
  }

  visibleMeshes() {
    return [...this.meshes_.values()].filter((m) => m.visible);
  }

  /**
   * Sets the time step of a site (sunmask bit, sun direction, the clear sky of that step); with a
   * sky and no sun, the overcast sky. Returns the step's local time (schedule.times) or ''.
   */
  setSunStep(step) {
    const lighting = siteLighting({ sky: this.index.sky ?? null, sun: this.index.sun ?? null }, this.features, step);
    if (this.features.sun) {
      this.sunStep = lighting.word * 16 + lighting.bit;
      this.uniforms.uSunWord.value = lighting.word;
      this.uniforms.uSunBit.value = lighting.bit;
      this.uniforms.uSunLight.value.set(...lighting.sunLight);
      this.sunDirection = new THREE.Vector3(...lighting.sunDirection);
    }
    if (this.features.sky) {
      lighting.sky.forEach((c, j) => this.uniforms.uSky.value[j].set(c[0], c[1], c[2]));
      this.uniforms.uSiteScale.value = lighting.siteScale;
      this.skyDome.setLighting(lighting);
    }
    /** What siteLighting gave for the step (the sky dome's values among them). */
    this.lighting = lighting;
    this.applyExposure_();
    return lighting.time;
  }

  /**
   * Per frame: the sun's direction in view space (`camera`: the main view's THREE camera); the sky
   * dome is drawn with the full shading only (a term alone keeps the flat background).
   */
  updateSun(camera) {
    if (this.skyDome) this.skyDome.mesh.visible = this.uniforms.uTerm.value === 0 && this.showSky !== false;
    if (!this.sunDirection) return;
    this.uniforms.uSunDirection.value.copy(this.sunDirection).transformDirection(camera.matrixWorldInverse);
  }

  /** Sets the SH environment: 'overcast' or 'raking' from a world-space direction. */
  setShLighting(preset, direction) {
    if (!this.features.sh || this.features.sky) return;
    // the overcast sky is brightest towards the model's up (PatchIndex.up: the scene's or the format's)
    this.uniforms.uShLight.value = shLighting(preset, this.features.sh, { direction, up: this.index.up ?? [0, 1, 0] });
  }
}

/** The step at the highest sun (solar noon) when the schedule gives elevations, else the middle one. */
export function defaultSunStep(sun) {
  if (sun.elevationDeg && sun.elevationDeg.length >= sun.steps) {
    let best = 0;
    for (let i = 1; i < sun.steps; ++i) if (sun.elevationDeg[i] > sun.elevationDeg[best]) best = i;
    return best;
  }
  return sun.steps >> 1;
}
