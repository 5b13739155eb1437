// What the compare view (/compare, ui/ComparePage.js) decides without WebGL or the DOM: which two
// models or versions a page names, whether they share a coordinate frame, and the camera state
// that links them, expressed in a side's frame so that it means the same view on the other side.

/** The links a compare view has; each can be turned off (layout `compare.link`, the page's checkboxes). */
export const kCompareLinks = ['camera', 'light', 'section', 'time', 'display'];

/**
 * Parses one side of /compare: "ID" (the version the model serves) or "ID@V". Returns
 * {model, version} (version null for the current one); throws an Error naming the side.
 */
export function parseCompareSide(name, text) {
  if (text === null || text === undefined || text === '') throw new Error(`${name}: missing (open /compare?left=ID[@v]&right=ID[@v])`);
  const m = /^([1-9]\d{0,15})(?:@([1-9]\d{0,9}))?$/.exec(text);
  if (!m) throw new Error(`${name}: "${text}" is not a model id or ID@version`);
  return { model: Number(m[1]), version: m[2] === undefined ? null : Number(m[2]) };
}

/**
 * The pairing a compare page opens: from its query (`left`, `right`, `mode`, and `link=` a comma
 * list of the links on, absent: all) or, with `layout` set, from that layout document's `compare`
 * (protocol/README.md "Hot spots and layouts"), the query's sides winning. Returns {left, right,
 * mode, link: {camera, light, section, time, display}}; throws naming what is wrong.
 */
export function compareSpec(params, layoutCompare = null) {
  const fromLayout = (side) => (layoutCompare?.[side] ? `${layoutCompare[side].model}${layoutCompare[side].version ? `@${layoutCompare[side].version}` : ''}` : null);
  const left = parseCompareSide('left', params.get('left') ?? fromLayout('left'));
  const right = parseCompareSide('right', params.get('right') ?? fromLayout('right'));
  const mode = params.get('mode') ?? layoutCompare?.mode ?? 'sideBySide';
  if (mode !== 'sideBySide' && mode !== 'swipe') throw new Error(`mode: "${mode}" is not sideBySide or swipe`);
  const link = {};
  const listed = params.get('link');
  const names = listed === null ? null : listed.split(',').filter(Boolean);
  for (const n of names ?? []) if (!kCompareLinks.includes(n)) throw new Error(`link: "${n}" is not one of ${kCompareLinks.join(', ')}`);
  for (const n of kCompareLinks) link[n] = names ? names.includes(n) : layoutCompare?.link?.[n] !== false;
  return { left, right, mode, link };
}

/**
 * Whether two bounding spheres [x, y, z, r] are one object's (two versions, a registered before
 * and after: centres within a quarter radius, radii within 1.5x) and so share one frame, the
 * sphere around both; otherwise each side keeps its own frame. Returns {same, frames: [a, b]}.
 */
export function compareFrames(a, b) {
  const r = Math.max(a[3], b[3]);
  const same = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]) <= 0.25 * r && r / Math.min(a[3], b[3]) <= 1.5;
  if (!same) return { same, frames: [a.slice(), b.slice()] };
  const d = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
  let union;
  if (d + b[3] <= a[3]) union = a.slice();
  else if (d + a[3] <= b[3]) union = b.slice();
  else {
    const radius = (d + a[3] + b[3]) / 2;
    const t = (radius - a[3]) / d;
    union = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t, radius];
  }
  return { same, frames: [union, union.slice()] };
}

/**
 * A trackball view {target: [x,y,z], distance, orientation: [x,y,z,w], fov} in `frame`'s units:
 * the target relative to the frame's centre and both lengths over its radius (the orientation
 * and the field of view as they are).
 */
export function viewToFrame(view, frame) {
  return {
    target: [0, 1, 2].map((i) => (view.target[i] - frame[i]) / frame[3]),
    distance: view.distance / frame[3],
    orientation: view.orientation.slice(),
    fov: view.fov,
  };
}

/** The inverse of viewToFrame: the trackball view that `state` means in `frame`. */
export function viewFromFrame(state, frame) {
  return {
    target: [0, 1, 2].map((i) => frame[i] + state.target[i] * frame[3]),
    distance: state.distance * frame[3],
    orientation: state.orientation.slice(),
    fov: state.fov,
  };
}

/**
 * A section plane {enabled, point: [x,y,z], normal: [x,y,z]} (ui/ViewerTools' SectionPlane) in
 * `frame`'s units: the point relative to the frame's centre over its radius, the unit normal and
 * the on/off state as they are; sectionFromFrame is its inverse.
 */
export function sectionToFrame(section, frame) {
  return { enabled: section.enabled, point: [0, 1, 2].map((i) => (section.point[i] - frame[i]) / frame[3]), normal: section.normal.slice() };
}

export function sectionFromFrame(state, frame) {
  return { enabled: state.enabled, point: [0, 1, 2].map((i) => frame[i] + state.point[i] * frame[3]), normal: state.normal.slice() };
}
