// The viewer's section plane (issue 14 item 5; the print API's convention, protocol
// print_request.h): a point and a unit normal in the model frame (the index's, y up); the
// half-space the normal points into, dot(n, x - point) > 0, is removed. The plane is kept as
// an offset along its normal from a centre (the model's) and two angles, so the tool can move
// it along its normal and rotate it about the centre without drifting. No WebGL.

const kDeg = Math.PI / 180;

export class SectionPlane {
  /** centre: [x,y,z] the plane moves and rotates about (the model's centre). */
  constructor(centre = [0, 0, 0]) {
    this.centre = centre.slice();
    this.enabled = false;
    this.azimuthDeg = 90; // about +y, from +z towards +x: 90 -> normal +x
    this.elevationDeg = 0; // towards +y
    this.offset = 0; // along the normal from the centre, model units
  }

  /** The unit normal (towards the removed side). */
  get normal() {
    const az = this.azimuthDeg * kDeg;
    const el = this.elevationDeg * kDeg;
    return [Math.cos(el) * Math.sin(az), Math.sin(el), Math.cos(el) * Math.cos(az)];
  }

  /** A point on the plane. */
  get point() {
    const n = this.normal;
    return this.centre.map((c, i) => c + n[i] * this.offset);
  }

  /** Sets the plane from a point and a normal (any length > 0); the offset is the point's along it. */
  set(point, normal) {
    const len = Math.hypot(normal[0], normal[1], normal[2]);
    if (!(len > 0) || !point.every(Number.isFinite)) throw new Error('section plane: the normal must be finite and non-zero');
    const n = normal.map((v) => v / len);
    this.elevationDeg = Math.asin(Math.max(-1, Math.min(1, n[1]))) / kDeg;
    this.azimuthDeg = Math.atan2(n[0], n[2]) / kDeg;
    const nn = this.normal; // the angles' normal (equal to n up to rounding)
    this.offset = nn.reduce((s, v, i) => s + v * (point[i] - this.centre[i]), 0);
    this.enabled = true;
    return this;
  }

  /** Moves the plane by `distance` along its normal. */
  move(distance) {
    this.offset += distance;
  }

  /** Turns the normal by the given angles (degrees) about the centre, keeping the offset. */
  rotate(dAzimuthDeg, dElevationDeg) {
    this.azimuthDeg = ((this.azimuthDeg + dAzimuthDeg + 540) % 360) - 180;
    this.elevationDeg = Math.max(-90, Math.min(90, this.elevationDeg + dElevationDeg));
  }

  /** [a,b,c,d]: a point x is removed when a*x + b*y + c*z + d > 0 (the shader's uniform). */
  get equation() {
    const n = this.normal;
    const p = this.point;
    return [n[0], n[1], n[2], -(n[0] * p[0] + n[1] * p[1] + n[2] * p[2])];
  }

  /** The kept side as a ViewFrustum clip plane (inside when >= 0). */
  get keptPlane() {
    return this.equation.map((v) => -v);
  }

  /** Whether the sphere [x,y,z,r] lies wholly on the removed side. */
  removesSphere(s) {
    const e = this.equation;
    return this.enabled && e[0] * s[0] + e[1] * s[1] + e[2] * s[2] + e[3] > s[3];
  }

  /** The print API's section: {point, normal}. */
  toPrintSection() {
    return { point: this.point, normal: this.normal };
  }

  /** "px,py,pz,nx,ny,nz" (the ?section= parameter) or null when it is not six finite numbers. */
  static parse(text) {
    const v = String(text ?? '').split(',').map(Number);
    if (v.length !== 6 || !v.every(Number.isFinite) || Math.hypot(v[3], v[4], v[5]) === 0) return null;
    return { point: v.slice(0, 3), normal: v.slice(3) };
  }
}
