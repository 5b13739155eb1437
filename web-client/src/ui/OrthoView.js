// The orthographic camera of the viewer's tools (issue 14 item 5): the trackball keeps driving
// its perspective camera (target, distance, orientation); when orthographic, an
// OrthographicCamera with the same orientation shows at the target the window the perspective
// one shows there (half-height = distance * tan(fov / 2)), its eye backed off outside the model
// so nothing is clipped by the near plane. The six canonical views are the print API's
// (protocol/include/patina/protocol/print_request.h: model frame, y up; front looks along -z).
// In orthographic views a scale bar in the model's units sits in the bottom-left corner.
import * as THREE from 'three';

/** The print API's named views: the direction the view looks along and the image's up. */
export const kCanonicalViews = {
  front: { direction: [0, 0, -1], up: [0, 1, 0] },
  back: { direction: [0, 0, 1], up: [0, 1, 0] },
  left: { direction: [1, 0, 0], up: [0, 1, 0] },
  right: { direction: [-1, 0, 0], up: [0, 1, 0] },
  top: { direction: [0, -1, 0], up: [0, 0, -1] },
  bottom: { direction: [0, 1, 0], up: [0, 0, 1] },
};

/** The camera orientation (quaternion [x,y,z,w]) that looks along `direction` with `up` upwards. */
export function orientationFor(direction, up) {
  const z = new THREE.Vector3(...direction).normalize().negate();
  const y = new THREE.Vector3(...up);
  y.addScaledVector(z, -y.dot(z)).normalize();
  const x = new THREE.Vector3().crossVectors(y, z);
  const q = new THREE.Quaternion().setFromRotationMatrix(new THREE.Matrix4().makeBasis(x, y, z));
  return q.toArray();
}

/** The view a camera orientation (quaternion) looks along: {direction, up}. */
export function viewOf(quaternion) {
  const q = new THREE.Quaternion(...quaternion);
  return {
    direction: new THREE.Vector3(0, 0, -1).applyQuaternion(q).toArray(),
    up: new THREE.Vector3(0, 1, 0).applyQuaternion(q).toArray(),
  };
}

/**
 * A scale bar near `targetPx` pixels long: the largest 1, 2 or 5 x 10^k model units not longer
 * than targetPx at `pixelsPerUnit`. Returns {length (units), pixels, label}.
 */
export function niceScaleBar(pixelsPerUnit, units = '', targetPx = 120) {
  const raw = targetPx / pixelsPerUnit;
  const decade = Math.pow(10, Math.floor(Math.log10(raw)));
  let length = decade;
  for (const m of [2, 5, 10]) if (m * decade <= raw * (1 + 1e-9)) length = m * decade;
  const label = `${Number(length.toPrecision(6))}${units ? ` ${units}` : ''}`;
  return { length, pixels: length * pixelsPerUnit, label };
}

export class OrthoView {
  /** viewer: the Viewer (its trackball, canvas, root, index); bounds: its [x,y,z,r] sphere. */
  constructor(viewer, bounds) {
    this.viewer = viewer;
    this.bounds = bounds.slice();
    this.perspective = viewer.trackball.camera;
    this.camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.01, 100);
    this.enabled = false;
    this.viewName = null; // the canonical view last chosen (null: free)
    this.scaleBar = document.createElement('div');
    this.scaleBar.className = 'scalebar';
    this.scaleBar.hidden = true;
    this.scaleBar.innerHTML = '<div class="scalebar-bar"></div><span class="scalebar-label"></span>';
    viewer.root.append(this.scaleBar);
  }

  setEnabled(enabled) {
    this.enabled = Boolean(enabled);
    if (!this.enabled) this.viewName = null;
    this.sync();
    this.viewer.invalidate();
  }

  /** Turns to a canonical view (or 'current': keeps the orientation) centred on the model, orthographic. */
  setView(name, { animate = true } = {}) {
    const trackball = this.viewer.trackball;
    this.enabled = true;
    if (name === 'current') {
      this.viewName = null;
      this.sync();
      this.viewer.invalidate();
      return;
    }
    const v = kCanonicalViews[name];
    if (!v) throw new Error(`view "${name}" is not one of ${Object.keys(kCanonicalViews).join(', ')} or current`);
    this.viewName = name;
    const orientation = new THREE.Quaternion(...orientationFor(v.direction, v.up));
    const target = new THREE.Vector3(this.bounds[0], this.bounds[1], this.bounds[2]);
    if (animate) trackball.animateTo({ target, orientation, distance: trackball.distance });
    else {
      trackball.target.copy(target);
      trackball.orientation.copy(orientation);
      trackball.apply_();
    }
    this.sync();
  }

  /** The view the camera looks along now: {direction, up} (model frame). */
  currentView() {
    return viewOf(this.viewer.trackball.orientation.toArray());
  }

  /** Half the height of the orthographic window (model units). */
  get halfHeight() {
    return this.viewer.trackball.distance * Math.tan(THREE.MathUtils.degToRad(this.perspective.fov) / 2);
  }

  /** Pixels per model unit on screen (orthographic), from the drawing buffer's height. */
  pixelsPerUnit() {
    return this.viewportHeight_() / (2 * this.halfHeight);
  }

  viewportHeight_() {
    return this.viewer.renderer?.getSize(new THREE.Vector2()).y || this.viewer.canvas.clientHeight || 1;
  }

  /** Per frame: the camera the viewer draws with (orthographic in step with the trackball, or its perspective). */
  sync() {
    const viewer = this.viewer;
    if (!this.enabled) {
      viewer.camera = this.perspective;
      return this.perspective;
    }
    const trackball = viewer.trackball;
    const c = this.camera;
    const h = this.halfHeight;
    const aspect = this.perspective.aspect || 1;
    c.left = -h * aspect;
    c.right = h * aspect;
    c.top = h;
    c.bottom = -h;
    // the eye outside the model's sphere, whatever the zoom (the zoom is the window's size)
    const r = this.bounds[3];
    const centre = new THREE.Vector3(this.bounds[0], this.bounds[1], this.bounds[2]);
    const back = trackball.target.distanceTo(centre) + 2 * r;
    const offset = new THREE.Vector3(0, 0, back).applyQuaternion(trackball.orientation);
    c.position.copy(trackball.target).add(offset);
    c.quaternion.copy(trackball.orientation);
    c.near = r * 0.01;
    c.far = 2 * back + 2 * r;
    c.updateProjectionMatrix();
    c.updateMatrixWorld();
    viewer.camera = c;
    return c;
  }

  /** After a frame: the scale bar (orthographic only). */
  updateScaleBar(units) {
    this.scaleBar.hidden = !this.enabled || this.viewer.layout?.shows('tools') === false;
    if (this.scaleBar.hidden) return;
    const cssPerBuffer = (this.viewer.canvas.clientHeight || 1) / this.viewportHeight_();
    const bar = niceScaleBar(this.pixelsPerUnit() * cssPerBuffer, units);
    this.scaleBar.querySelector('.scalebar-bar').style.width = `${bar.pixels.toFixed(1)}px`;
    this.scaleBar.querySelector('.scalebar-label').textContent = bar.label;
    this.scaleBar.dataset.length = String(bar.length);
    this.scaleBar.dataset.pixels = bar.pixels.toFixed(3);
  }
}
