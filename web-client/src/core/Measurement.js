// What the measuring tool computes from its points (model frame, model units; no WebGL):
// 'point' shows each point's coordinates, 'distance' the distance between two points,
// 'polyline' the length of the path through all of them, 'angle' the angle at the middle one
// of three. Points are [x,y,z]; the tool refines each to full resolution before it lands here.

export const kMeasureModes = ['point', 'distance', 'polyline', 'angle'];

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const length = (a) => Math.hypot(a[0], a[1], a[2]);

export class Measurement {
  constructor(mode = 'distance') {
    this.setMode(mode);
  }

  setMode(mode) {
    if (!kMeasureModes.includes(mode)) throw new Error(`measure mode "${mode}" is not one of ${kMeasureModes.join(', ')}`);
    this.mode = mode;
    this.points = [];
  }

  /** How many points the mode takes (Infinity: a polyline goes on until cleared). */
  get capacity() {
    return { point: 1, distance: 2, polyline: Infinity, angle: 3 }[this.mode];
  }

  /** Adds a point; a full one-shot measurement starts over with it. */
  add(point) {
    if (this.points.length >= this.capacity) this.points = [];
    this.points.push(point.slice());
  }

  clear() {
    this.points = [];
  }

  /** Whether the mode has the points it needs. */
  get complete() {
    return this.mode === 'polyline' ? this.points.length >= 2 : this.points.length === this.capacity;
  }

  /**
   * The value: {kind: 'point', point} | {kind: 'distance'|'polyline', length, segments: [len…]} |
   * {kind: 'angle', degrees} | null while incomplete.
   */
  value() {
    if (!this.complete) return null;
    const p = this.points;
    if (this.mode === 'point') return { kind: 'point', point: p[0].slice() };
    if (this.mode === 'angle') return { kind: 'angle', degrees: angleDegrees(p[0], p[1], p[2]) };
    const segments = [];
    for (let i = 1; i < p.length; ++i) segments.push(length(sub(p[i], p[i - 1])));
    return { kind: this.mode, length: segments.reduce((s, v) => s + v, 0), segments };
  }
}

/** The angle (degrees) at `b` between the rays to `a` and `c`; NaN when either has no length. */
export function angleDegrees(a, b, c) {
  const u = sub(a, b);
  const v = sub(c, b);
  const lu = length(u);
  const lv = length(v);
  if (lu === 0 || lv === 0) return NaN;
  // atan2 of |u x v| and u.v: accurate near 0 and 180 degrees, where acos is not
  const cross = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
  return (Math.atan2(length(cross), u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) * 180) / Math.PI;
}

/** A length in the model's units with ~6 significant digits: "12.3457 mm". */
export function formatLength(value, units = '') {
  const digits = Math.max(0, 5 - Math.floor(Math.log10(Math.max(Math.abs(value), 1e-12))));
  return `${value.toFixed(Math.min(digits, 9))}${units ? ` ${units}` : ''}`;
}
