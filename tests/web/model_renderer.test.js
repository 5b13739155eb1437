// The renderer's attribute mapping (no WebGL context needed: geometry and material only).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { ModelRenderer, defaultLookOf, kDefaultLook, kLegacyLook, kSiteLook } from '../../web-client/src/render/ModelRenderer.js';

const index = (attributes) => ({ attributes, node: () => null });
const position = { name: 'position', dracoId: 0, type: 'float32', components: 3 };
const normal = { name: 'normal', dracoId: 1, type: 'float32', components: 3 };

function decoded(vertexCount, arrays) {
  return { vertexCount, indices: new Uint16Array([0, 1, 2]), patchRanges: [{ start: 0, count: 3 }], arrays };
}

test('attributesMapToGpuAttributesAsTheirEncodingsSay', () => {
  const attributes = [
    position, normal,
    { name: 'color', dracoId: 2, type: 'uint8', components: 4, normalized: true, encoding: 'srgb8+coverage' },
    { name: 'ao', dracoId: 3, type: 'uint8', components: 1, encoding: 'unorm8', scale: 1 / 255 },
    { name: 'sh', dracoId: 4, type: 'int16', components: 9, encoding: 'int16-scaled', scale: 0.001 },
  ];
  const r = new ModelRenderer(index(attributes), null);
  const sh = new Int16Array(27).map((_, i) => i);
  const g = r.buildGeometry_(decoded(3, {
    position: { data: new Float32Array(9), components: 3 },
    normal: { data: new Float32Array(9), components: 3 },
    color: { data: new Uint8Array(12), components: 4 },
    ao: { data: new Uint8Array([0, 128, 255]), components: 1 },
    sh: { data: sh, components: 9 },
  }));
  assert.equal(g.attributes.color.normalized, true, 'colour is unorm');
  assert.equal(g.attributes.ao.normalized, false, 'ao has a scale: raw values x uAoScale');
  assert.equal(r.uniforms.uAoScale.value, 1 / 255);
  assert.deepEqual(Object.keys(g.attributes).filter((k) => k.startsWith('sh')), ['sh0', 'sh1', 'sh2']);
  assert.deepEqual([...g.attributes.sh1.array.slice(0, 4)], [4, 5, 6, 7], 'vertex 0 coefficients 4..7');
  assert.deepEqual([...g.attributes.sh2.array], [8, 17, 26], 'coefficient 8 of each vertex');
  assert.ok(Math.abs(r.uniforms.uShScale.value - 0.001 / Math.PI) < 1e-12);
  assert.equal(r.uniforms.uShowNoData.value, true, 'the no-data tint is on by default');
  assert.equal(r.features.coverage, true);
});

test('geometryOnlyModelHasNoLightingUniforms', () => {
  const r = new ModelRenderer(index([position, normal]), null);
  for (const u of ['uAoScale', 'uShLight', 'uShScale', 'uNoDataTint', 'uShowNoData']) assert.ok(!(u in r.uniforms), u);
});

test('applyCutDrawsOnlyTheSelectedNodesDrawnPatchesAsMergedGroups', () => {
  const nodes = new Map([[4, { id: 4, sphere: [0, 0, 0, 1] }]]);
  const r = new ModelRenderer({ attributes: [position], node: (id) => nodes.get(id) }, null);
  const g = r.buildGeometry_(decoded(3, { position: { data: new Float32Array(9), components: 3 } }));
  const mesh = { visible: false, geometry: g, userData: { patchRanges: [{ start: 0, count: 30 }, { start: 30, count: 6 }, { start: 36, count: 9 }], drawnKey: '' } };
  r.meshes_.set(4, mesh);
  const view = { intersectsSphere: () => true };
  r.applyCut({ drawnPatches: new Map([[4, [0, 1]]]) }, view);
  assert.equal(mesh.visible, true);
  assert.deepEqual(g.groups.map((x) => [x.start, x.count]), [[0, 36]], 'adjacent patches merge into one draw');
  r.applyCut({ drawnPatches: new Map([[4, [0, 2]]]) }, view);
  assert.deepEqual(g.groups.map((x) => [x.start, x.count]), [[0, 30], [36, 9]]);
  r.applyCut({ drawnPatches: new Map() }, view);
  assert.equal(mesh.visible, false, 'not in the cut: not drawn');
});

// Issue 15 item 7: the default look (docs/look.md)
test('objectVariantsOpenWithTheDefaultLookAndSitesKeepTheirCalibratedOne', () => {
  const ao = { name: 'ao', dracoId: 2, type: 'uint8', components: 1, encoding: 'unorm8', scale: 1 / 255 };
  const sh = { name: 'sh', dracoId: 3, type: 'int16', components: 4, encoding: 'int16-scaled', scale: 0.001 };
  const { shAmbient, ...look } = kDefaultLook;
  assert.deepEqual(new ModelRenderer(index([position, normal, ao]), null).look(), look);
  assert.deepEqual(new ModelRenderer(index([position, normal, ao, sh]), null).look(), { ...look, ambient: shAmbient });
  assert.deepEqual(defaultLookOf({ sun: 1, sky: false, sh: 0 }), { ...kLegacyLook, headLight: 0.1, light: 0 });
  // a site with a sky (issue 18): no head-light or movable light, EV 0, the ACES curve its sky shares
  assert.deepEqual(defaultLookOf({ sun: 0, sky: true, sh: 9 }), { ...kSiteLook });
  assert.deepEqual(defaultLookOf({ sun: 6, sky: true, sh: 9 }), { ...kSiteLook });
  assert.deepEqual(kSiteLook, { exposure: 1, ambient: 0.35, headLight: 0, light: 0, toneCurve: 'aces', aoOnLights: 0 });
  // the legacy look is the one the renderer had before: a head-light brighter than the ambient
  assert.ok(kLegacyLook.headLight > kLegacyLook.ambient && kDefaultLook.headLight < kDefaultLook.ambient);
});

test('setLookChangesOnlyWhatItNamesAndRejectsAnUnknownToneCurve', () => {
  const r = new ModelRenderer(index([position, normal]), null);
  const before = r.look();
  assert.deepEqual(r.setLook({ exposure: 1.5, toneCurve: 'reinhard' }), { ...before, exposure: 1.5, toneCurve: 'reinhard' });
  assert.equal(r.uniforms.uToneCurve.value, 2);
  assert.throws(() => r.setLook({ toneCurve: 'filmic' }), /toneCurve: filmic is none of clip, aces, reinhard, none/);
  assert.equal(r.look().toneCurve, 'reinhard');
});
