// Draws the resident nodes of a StreamingModel with three.js: one BufferGeometry per node (its
// patches' vertices concatenated), and per frame the geometry groups set to the node's drawn
// patches, so a node draws only the patches whose child is not selected. The shader is built
// from the attributes the index declares (ShaderVariant.js).
import * as THREE from 'three';
import { buildShaderVariant, shAttributeSlices, shLighting } from './ShaderVariant.js';

export class ModelRenderer {
  constructor(index, decoderPool) {
    this.index = index;
    this.pool = decoderPool;
    this.group = new THREE.Group();
    this.meshes_ = new Map();
    const variant = buildShaderVariant(index.attributes);
    this.features = variant.features;
    this.encodings_ = new Map(index.attributes.map((a) => [a.name, a]));
    const ao = this.encodings_.get('ao');
    const sh = this.encodings_.get('sh');
    this.uniforms = {
      uLightDirection: { value: new THREE.Vector3(0.5, 0.5, 0.7).normalize() },
      uLightIntensity: { value: 0.3 },
      uHeadLight: { value: 0.45 },
      uAmbient: { value: 0.35 },
      uExposure: { value: 1.0 },
      uGamma: { value: 2.2 },
      uTerm: { value: 0 },
    };
    if (this.features.coverage) {
      this.uniforms.uNoDataTint = { value: new THREE.Color(1.0, 0.0, 0.85) };
      this.uniforms.uShowNoData = { value: true };
    }
    if (this.features.ao) this.uniforms.uAoScale = { value: ao.scale ?? 1 };
    if (this.features.sh) {
      this.uniforms.uShLight = { value: shLighting('overcast', this.features.sh) };
      this.uniforms.uShScale = { value: (sh.scale ?? 1) / Math.PI };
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
   * Compiles the shader variant now (a CPU renderer spends ~100 ms on it), using a one-vertex
   * stand-in geometry with the model's attributes, so the first chunk is drawn as it lands.
   */
  precompile(renderer, camera) {
    const geometry = new THREE.BufferGeometry();
    for (const a of this.index.attributes) {
      if (a.name === 'sh') {
        for (const s of shAttributeSlices(a.components)) geometry.setAttribute(s.name, new THREE.BufferAttribute(new Float32Array(s.size), s.size));
      } else {
        geometry.setAttribute(a.name, new THREE.BufferAttribute(new Float32Array(a.components), a.components));
      }
    }
    const scene = new THREE.Scene();
    scene.add(new THREE.Mesh(geometry, this.material));
    renderer.compile(scene, camera);
    geometry.dispose();
  }

  /** StreamingModel.decodeChunk: Draco in the worker pool, then a GPU geometry. */
  async decodeChunk(node, buffer) {
    const decoded = await this.pool.decode(node, buffer, this.index.attributes);
    const geometry = this.buildGeometry_(decoded);
    geometry.boundingSphere = new THREE.Sphere(new THREE.Vector3(...node.sphere), node.sphere[3]);
    const mesh = new THREE.Mesh(geometry, [this.material]);
    mesh.frustumCulled = false; // the cut culls by node sphere
    mesh.visible = false;
    mesh.userData.nodeId = node.id;
    mesh.userData.patchRanges = decoded.patchRanges;
    mesh.userData.drawnKey = '';
    this.group.add(mesh);
    this.meshes_.set(node.id, mesh);
    let gpuBytes = decoded.indices.byteLength;
    for (const a of Object.values(geometry.attributes)) gpuBytes += a.array.byteLength;
    return { value: mesh, gpuBytes };
  }

  buildGeometry_(decoded) {
    const geometry = new THREE.BufferGeometry();
    geometry.setIndex(new THREE.BufferAttribute(decoded.indices, 1));
    for (const [name, { data, components }] of Object.entries(decoded.arrays)) {
      const encoding = this.encodings_.get(name);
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

  /** Shows the cut: selected, in-frustum nodes with groups = their drawn patches. */
  applyCut(cut, view) {
    for (const [id, mesh] of this.meshes_) {
      const drawn = cut.drawnPatches.get(id);
      const node = this.index.node(id);
      mesh.visible = Boolean(drawn && drawn.length > 0 && view.intersectsSphere(node.sphere));
      if (!mesh.visible) continue;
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

  visibleMeshes() {
    return [...this.meshes_.values()].filter((m) => m.visible);
  }

  /** Sets the SH environment: 'overcast' or 'raking' from a world-space direction. */
  setShLighting(preset, direction) {
    if (!this.features.sh) return;
    this.uniforms.uShLight.value = shLighting(preset, this.features.sh, { direction });
  }
}
