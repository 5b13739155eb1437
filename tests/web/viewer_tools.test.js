// The viewer tools' pure logic (issue 14 item 5): the section plane's convention and its use by
// the LOD traversal's frustum, the orthographic error metric, the measurements, the
// full-resolution refinement of a pick, the canonical views and the scale bar, the print size.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { SectionPlane } from '../../web-client/src/core/SectionPlane.js';
import { Measurement, angleDegrees, formatLength } from '../../web-client/src/core/Measurement.js';
import { SurfaceRefiner, rayTriangle, raySphereEntry } from '../../web-client/src/core/SurfaceRefiner.js';
import { ViewFrustum } from '../../web-client/src/core/ViewFrustum.js';
import { CutSelector } from '../../web-client/src/core/CutSelector.js';
import { kCanonicalViews, niceScaleBar, orientationFor, viewOf } from '../../web-client/src/ui/OrthoView.js';
import { printImageSize } from '../../web-client/src/ui/PrintDialog.js';

const close = (a, b, eps = 1e-9) => Math.abs(a - b) <= eps;

test('sectionPlaneRemovesTheHalfSpaceItsNormalPointsInto', () => {
  const s = new SectionPlane([1, 2, 3]).set([2, 0, 0], [4, 0, 0]);
  assert.deepEqual(s.normal.map((v) => Math.round(v * 1e12) / 1e12), [1, 0, 0]);
  assert.ok(close(s.point[0], 2) && close(s.point[1], 2) && close(s.point[2], 3), `point ${s.point}`);
  const side = (plane, p) => plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] + plane[3];
  assert.ok(side(s.equation, [3, 5, -7]) > 0, 'x = 3 is removed');
  assert.ok(side(s.equation, [1, 5, -7]) < 0, 'x = 1 is kept');
  assert.equal(s.removesSphere([3.5, 0, 0, 1]), true, 'wholly beyond the plane');
  assert.equal(s.removesSphere([2.5, 0, 0, 1]), false, 'straddles it');
  assert.equal(s.removesSphere([0, 0, 0, 1]), false);
  // the kept side as a frustum clip plane: the same partition, inside >= 0
  const k = s.keptPlane;
  assert.ok(side(k, [1, 0, 0]) > 0 && side(k, [3, 0, 0]) < 0);
  s.move(0.5);
  assert.ok(close(s.point[0], 2.5));
  s.rotate(-90, 0); // +x -> +z about +y
  assert.ok(close(s.normal[2], 1) && close(s.normal[0], 0), `normal ${s.normal}`);
  assert.ok(close(Math.hypot(...s.point.map((v, i) => v - [1, 2, 3][i])), 1.5), 'rotation keeps the offset from the centre');
  assert.deepEqual(SectionPlane.parse('1,2,3,0,0,1'), { point: [1, 2, 3], normal: [0, 0, 1] });
  assert.equal(SectionPlane.parse('1,2,3,0,0,0'), null);
  assert.equal(SectionPlane.parse('1,2,x,0,0,1'), null);
  assert.throws(() => new SectionPlane().set([0, 0, 0], [0, 0, 0]), /non-zero/);
});

// a chain root -> two children side by side along x; the section x > 0.5 removes child 2 whole
function twoChildIndex() {
  const patch = (child, triangles) => ({ child, triangles, offset: 0, size: 0 });
  const nodes = [
    { id: 0, error: 1, sphere: [0, 0, 0, 3], triangles: 20, vertices: 10, bytes: 1, children: [1, 2], patches: [patch(1, 10), patch(2, 10)], parents: [] },
    { id: 1, error: 0.1, sphere: [-1, 0, 0, 1], triangles: 100, vertices: 10, bytes: 1, children: [], patches: [patch(null, 100)], parents: [0] },
    { id: 2, error: 0.1, sphere: [1.6, 0, 0, 1], triangles: 100, vertices: 10, bytes: 1, children: [], patches: [patch(null, 100)], parents: [0] },
  ];
  const byId = new Map(nodes.map((n) => [n.id, n]));
  return { nodes, roots: [0], node: (id) => byId.get(id) };
}

test('aClipPlaneKeepsWhollyRemovedNodesOutOfTheCutAndItsRequests', () => {
  const index = twoChildIndex();
  const base = { eye: [0, 0, 10], target: [0, 0, 0], fovY: Math.PI / 3, aspect: 1, near: 0.1, far: 100, viewportHeight: 1000 };
  const selector = new CutSelector(index, { targetError: 0.5 });
  const open = selector.select(ViewFrustum.lookAt(base), (id) => id === 0);
  assert.deepEqual(open.requests.map((r) => r.id).sort(), [1, 2], 'without a section both children are wanted');
  const section = new SectionPlane().set([0.5, 0, 0], [1, 0, 0]);
  const lookAt = ViewFrustum.lookAt(base);
  const clipped = new ViewFrustum({ eye: lookAt.eye, planes: lookAt.planes, fovY: base.fovY, viewportHeight: 1000, near: 0.1, clipPlanes: [section.keptPlane] });
  assert.equal(clipped.keepsSphere(index.node(2).sphere), false);
  assert.equal(clipped.keepsSphere(index.node(1).sphere), true);
  const cut = selector.select(clipped, (id) => id === 0);
  assert.deepEqual(cut.requests.map((r) => r.id), [1], 'the wholly removed child is not fetched');
});

test('orthographicErrorIsErrorTimesPixelsPerUnitAtAnyDistance', () => {
  const v = ViewFrustum.lookAt({ eye: [0, 0, 10], target: [0, 0, 0], fovY: 1, aspect: 1, near: 0.1, far: 100, viewportHeight: 500 });
  const ortho = new ViewFrustum({ eye: v.eye, planes: v.planes, fovY: 1, viewportHeight: 500, near: 0.1, pixelsPerUnit: 40 });
  assert.equal(ortho.projectedError(0.25, [0, 0, 0, 1]), 10);
  assert.equal(ortho.projectedError(0.25, [0, 0, -50, 1]), 10);
  assert.ok(v.projectedError(0.25, [0, 0, -50, 1]) < v.projectedError(0.25, [0, 0, 0, 1]), 'perspective falls with distance');
});

test('measurementsOfDistancePolylineAngleAndPoint', () => {
  const m = new Measurement('distance');
  m.add([0, 0, 0]);
  assert.equal(m.value(), null, 'one point is no distance');
  m.add([3, 4, 0]);
  assert.equal(m.value().length, 5);
  m.add([1, 1, 1]); // a third point starts a new distance
  assert.deepEqual(m.points, [[1, 1, 1]]);
  m.setMode('polyline');
  for (const p of [[0, 0, 0], [1, 0, 0], [1, 2, 0], [1, 2, 2]]) m.add(p);
  assert.deepEqual(m.value().segments, [1, 2, 2]);
  assert.equal(m.value().length, 5);
  m.setMode('angle');
  for (const p of [[1, 0, 0], [0, 0, 0], [0, 5, 0]]) m.add(p);
  assert.ok(close(m.value().degrees, 90));
  assert.ok(close(angleDegrees([1, 0, 0], [0, 0, 0], [1, 1e-9, 0]), (1e-9 * 180) / Math.PI, 1e-15), 'small angles stay accurate');
  assert.ok(Number.isNaN(angleDegrees([0, 0, 0], [0, 0, 0], [1, 0, 0])));
  m.setMode('point');
  m.add([1, 2, 3]);
  assert.deepEqual(m.value(), { kind: 'point', point: [1, 2, 3] });
  assert.throws(() => m.setMode('area'), /not one of/);
  assert.equal(formatLength(12.345678, 'mm'), '12.3457 mm');
  assert.equal(formatLength(0.00123456), '0.00123456');
});

test('rayPrimitives', () => {
  assert.equal(rayTriangle([0.2, 0.2, 5], [0, 0, -1], [0, 0, 0], [1, 0, 0], [0, 1, 0]), 5);
  assert.equal(rayTriangle([0.2, 0.2, 5], [0, 0, -1], [0, 0, 0], [0, 1, 0], [1, 0, 0]), 5, 'both faces');
  assert.equal(rayTriangle([0.8, 0.8, 5], [0, 0, -1], [0, 0, 0], [1, 0, 0], [0, 1, 0]), null, 'outside');
  assert.equal(rayTriangle([0.2, 0.2, -5], [0, 0, -1], [0, 0, 0], [1, 0, 0], [0, 1, 0]), null, 'behind the origin');
  assert.equal(raySphereEntry([0, 0, 10], [0, 0, -1], [0, 0, 0, 2]), 8);
  assert.equal(raySphereEntry([0, 0, 0], [0, 0, -1], [0, 0, 0, 2]), 0, 'from inside');
  assert.equal(raySphereEntry([0, 0, 10], [0, 0, 1], [0, 0, 0, 2]), null, 'behind');
  assert.equal(raySphereEntry([3, 0, 10], [0, 0, -1], [0, 0, 0, 2]), null, 'beside');
});

// A leaf chunk: a square [x0,x0+1]x[0,1] at height z as two triangles (the sink patch, index 0).
const square = (x0, z) => ({
  positions: new Float32Array([x0, 0, z, x0 + 1, 0, z, x0 + 1, 1, z, x0, 1, z]),
  indices: new Uint16Array([0, 1, 2, 0, 2, 3]),
  patchRanges: [{ start: 0, count: 6 }],
});

test('refinementFindsTheNearestFullResolutionHitAndFetchesOnlyTheLeavesOnTheWay', async () => {
  const patch = (child) => ({ child, triangles: 2, offset: 0, size: 0 });
  const leaf = (id, sphere) => ({ id, sphere, patches: [patch(null)] });
  // root (no sink patch); leaves 1 (z=0) and 2 (z=-1) under the ray, 3 far away, 4 further down the ray
  const index = {
    nodes: [
      { id: 0, sphere: [0, 0, 0, 10], patches: [patch(1), patch(2)] },
      leaf(1, [0.5, 0.5, 0, 0.8]), leaf(2, [0.5, 0.5, -1, 0.8]), leaf(3, [5, 5, 0, 0.8]), leaf(4, [0.5, 0.5, -3, 0.8]),
    ],
  };
  const chunks = { 1: square(0, 0), 2: square(0, -1), 3: square(4.5, 0), 4: square(0, -3) };
  const loaded = [];
  const refiner = new SurfaceRefiner(index, { loadNode: async (n) => (loaded.push(n.id), chunks[n.id]) });
  assert.deepEqual(refiner.sinkNodes.map((n) => n.id), [1, 2, 3, 4], 'the root has no full-resolution patch');
  const hit = await refiner.refine([0.3, 0.6, 5], [0, 0, -2]);
  assert.deepEqual(hit.point.map((v) => Math.round(v * 1e9) / 1e9), [0.3, 0.6, 0]);
  assert.equal(hit.nodeId, 1);
  assert.deepEqual(loaded, [1], 'leaf 2 starts beyond the hit: not fetched');
  // a section removing z > -0.5: the hit on leaf 1 does not count, leaf 2 is next
  const under = await refiner.refine([0.3, 0.6, 5], [0, 0, -1], { keep: (p) => p[2] <= -0.5 });
  assert.equal(under.nodeId, 2);
  assert.ok(close(under.point[2], -1, 1e-6));
  assert.deepEqual(loaded, [1, 2], 'leaf 1 came from the cache');
  assert.equal(under.nodesFetched, 1);
  assert.equal(await refiner.refine([3, 3, 5], [0, 0, -1]), null, 'between the squares: a miss');
});

test('canonicalViewsLookWhereThePrintApiSays', () => {
  for (const [name, v] of Object.entries(kCanonicalViews)) {
    const back = viewOf(orientationFor(v.direction, v.up));
    back.direction.forEach((c, i) => assert.ok(close(c, v.direction[i], 1e-12), `${name} direction ${back.direction}`));
    back.up.forEach((c, i) => assert.ok(close(c, v.up[i], 1e-12), `${name} up ${back.up}`));
  }
  // front is three.js's default camera (looking along -z, y up)
  const q = orientationFor(kCanonicalViews.front.direction, kCanonicalViews.front.up);
  assert.ok(close(Math.abs(q[3]), 1, 1e-12), `front ${q}`);
});

test('scaleBarIsTheLargestOneTwoFiveNotLongerThanTheTarget', () => {
  assert.deepEqual(niceScaleBar(10, 'mm', 120), { length: 10, pixels: 100, label: '10 mm' });
  assert.equal(niceScaleBar(2, 'mm', 120).length, 50);
  assert.equal(niceScaleBar(0.5, 'm', 120).length, 200);
  assert.equal(niceScaleBar(1000, 'm', 120).length, 0.1);
  assert.equal(niceScaleBar(1000, 'm', 120).label, '0.1 m');
  const bar = niceScaleBar(37.3, 'cm', 120);
  assert.ok(bar.pixels <= 120 && bar.pixels > 120 / 2.5, `${bar.pixels} px`);
});

test('printImageSizeIsTheServersCeilOfExtentOverPixel', () => {
  assert.deepEqual(printImageSize([10, 5], 0.1, 'mm'), [100, 50]);
  assert.deepEqual(printImageSize([10.01, 5], 0.1, 'mm'), [101, 50]);
  assert.deepEqual(printImageSize([2, 1], 5, 'm'), [400, 200], 'a site in metres at 5 mm/px');
});

test('theSectionCodeIsCompiledInOnlyUnderTheSectionDefine', async () => {
  const { buildShaderVariant } = await import('../../web-client/src/render/ShaderVariant.js');
  const { fragmentShader, vertexShader } = buildShaderVariant([{ name: 'position', dracoId: 0, type: 'float32', components: 3 }]);
  // without SECTION defined the preprocessor leaves no discard (early depth testing stays)
  const strip = (src) => src.replace(/#ifdef SECTION[\s\S]*?#endif/g, '');
  assert.match(fragmentShader, /#ifdef SECTION\n {2}if \(dot\(uSectionPlane\.xyz, vModelPosition\) \+ uSectionPlane\.w > 0\.0\) discard;/);
  assert.ok(!/discard|uSectionPlane|vModelPosition|uCapColor/.test(strip(fragmentShader)));
  assert.ok(!/vModelPosition/.test(strip(vertexShader)));
  assert.match(vertexShader, /#ifdef SECTION\n {2}vModelPosition = position;\n#endif/);
});

// Issue 15 item 7: the initial orientation shows the model's up upright, seen from its front
test('orientationForUpPutsTheUpOnTheScreensYAndLooksAtTheFront', async () => {
  const { orientationForUp } = await import('../../web-client/src/ui/Trackball.js');
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const rotate = (q, v) => { // v' = v + w t + q.xyz x t, t = 2 q.xyz x v
    const t = cross([q.x, q.y, q.z], v).map((c) => 2 * c);
    const u = cross([q.x, q.y, q.z], t);
    return v.map((c, i) => c + q.w * t[i] + u[i]);
  };
  const close = (a, b) => a.every((v, i) => Math.abs(v - b[i]) < 1e-12);
  assert.ok(close(orientationForUp([0, 1, 0]).toArray(), [0, 0, 0, 1]), '+y: the identity (the view before the index had an up)');
  for (const [up, eye] of [[[0, 0, 1], [0, -1, 0]], [[0, 0, -1], [0, -1, 0]], [[1, 0, 0], [0, 0, 1]], [[0, -1, 0], [0, 0, 1]], [[0, 0.6, 0.8], [0, -0.8, 0.6]]]) {
    const q = orientationForUp(up);
    const screenUp = rotate(q, [0, 1, 0]);
    const towardsEye = rotate(q, [0, 0, 1]);
    assert.ok(close(screenUp, up), `up ${up}: the screen's y is ${screenUp}`);
    assert.ok(close(towardsEye, eye), `up ${up}: the eye lies along ${towardsEye}, expected ${eye}`);
  }
});
