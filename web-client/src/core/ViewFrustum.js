// What the cut selection needs to know about a camera, with no WebGL: the eye, the six frustum
// planes and the factor that turns a model-space error at a given distance into pixels.
// Plane i is [a,b,c,d] with (a,b,c) a unit normal pointing inside: a point p is inside when
// a*px + b*py + c*pz + d >= 0.
// An orthographic camera gives `pixelsPerUnit` (the error in pixels does not fall with
// distance); section planes are `clipPlanes` (same convention: the kept side is inside), so a
// node or patch wholly on a removed side is outside the view and is neither fetched nor drawn.

function normalizePlane(p) {
  const len = Math.hypot(p[0], p[1], p[2]);
  return p.map((v) => v / len);
}

export class ViewFrustum {
  /**
   * eye: [x,y,z]; planes: six [a,b,c,d]; fovY in radians; viewportHeight in pixels; near > 0
   * is the closest distance a node can be considered to be at (keeps the projected error finite
   * when the eye is inside a bounding sphere).
   */
  constructor({ eye, planes, fovY, viewportHeight, near, pixelsPerUnit = null, clipPlanes = [] }) {
    this.eye = eye.slice();
    this.planes = planes.map((p) => p.slice());
    this.fovY = fovY;
    this.viewportHeight = viewportHeight;
    this.near = near;
    // pixels per model unit at distance 1
    this.pixelScale = viewportHeight / (2 * Math.tan(fovY / 2));
    // orthographic: pixels per model unit everywhere (null: perspective)
    this.pixelsPerUnit = pixelsPerUnit;
    this.clipPlanes = clipPlanes.map((p) => normalizePlane(p));
  }

  /**
   * Perspective camera at `eye` looking at `target`. aspect = width / height.
   */
  static lookAt({ eye, target, up = [0, 1, 0], fovY, aspect, near, far, viewportHeight }) {
    const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    const norm = (a) => {
      const l = Math.hypot(a[0], a[1], a[2]);
      return [a[0] / l, a[1] / l, a[2] / l];
    };
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const f = norm(sub(target, eye));
    const r = norm(cross(f, up));
    const u = cross(r, f);
    const ty = Math.tan(fovY / 2);
    const tx = ty * aspect;
    const planes = [];
    const plane = (n, point) => {
      const nn = norm(n);
      planes.push([nn[0], nn[1], nn[2], -dot(nn, point)]);
    };
    const nearPoint = [eye[0] + f[0] * near, eye[1] + f[1] * near, eye[2] + f[2] * near];
    const farPoint = [eye[0] + f[0] * far, eye[1] + f[1] * far, eye[2] + f[2] * far];
    plane(f, nearPoint);
    plane([-f[0], -f[1], -f[2]], farPoint);
    // side planes pass through the eye; inward normals
    const side = (dir, axis, t) => {
      // normal of the plane containing the edge direction (f + t*axis) and the other axis
      const edge = [f[0] + axis[0] * t, f[1] + axis[1] * t, f[2] + axis[2] * t];
      const other = axis === r ? u : r;
      let n = cross(edge, other);
      // orient inward: the view direction must be inside
      if (dot(n, f) < 0) n = [-n[0], -n[1], -n[2]];
      plane(n, eye);
    };
    side(null, r, tx);
    side(null, r, -tx);
    side(null, u, ty);
    side(null, u, -ty);
    return new ViewFrustum({ eye, planes, fovY, viewportHeight, near });
  }

  /**
   * From a column-major 4x4 projection*view matrix (three.js `Matrix4.elements`), extracting
   * the planes by the Gribb–Hartmann method.
   */
  static fromMatrix({ eye, matrix: m, fovY, viewportHeight, near, pixelsPerUnit = null, clipPlanes = [] }) {
    const row = (i) => [m[i], m[4 + i], m[8 + i], m[12 + i]];
    const r0 = row(0);
    const r1 = row(1);
    const r2 = row(2);
    const r3 = row(3);
    const add = (a, b) => a.map((v, i) => v + b[i]);
    const sub = (a, b) => a.map((v, i) => v - b[i]);
    const planes = [add(r3, r0), sub(r3, r0), add(r3, r1), sub(r3, r1), add(r3, r2), sub(r3, r2)].map(normalizePlane);
    return new ViewFrustum({ eye, planes, fovY, viewportHeight, near, pixelsPerUnit, clipPlanes });
  }

  /** True when the sphere [x,y,z,r] touches the frustum (and the kept side of every clip plane). */
  intersectsSphere(s) {
    for (const p of this.planes) {
      if (p[0] * s[0] + p[1] * s[1] + p[2] * s[2] + p[3] < -s[3]) return false;
    }
    return this.keepsSphere(s);
  }

  /** False when the sphere [x,y,z,r] lies wholly on the removed side of a clip plane. */
  keepsSphere(s) {
    for (const p of this.clipPlanes) {
      if (p[0] * s[0] + p[1] * s[1] + p[2] * s[2] + p[3] < -s[3]) return false;
    }
    return true;
  }

  /**
   * The node's geometric error projected to pixels at the point of its bounding sphere nearest
   * to the eye (Nexus's metric); orthographic: error times pixelsPerUnit. Monotone: a sphere containing another, with an error at least
   * as large, never projects to a smaller error.
   */
  projectedError(error, s) {
    if (this.pixelsPerUnit !== null) return error * this.pixelsPerUnit;
    const d = Math.hypot(s[0] - this.eye[0], s[1] - this.eye[1], s[2] - this.eye[2]) - s[3];
    return (error * this.pixelScale) / Math.max(d, this.near);
  }
}
